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
     "hits the ±10 V limit about a sixth of the time (with a perfect encoder the voltage stays "
     "near 6 V and never saturates). The saturation is sensor noise, not windup: anti-windup "
     "does not help here (it makes the error larger). Slower poles or a finer encoder do.",
     {"controller.outer_pole": 40.0, "controller.inner_pole": 400.0,
      "reference.moves.0.duration": 0.3}),
    ("windup", "Integrator windup: a large fast move",
     "The paper's controller asked for 3 rad in 0.3 s: the move needs far more than ±10 V, the "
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
     "adaptive off) to under 2 %. The dashboard opens a compare view of both runs.",
     {"plant.tip_mass": 0.09, "duration": 6.0, "controller.adaptive.enabled": True,
      "sensors.torque_noise": 0.0005}),
    ("realistic_rod", "A realistic rod: beam mass and three modes",
     "The paper's 3 mm aluminium rod weighs 9.5 g, not nothing: the true plant gets the beam's "
     "mass, three flexible modes (clamped at 14.0, 234 and 750 rad/s; see Analysis) and 1 % "
     "structural damping. The first mode drops from the design's 14.54 rad/s, so the tip "
     "overshoots by 1.6 % and rings for a while (settle_after_move 0.3 s). The gauges measure "
     "the root moment, and the tip estimate theta_m - Gamma/c reads mode 2 with the opposite "
     "sign: at the paper's a = 12 the outer loop passes it at high frequency (gain 3a^2/w0^2 - 1 "
     "= 1.04) and the loop is unstable (spectral radius 1.19: set a back to 12 and watch). "
     "Here a = 8 ~ w0/sqrt(3), where that gain vanishes: stable, with a 15 deg phase margin at "
     "the second mode's crossover near 256 rad/s.",
     {"plant.beam_mass": 0.0095, "plant.modes": 3, "plant.damping_ratio": 0.01,
      "controller.outer_pole": 8.0}),
    ("tip_load", "A load on the tip, then one on the hub",
     "The arm held at 0 (no move) while 0.01 N m pushes the tip from 1 s to 4 s: the outer loop "
     "has no integral action, so the tip settles 0.0278 rad off, T / (c (1 + C_o(0))) = 2.78 "
     "rad per N m with C_o(0) = gamma_0/gamma_2 at the paper's design. From 5 s a 3 N m load on "
     "the hub shaft (three times what the friction holds) is rejected by the inner loop's "
     "integral action: the tip moves by under a milliradian and comes back (the undamped "
     "one-mode beam keeps ringing slightly while the hub sticks).",
     {"reference.moves": [], "duration": 8.0,
      "disturbances": [{"kind": "tip_torque", "start": 1.0, "stop": 4.0, "value": 0.01},
                       {"kind": "hub_torque", "start": 5.0, "stop": None, "value": 3.0}]}),
]


def presets() -> list[dict[str, Any]]:
    base = Scenario()
    return [{"name": n, "title": t, "description": d, "scenario": base.replace(**ch).to_dict()}
            for n, t, d, ch in _PRESETS]
