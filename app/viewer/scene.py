"""The arm as viser scene nodes: poses computed from a run's sample, the nodes of one client
(one browser connection of one tab), and the scene every client shares (table, camera, theme)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import viser

from flexarm_core import MODEL_DEFLECTION_LIMIT, beam_shape

from ..armrun import BEAM_POINTS
from .viser_internals import client_alive, set_position, set_wxyz

__all__ = ["CAMERA_PRESETS", "MAX_SCALE", "REST_POSE", "ClientScene", "Pose", "build_shared_scene",
           "clock_text", "make_pose"]

# scene geometry [m]
_ARM_Z = 0.03  # beam plane above the table top
_TABLE_SIZE = 1.4
_HUB_RADIUS = 0.035
_BEAM_POINTS = BEAM_POINTS  # samples of beam_shape sent per frame (app/armrun.py)
_SPLINE_SEGMENTS = 96
_BEAM_THICKNESS = 0.012
_REST_TIP_MASS = 0.03
_REST_LENGTH = 0.5
MAX_SCALE = 50.0  # the largest deflection exaggeration the view draws

# camera presets: (position, look_at, up) [m]. "perspective" is the initial camera; "top" looks
# straight down on the arm's sweep (tilted by 1e-3 so that up = +z stays defined: screen-up = +y)
CAMERA_PRESETS: dict[str, tuple[tuple[float, float, float], tuple[float, float, float],
                                tuple[float, float, float]]] = {
    "perspective": ((0.18, -0.72, 0.68), (0.1, 0.12, 0.0), (0.0, 0.0, 1.0)),
    "top": ((0.2, 0.199, 1.35), (0.2, 0.2, 0.0), (0.0, 0.0, 1.0)),
}


def quat_z(angle: float) -> tuple[float, float, float, float]:
    """wxyz of a rotation by ``angle`` about +z (the table normal)."""
    half = 0.5 * float(angle)
    return (math.cos(half), 0.0, 0.0, math.sin(half))


def tip_display_radius(mass: float) -> float:
    """Display radius [m] of the tip mass: grows as the cube root of the mass (3 cm at 30 g)."""
    if mass <= 0.0:
        return 0.008
    return float(min(max(0.03 * (mass / 0.03) ** (1.0 / 3.0), 0.008), 0.09))



@dataclass(frozen=True)
class Pose:
    hub_wxyz: tuple[float, float, float, float]
    beam: np.ndarray  # (_BEAM_POINTS, 3) float32, in the hub frame
    tip: tuple[float, float, float]  # in the hub frame
    ref_wxyz: tuple[float, float, float, float]
    ghost_visible: bool
    tip_radius: float
    length: float
    t: float = 0.0  # time of the sample shown [s]
    scale: float = 1.0  # deflection drawn = scale x the run's (1: true)


def clock_text(t: float, scale: float) -> str:
    """The 3D view's label: the time shown and, when drawn exaggerated, by how much."""
    text = f"t = {t:.3f} s"
    if scale != 1.0:
        text += f" · bend ×{scale:g} (exaggerated)"
    return text


def make_pose(
    theta_m: float, theta_t: float, theta_ref: float | None, tip_mass: float, length: float,
    deflection: np.ndarray | None = None, *, scale: float = 1.0, t: float = 0.0,
) -> Pose:
    """deflection: w(x) [m] at BEAM_POINTS points along the beam from the modal coordinates of
    the truer arm (SPEC 8); None: the one-mode cubic of SPEC 6 from theta_m - theta_t.
    scale: the deflection across the beam is drawn ``scale`` times the model's (after the
    model's own clamp), so a 20 mm bend on 0.5 m can be seen; x along the beam is kept."""
    if deflection is not None:
        local = modal_local(deflection, length)
    else:
        # beam_shape in the hub frame: rotation 0, relative tip angle theta_t - theta_m (exact:
        # beam_shape is the hub rotation applied to this local shape)
        local = beam_shape(0.0, theta_t - theta_m, length, _BEAM_POINTS,
                           max_deflection=MODEL_DEFLECTION_LIMIT)
    pts = np.zeros((_BEAM_POINTS, 3), dtype=np.float32)
    pts[:, 0] = local[:, 0]
    pts[:, 1] = local[:, 1] * scale
    return Pose(
        hub_wxyz=quat_z(theta_m),
        beam=pts,
        tip=(float(pts[-1, 0]), float(pts[-1, 1]), 0.0),
        ref_wxyz=quat_z(theta_ref if theta_ref is not None else 0.0),
        ghost_visible=theta_ref is not None,
        tip_radius=tip_display_radius(tip_mass),
        length=length,
        t=float(t),
        scale=float(scale),
    )


def modal_local(w: np.ndarray, length: float) -> np.ndarray:
    """The multi-mode shape in the hub frame, (BEAM_POINTS, 2) [m]: x along the beam, w(x)
    across it, scaled down to the model's range when the tip angle w(L)/L leaves it (as the
    cubic is clamped)."""
    w = np.asarray(w, dtype=np.float64)
    lim = MODEL_DEFLECTION_LIMIT * length
    if abs(w[-1]) > lim:
        w = w * (lim / abs(w[-1]))
    return np.column_stack([np.linspace(0.0, length, w.shape[0]), w])


REST_POSE = make_pose(0.0, 0.0, None, _REST_TIP_MASS, _REST_LENGTH)


class ClientScene:
    """The client-scoped nodes of one viser client (one browser connection of one tab)."""

    def __init__(self, client: viser.ClientHandle, pose: Pose) -> None:
        self.client = client
        sc = client.scene
        self.hub = sc.add_frame("/arm", show_axes=False, position=(0.0, 0.0, _ARM_Z), wxyz=pose.hub_wxyz)
        # cylinders are modelled along z in viser: the hub stands on the table
        sc.add_cylinder("/arm/hub", radius=_HUB_RADIUS, height=0.05, color=(70, 74, 82), radial_segments=40)
        # the clamp makes the hub angle visible even when the beam is straight
        sc.add_box("/arm/clamp", color=(150, 155, 165), dimensions=(0.06, 0.026, 0.03), position=(0.03, 0, 0))
        self.beam = sc.add_spline_catmull_rom(
            "/arm/beam",
            pose.beam,
            thickness=_BEAM_THICKNESS,
            color=(40, 110, 210),
            segments=_SPLINE_SEGMENTS,
        )
        self.tip = sc.add_icosphere(
            "/arm/tip", radius=pose.tip_radius, color=(220, 60, 50), subdivisions=3, position=pose.tip
        )
        self.ghost = sc.add_frame(
            "/ghost",
            show_axes=False,
            position=(0.0, 0.0, _ARM_Z),
            wxyz=pose.ref_wxyz,
            visible=pose.ghost_visible,
        )
        self.ghost_beam = sc.add_box(
            "/ghost/beam",
            color=(40, 190, 90),
            dimensions=(pose.length, 0.008, 0.004),
            position=(pose.length / 2, 0.0, 0.0),
            opacity=0.35,
            cast_shadow=False,
            receive_shadow=False,
        )
        self.ghost_tip = sc.add_icosphere(
            "/ghost/tip",
            radius=pose.tip_radius,
            color=(40, 190, 90),
            opacity=0.35,
            position=(pose.length, 0.0, 0.0),
            cast_shadow=False,
            receive_shadow=False,
        )
        # the time shown (and the exaggeration) as text in the view itself, at the hub
        self._clock = clock_text(pose.t, pose.scale)
        self.clock = sc.add_label("/clock", self._clock, position=(-0.12, -0.12, 0.03))
        self.camera_seq = 0  # the last camera preset applied (ArmViewer.view)
        self.tip_radius = pose.tip_radius
        self.length = pose.length
        self._hub_wxyz = pose.hub_wxyz
        self._tip = pose.tip
        self._ref_wxyz = pose.ref_wxyz
        self._ghost_visible = pose.ghost_visible

    def alive(self) -> bool:
        return client_alive(self.client)

    def apply(self, pose: Pose) -> None:
        """One frame: this client's changed values in one atomic window. Unchanged values are
        skipped here with an exact tuple compare, so a held frame or a constant reference costs
        nothing; a changed pose is sent however small the change (viser's setters would drop
        one within np.allclose, and the arm would end short of its final sample)."""
        with self.client.atomic():
            if pose.hub_wxyz != self._hub_wxyz:
                set_wxyz(self.hub, pose.hub_wxyz)
                self._hub_wxyz = pose.hub_wxyz
            self.beam.points = pose.beam  # viser skips an exactly unchanged array (array_equal)
            if pose.tip != self._tip:
                set_position(self.tip, pose.tip)
                self._tip = pose.tip
            if pose.ghost_visible and pose.ref_wxyz != self._ref_wxyz:
                set_wxyz(self.ghost, pose.ref_wxyz)
                self._ref_wxyz = pose.ref_wxyz
            clock = clock_text(pose.t, pose.scale)
            if clock != self._clock:
                self.clock.text = self._clock = clock
            if pose.ghost_visible != self._ghost_visible:
                self.ghost.visible = self._ghost_visible = pose.ghost_visible
            if pose.tip_radius != self.tip_radius:
                self.tip.radius = pose.tip_radius
                self.ghost_tip.radius = pose.tip_radius
                self.tip_radius = pose.tip_radius
            if pose.length != self.length:
                self.ghost_beam.dimensions = (pose.length, 0.008, 0.004)
                set_position(self.ghost_beam, (pose.length / 2, 0.0, 0.0))
                set_position(self.ghost_tip, (pose.length, 0.0, 0.0))
                self.length = pose.length

    def set_camera(self, preset: str, seq: int) -> None:
        """Move this client's camera to a preset (the user may orbit away from it after)."""
        position, look_at, up = CAMERA_PRESETS[preset]
        cam = self.client.camera
        with self.client.atomic():
            cam.up_direction = up
            cam.position = position
            cam.look_at = look_at  # after position: the position setter shifts look_at
        self.camera_seq = seq


def build_shared_scene(server: viser.ViserServer) -> None:
    """Theme, camera and the air table: what every client of ``server`` sees."""
    server.gui.configure_theme(show_share_button=False, show_logo=False, control_width="small")
    server.gui.main_panel.minimize()  # an embedded view: the panel starts as a bar
    server.scene.set_up_direction("+z")
    position, look_at, up = CAMERA_PRESETS["perspective"]
    server.initial_camera.position = position
    server.initial_camera.look_at = look_at
    server.initial_camera.up = up
    # the air table, shared by every client
    server.scene.add_box(
        "/table",
        color=(228, 231, 236),
        dimensions=(_TABLE_SIZE, _TABLE_SIZE, 0.02),
        position=(0.0, 0.0, -0.01),
        cast_shadow=False,
    )
    server.scene.add_grid(
        "/table/grid",
        width=_TABLE_SIZE,
        height=_TABLE_SIZE,
        plane="xy",
        cell_size=0.05,
        section_size=0.25,
        cell_color=(200, 204, 210),
        section_color=(150, 155, 165),
        position=(0.0, 0.0, 0.0105),
        shadow_opacity=0.2,
    )
