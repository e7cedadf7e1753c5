"""An export as a set of files and as a zip: the generated sources, the scenario they came
from, and a short README on how to build and check them."""

from __future__ import annotations

import io
import json
import zipfile
from dataclasses import dataclass
from typing import Any

from ..fields import ScenarioError
from ..scenario import Scenario
from .codegen import c_sources, python_sources
from .constants import ControllerConstants, controller_constants

__all__ = ["EXPORT_LANGUAGES", "ControllerExport", "export_controller"]

EXPORT_LANGUAGES = ("c", "python")
# a fixed timestamp keeps the zip of one scenario byte-identical from export to export
_ZIP_DATE = (2020, 1, 1, 0, 0, 0)

_README_C = """flexarm controller export (C99) -- flexarm {version}, scenario {digest}

  flexarm_controller.h / .c   the controller: flexarm_init(), flexarm_step() every Ts = {ts} s
  flexarm_replay.c            host-side check: replays a simulated run through flexarm_step()
  flexarm_scenario.json       the scenario it was generated from

Check it on your host against the simulator (every sample, to 1e-9 V):
  flexarm simulate flexarm_scenario.json -o run.csv
  cc -std=c99 -O2 flexarm_controller.c flexarm_replay.c -lm -o flexarm_replay
  ./flexarm_replay 1e-9 < run.csv > u.txt
Float build (FPU without double): add -DFLEXARM_REAL=float to every file that includes the
header. On the target, only flexarm_controller.c and the header are needed (no heap, <math.h>).
Wiring into a {ts_ms} ms timer loop, units and signs: see the flexarm README, "Controller export".
"""

_README_PY = """flexarm controller export (Python) -- flexarm {version}, scenario {digest}

  flexarm_controller.py   the controller: Controller().step(theta_m, gamma) every Ts = {ts} s
                          (pure Python, no numpy: MicroPython-class targets, and for reading)
  flexarm_replay.py       host-side check: replays a simulated run through Controller.step()
  flexarm_scenario.json   the scenario it was generated from

Check it against the simulator (every sample):
  flexarm simulate flexarm_scenario.json -o run.csv
  python flexarm_replay.py 1e-12 < run.csv > u.txt
Wiring into a {ts_ms} ms timer loop, units and signs: see the flexarm README, "Controller export".
"""


@dataclass(frozen=True)
class ControllerExport:
    """The generated files of one export.

    Parameters
    ----------
    lang : str
        ``c`` or ``python``.
    constants : ControllerConstants
        The numbers the sources were generated with.
    files : dict of str to str
        File name -> text, in the order they are written.
    """

    lang: str
    constants: ControllerConstants
    files: dict[str, str]

    @property
    def filename(self) -> str:
        """A zip name that says what it holds, e.g. flexarm_controller_c_a12_p110_m0.03_2ms.zip."""
        k = self.constants
        parts = ["flexarm_controller", self.lang, f"a{k.outer_pole:g}", f"p{k.inner_pole:g}",
                 f"m{k.design_tip_mass:g}", f"{k.sample_time * 1e3:.6g}ms"]
        return "_".join(parts) + ".zip"

    def zip_bytes(self) -> bytes:
        """The files as a zip archive (deterministic: same scenario, same bytes)."""
        buf = io.BytesIO()
        with zipfile.ZipFile(buf, "w", compression=zipfile.ZIP_DEFLATED) as zf:
            for name, text in self.files.items():
                info = zipfile.ZipInfo(name, date_time=_ZIP_DATE)
                info.compress_type = zipfile.ZIP_DEFLATED
                info.external_attr = 0o644 << 16
                zf.writestr(info, text)
        return buf.getvalue()


def _check_supported(scenario: Scenario) -> None:
    """Controller features the export cannot reproduce are refused by name, not dropped."""
    co: Any = scenario.controller
    if getattr(getattr(co, "adaptive", None), "enabled", False):
        raise ScenarioError("controller.adaptive.enabled",
                            "the export covers the fixed GPI controller; turn adaptive off to export")
    delay = getattr(co, "computation_delay", 0)
    if delay not in (0, 1):
        raise ScenarioError("controller.computation_delay", f"must be 0 or 1 to export, got {delay}")


def export_controller(scenario: Scenario | dict[str, Any] | None, lang: str) -> ControllerExport:
    """Generate the controller of `scenario` in `lang` (``c`` or ``python``).

    Parameters
    ----------
    scenario : Scenario or dict or None
        The scenario (JSON form accepted; None for the defaults).
    lang : str
        Target language.

    Returns
    -------
    ControllerExport
        The files (sources, the scenario as flexarm_scenario.json, a README.txt).

    Raises
    ------
    ScenarioError
        ``lang`` for an unknown language; the field's path for a bad scenario.
    """
    if lang not in EXPORT_LANGUAGES:
        raise ScenarioError("lang", f"must be one of {', '.join(EXPORT_LANGUAGES)}, got {lang!r}")
    sc = scenario if isinstance(scenario, Scenario) else Scenario.from_dict(scenario)
    _check_supported(sc)
    k = controller_constants(sc)
    files = c_sources(k) if lang == "c" else python_sources(k)
    info = {"version": k.version, "digest": k.digest, "ts": f"{k.sample_time:g}",
            "ts_ms": f"{k.sample_time * 1e3:g}"}
    files["flexarm_scenario.json"] = json.dumps(k.scenario, indent=2) + "\n"
    files["README.txt"] = (_README_C if lang == "c" else _README_PY).format(**info)
    return ControllerExport(lang=lang, constants=k, files=files)
