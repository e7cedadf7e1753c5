"""The 3D view's commands on the run stream (WS /api/v1/stream), parsed in one place:

- ``{"type": "seek", "t": 1.25}``: show the sample nearest to t [s] of the tab's last run and
  hold it (the plots' cursor, hover or keyboard). Latest wins: the viewer keeps one slot per
  tab and draws at most one frame per playback tick, so a moving cursor queues nothing.
- ``{"type": "view", "scale": 10, "camera": "top"}``: the deflection exaggeration (1 = true, up
  to 50) and a camera preset ("perspective", "top"); either may be left out.

Both answer nothing on success (a cursor moving at 60 Hz should not echo 60 frames a second)
and an ``error`` frame naming the field otherwise.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from .viewer import ArmViewer

__all__ = ["VIEW_COMMANDS", "ViewCommandError", "view_command"]

VIEW_COMMANDS = frozenset({"seek", "view"})


@dataclass(frozen=True)
class ViewCommandError:
    detail: str
    field: str


def view_command(viewer: ArmViewer | None, tab: str, msg: dict[str, Any]) -> ViewCommandError | None:
    """Apply one seek/view message of ``tab``; the error to send back, or None."""
    kind = msg.get("type")
    if viewer is None:
        return ViewCommandError(f"{kind}: the 3D view is not running on this server", "type")
    unknown = sorted(set(msg) - {"type", "id", "t", "scale", "camera"})
    if unknown:
        return ViewCommandError(f"{unknown[0]}: unknown field of a {kind} message", unknown[0])
    try:
        if kind == "seek":
            if "t" not in msg:
                return ViewCommandError("t: required (seconds)", "t")
            viewer.seek(tab, msg["t"])  # False (no run yet) is not an error: nothing to show
        else:
            viewer.view(tab, scale=msg.get("scale"), camera=msg.get("camera"))
    except ValueError as e:
        text = str(e)
        field = text.split(":", 1)[0] if ":" in text else "type"
        return ViewCommandError(text, field)
    return None
