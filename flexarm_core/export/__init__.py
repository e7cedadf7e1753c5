"""Controller export: the simulated GPI controller as C99 and pure-Python source that returns
the simulator's voltages sample for sample (SPEC 10)."""

from .bundle import EXPORT_LANGUAGES, ControllerExport, export_controller
from .codegen import c_sources, python_sources
from .constants import ControllerConstants, controller_constants

__all__ = [
    "EXPORT_LANGUAGES",
    "ControllerConstants",
    "ControllerExport",
    "c_sources",
    "controller_constants",
    "export_controller",
    "python_sources",
]
