"""Named scenarios, each a lesson of the paper."""

from __future__ import annotations

from typing import Any

from flexarm_core import Scenario

_PRESETS: list[tuple[str, str, str, dict[str, Any]]] = [
    ("paper", "The paper's platform",
     "Section 4: a = 12, p = 110, 30 g tip: the tip tracks the move with sub-milliradian error "
     "and the voltage stays far from the 10 V limit.", {}),
    ("heavy_payload", "Heavy payload (3x the design mass)",
     "The controller assumes 30 g but the tip carries 90 g: omega_0 drops, the outer loop "
     "loses damping and the tip overshoots, yet it still converges (robustness to m).",
     {"plant.tip_mass": 0.09, "duration": 6.0}),
    ("high_friction", "High Coulomb friction, no compensation",
     "Four times the friction on the motor shaft: the hub sticks and slips, and the integral "
     "action of the GPI inner loop still drives the error to zero without friction "
     "compensation.", {"plant.coulomb_friction": 0.08}),
    ("noisy_sensors", "Noisy gauges and a coarse encoder",
     "Strain-gauge noise and a 1 mrad encoder: the noise goes straight into the voltage "
     "through the torque compensation and the tip estimate; slower poles filter more.",
     {"sensors.torque_noise": 0.003, "sensors.encoder_resolution": 1e-3}),
    ("aggressive_poles", "Aggressive poles: encoder-driven chatter",
     "a = 40, p = 400 and a fast 0.3 s move: the tip tracks within a fraction of a milliradian, "
     "but the high inner-loop gain turns each encoder step into a voltage jump, and this chatter "
     "hits the +-10 V limit about a sixth of the time (with a perfect encoder the voltage stays "
     "near 6 V and never saturates). The saturation is sensor noise, not windup: anti-windup "
     "does not help here (it makes the error larger). Slower poles or a finer encoder do.",
     {"controller.outer_pole": 40.0, "controller.inner_pole": 400.0,
      "reference.moves.0.duration": 0.3}),
    ("windup", "Integrator windup: a large fast move",
     "The paper's controller asked for 3 rad in 0.3 s: the move needs far more than +-10 V, the "
     "voltage stays clipped most of the time, the inner loop's integrator winds up and the tip "
     "swings out by tens of radians before it comes back. Tick anti-windup: the integrator then "
     "follows the voltage actually applied and the largest error falls below one radian. (The "
     "beam bends far past the model's range in both runs: the lesson is windup, not this arm.)",
     {"reference.moves.0.to": 3.0, "reference.moves.0.duration": 0.3}),
    ("unknown_payload", "Unknown payload: fixed vs adaptive",
     "The tip carries 90 g, the design assumes 30 g. Adaptive GPI (SPEC 9) identifies omega_0 "
     "algebraically from the measured hub angle and torque in the first quarter second of the "
     "move, to a fraction of a percent, and retunes the outer loop and the hub reference "
     "without a jump in the voltage: the overshoot falls from about 19 % (fixed design, "
     "adaptive off) to under 2 %. Pin this run, untick adaptive and compare.",
     {"plant.tip_mass": 0.09, "duration": 6.0, "controller.adaptive.enabled": True,
      "sensors.torque_noise": 0.0005}),
]


def presets() -> list[dict[str, Any]]:
    base = Scenario()
    return [{"name": n, "title": t, "description": d, "scenario": base.replace(**ch).to_dict()}
            for n, t, d, ch in _PRESETS]
