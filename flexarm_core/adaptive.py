"""Adaptive GPI settings (SPEC 9): the online algebraic identification of omega_0 and the
certainty-equivalence redesign (the estimator itself: `kernel_adaptive`)."""

from __future__ import annotations

from dataclasses import dataclass

from .fields import ScenarioError, spec


@dataclass(frozen=True)
class AdaptiveParams:
    """`controller.adaptive`: identify omega_0 while the first move excites the arm, then
    redesign the outer loop, the hub reference and the feedforward for the estimate.

    The estimator (Becedas, Trapero, Feliu, Sira-Ramirez, IEEE T-SMC B 39(3), 2009) is written
    out in `flexarm_core.kernel_adaptive`.

    Parameters
    ----------
    enabled : bool
        Run the estimator and retune (off: the fixed design, bit for bit).
    threshold : float
        The estimate is declared once |d(t)| >= threshold * (the same double integral of
        |Gamma|): the denominator is not mostly cancellation [-].
    min_window : float
        Shortest identification window, from the first move's start [s].
    max_window : float
        Give up (keep the design, identified_at null) after this window [s].
    blend : float
        The design moves from the assumed to the identified omega_0 over this time [s] (a
        C2 smoothstep in 1/omega_0^2; 0: at once): outer gains, hub reference, feedforward,
        with the outer filter re-initialised at every step so its output is continuous.
    min_tip_mass, max_tip_mass : float
        An estimate meaning a tip mass outside [min, max] is garbage and rejected [kg].
    """

    enabled: bool = spec(False, doc="identify omega_0 online and retune the controller")
    threshold: float = spec(0.5, unit="-", doc="|denominator| / its scale needed to declare",
                            gt=0, le=1)
    min_window: float = spec(0.25, unit="s", doc="shortest identification window", ge=0.01, le=10)
    max_window: float = spec(1.0, unit="s", doc="give up after this window", gt=0, le=60)
    blend: float = spec(0.1, unit="s", doc="bumpless switch of the hub reference", ge=0, le=10)
    min_tip_mass: float = spec(0.005, unit="kg", doc="lightest tip mass an estimate may mean",
                               ge=1e-4, le=100)
    max_tip_mass: float = spec(1.0, unit="kg", doc="heaviest tip mass an estimate may mean",
                               ge=1e-4, le=100)

    def __post_init__(self) -> None:
        if self.max_window < self.min_window:
            raise ScenarioError("controller.adaptive.max_window",
                                f"must be >= min_window ({self.min_window:g} s), got "
                                f"{self.max_window:g}")
        if self.max_tip_mass <= self.min_tip_mass:
            raise ScenarioError("controller.adaptive.max_tip_mass",
                                f"must be > min_tip_mass ({self.min_tip_mass:g} kg), got "
                                f"{self.max_tip_mass:g}")
