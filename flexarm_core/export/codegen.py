"""Source text of the exported controller: the templates shipped in this package, filled with
the constants written out at full precision (%.17g round-trips every double exactly)."""

from __future__ import annotations

from importlib import resources
from string import Template

from .constants import ControllerConstants, sigma_table

__all__ = ["c_sources", "lit", "python_sources"]

MAX_LISTED_MOVES = 8  # the header comment lists this many moves; the tables hold them all


def lit(v: float) -> str:
    """A double as a C / Python literal that reads back as the same double."""
    s = f"{float(v):.17g}"  # %.17g
    return s if any(ch in s for ch in ".en") else s + ".0"


def _clit(v: float) -> str:
    """A C constant of the controller's arithmetic type: the full double, converted once at
    compile time (explicitly, so a float build compiles clean under -Wfloat-conversion)."""
    return f"(real){lit(v)}"


def _template(name: str) -> Template:
    text = resources.files(__package__).joinpath("templates", name).read_text(encoding="utf-8")
    return Template(text)


def _g(v: float, digits: int = 4) -> str:
    return f"{v:.{digits}g}"


def _provenance(k: ControllerConstants, prefix: str) -> str:
    """What the controller was generated from, one comment line each."""
    sc = k.scenario
    pl = sc["plant"]
    lines = [
        f"Design:      outer pole a = {_g(k.outer_pole)} rad/s (x3), inner pole p = "
        f"{_g(k.inner_pole)} rad/s (x4), designed for a tip mass of {_g(k.design_tip_mass)} kg",
        f"             (omega_0 = {_g(k.w2 ** 0.5)} rad/s), both loops discretised by "
        f"{k.discretization}",
        f"Known plant: k = {_g(pl['motor_constant'])} N m/V, n = {_g(pl['gear_ratio'])}, "
        f"J = {_g(pl['motor_inertia'])} kg m^2, nu = {_g(pl['viscous_friction'])} N m s, "
        f"c = {_g(pl['stiffness'])} N m, L = {_g(pl['length'])} m",
        f"Sample time: Ts = {_g(k.sample_time, 6)} s ({_g(1.0 / k.sample_time, 6)} Hz); "
        f"voltage limit {_g(k.voltage_limit)} V",
        f"Options:     anti-windup {'on' if k.anti_windup else 'off'}; computation delay "
        f"{k.computation_delay} sample{'s' if k.computation_delay != 1 else ''}",
        f"Reference:   {len(k.moves)} move{'s' if len(k.moves) != 1 else ''} of the tip "
        "(rest to rest, 9th-degree polynomial):",
    ]
    if not k.scenario["reference"]["moves"]:
        lines[-1] = "Reference:   no move: the tip held at its initial angle (as a move of zero size)"
    for frm, to, start, dur in k.moves[:MAX_LISTED_MOVES] if k.scenario["reference"]["moves"] else ():
        lines.append(f"             {_g(frm, 6)} -> {_g(to, 6)} rad, from t = {_g(start, 6)} s "
                     f"for {_g(dur, 6)} s")
    if len(k.moves) > MAX_LISTED_MOVES:
        lines.append(f"             ... and {len(k.moves) - MAX_LISTED_MOVES} more (all in the "
                     "move tables)")
    lines.append("The true tip mass, beam, friction, loads and sensor models of the scenario are the "
                 "simulation's, not the controller's.")
    return "".join(f"{prefix}{line}".rstrip() + "\n" for line in lines)


def _common(k: ControllerConstants) -> dict[str, str]:
    g2, g1, g0 = k.gamma
    a3, a2, a1, a0 = k.alpha
    ts_us = k.sample_time * 1e6
    exact_us = abs(ts_us - round(ts_us)) <= 1e-9 * ts_us
    return {
        "version": k.version, "digest": k.digest,
        "ts": lit(k.sample_time), "ts_h": lit(k.sample_time), "ts_text": _g(k.sample_time, 6),
        "ts_us": str(round(ts_us)) + "UL",
        "ts_us_note": "" if exact_us else f", rounded from {ts_us:.6g} us",
        "umax": lit(k.voltage_limit), "umax_h": lit(k.voltage_limit), "umax_text": _g(k.voltage_limit, 6),
        "delay": str(k.computation_delay),
        "delay_text": ("u_k applied over [t_k+1, t_k+2) (the value returned is the one computed "
                       "at the previous call)") if k.computation_delay else
                      "u_k applied over [t_k, t_k+1), at once",
        "design_tip_mass": _g(k.design_tip_mass), "inv_w2_text": f"{1.0 / k.w2:.4g}",
        "inv_a_text": f"{1.0 / k.A:.4g}", "b_over_a_text": f"{k.B / k.A:.4g}",
        "w2": lit(k.w2), "A": lit(k.A), "B": lit(k.B), "c": lit(k.stiffness), "kn": lit(k.kn),
        "outer_pole": _g(k.outer_pole), "inner_pole": _g(k.inner_pole),
        "gamma_2": _g(g2, 6), "gamma_1": _g(g1, 6), "gamma_0": _g(g0, 6),
        "alpha_3": _g(a3, 6), "alpha_2": _g(a2, 6), "alpha_1": _g(a1, 6), "alpha_0": _g(a0, 6),
        "method": k.discretization,
        "bo0": lit(k.bo[0]), "bo1": lit(k.bo[1]), "ao1": lit(k.ao[1]),
        "bi0": lit(k.bi[0]), "bi1": lit(k.bi[1]), "bi2": lit(k.bi[2]),
        "ai1": lit(k.ai[1]), "ai2": lit(k.ai[2]),
        "anti_windup": "1" if k.anti_windup else "0",
        "anti_windup_py": "True" if k.anti_windup else "False",
        "anti_windup_text": "on" if k.anti_windup else "off in this scenario",
        "n_moves": str(len(k.moves)), "k_freeze": str(k.k_freeze),
    }


def _c_list(values: list[str], per_line: int = 4) -> str:
    if len(values) <= per_line:
        return ", ".join(values)
    rows = [", ".join(values[i : i + per_line]) for i in range(0, len(values), per_line)]
    return "\n    " + ",\n    ".join(rows) + "\n"


def c_sources(k: ControllerConstants) -> dict[str, str]:
    """flexarm_controller.h / .c and the host-side flexarm_replay.c."""
    sub = _common(k)
    for key in ("ts", "w2", "A", "B", "c", "kn", "umax", "bo0", "bo1", "ao1", "bi0", "bi1", "bi2",
                "ai1", "ai2"):
        sub[key] = "(real)" + sub[key]
    sub["provenance"] = _provenance(k, " * ")
    sub["move_from"] = _c_list([_clit(m[0]) for m in k.moves])
    sub["move_to"] = _c_list([_clit(m[1]) for m in k.moves])
    sub["move_start"] = _c_list([_clit(m[2]) for m in k.moves])
    sub["move_duration"] = _c_list([_clit(m[3]) for m in k.moves])
    sub["move_t_off"] = _c_list([_clit(ks * k.sample_time - m[2])
                                 for ks, m in zip(k.move_k_start, k.moves, strict=True)])
    sub["move_k_start"] = _c_list([f"{v}UL" for v in k.move_k_start], 8)
    sub["move_k_done"] = _c_list([f"{v}UL" for v in k.move_k_done], 8)
    sub["k_freeze"] = f"{k.k_freeze}UL"
    sub["sigma"] = ",\n".join("    {" + ", ".join(lit(v) for v in row) + "}"
                              for row in sigma_table())
    return {
        "flexarm_controller.h": _template("flexarm_controller.h.tmpl").substitute(sub),
        "flexarm_controller.c": _template("flexarm_controller.c.tmpl").substitute(sub),
        "flexarm_replay.c": _template("flexarm_replay.c.tmpl").substitute(sub),
    }


def python_sources(k: ControllerConstants) -> dict[str, str]:
    """flexarm_controller.py (pure Python, no numpy) and the host-side flexarm_replay.py."""
    sub = _common(k)
    sub["provenance"] = _provenance(k, "")
    sub["moves_py"] = "\n" + "".join(
        f"    ({lit(m[0])}, {lit(m[1])}, {lit(m[2])}, {lit(m[3])}),\n" for m in k.moves)
    sub["move_k_start_py"] = ", ".join(str(v) for v in k.move_k_start) + ","
    sub["move_t_off_py"] = ", ".join(lit(ks * k.sample_time - m[2])
                                     for ks, m in zip(k.move_k_start, k.moves, strict=True)) + ","
    sub["move_k_done_py"] = ", ".join(str(v) for v in k.move_k_done) + ","
    sub["sigma_py"] = "".join("    (" + ", ".join(lit(v) for v in row) + "),\n"
                              for row in sigma_table()).rstrip("\n")
    return {
        "flexarm_controller.py": _template("flexarm_controller.py.tmpl").substitute(sub),
        "flexarm_replay.py": _template("flexarm_replay.py.tmpl").substitute(sub),
    }
