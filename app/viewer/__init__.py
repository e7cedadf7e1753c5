"""The 3D view (SPEC 6): one arm per dashboard tab on a loopback viser server, served same-origin.

Modules: ``viewer`` (:class:`ArmViewer`: lifecycle, tabs, viser callbacks, playback thread),
``scene`` (poses and scene nodes), ``playback`` (runs, per-tab state, one tick's work),
``bridge`` (the ``/viser/`` page and websocket bridge), ``commands`` (the stream's ``seek`` and
``view`` messages: the plots' cursor, the deflection scale, the camera preset),
``viser_internals`` (the only code that touches viser's private attributes).
"""

from .viewer import ArmViewer

__all__ = ["ArmViewer"]
