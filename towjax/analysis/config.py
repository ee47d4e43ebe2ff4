"""The ``[simulation]`` section every system's configuration shares, declared once.

``SimulationSection`` is a ``towjax.core.config.ConfigModel`` whose solver choices are the
integrators' own table (``towjax.analysis.common.SOLVERS`` and ``FIXED_STEP_SOLVERS``), so a
system's accepted solvers cannot drift from what ``simulate`` runs. Keys (units in the names):

    t_end_s    run length [s] (> 0)
    save_dt_s  output interval [s] (> 0; must divide t_end_s)
    solver     a diffrax solver name or the fixed-step "rk4"
    adaptive   adaptive steps (diffrax solvers)
    dt0_s      first step [s]; the constant step of "rk4", which must divide save_dt_s
    rtol, atol the adaptive step's tolerances (> 0)
    max_steps  the step bound (integer >= 1)

A system with more keys subclasses it (the tug's elastic line adds ``step_fraction``) and adds
its own cross-field rules as model validators. ``check_simulation(table)`` validates one section
on its own. ``MetricsSection`` is the ``[metrics]`` section (``window_start_s`` [s], >= 0) and
``WINDOW_WITHIN_RUN`` the rule that the window starts before the run ends (a
``towjax.core.config.Rule`` for ``check_all``).
"""

from __future__ import annotations

from typing import Any

from pydantic import model_validator

from towjax.analysis.common import FIXED_STEP_SOLVERS, SOLVERS
from towjax.core.config import ConfigModel, Count, NonNegative, Positive, Rule, field_errors, literal_of
from towjax.core.config import check as config_check

__all__ = ["SOLVER_NAMES", "WINDOW_WITHIN_RUN", "MetricsSection", "SimulationSection", "check_simulation", "divides"]

SOLVER_NAMES: tuple[str, ...] = (*sorted(SOLVERS), *FIXED_STEP_SOLVERS)


def divides(whole: float, part: float) -> bool:
    """Whether ``part`` goes a whole number (>= 1) of times into ``whole``, to 1e-9 relative."""
    k = whole / part
    return round(k) >= 1 and abs(k - round(k)) <= 1e-9 * max(1.0, k)


class SimulationSection(ConfigModel):
    """[simulation]: a diffrax solver (adaptive or not) or the fixed-step "rk4", whose constant
    step ``dt0_s`` must divide ``save_dt_s``, which must divide ``t_end_s``."""

    t_end_s: Positive = None
    """Length of the run, from t = 0."""
    save_dt_s: Positive = None
    """Interval of the saved samples; must divide `t_end_s`."""
    solver: literal_of(SOLVER_NAMES) = None  # type: ignore[valid-type]
    """Integrator: a diffrax solver, or "rk4", the fixed-step classical Runge-Kutta path."""
    adaptive: bool = None
    """Adaptive steps with PID step-size control to `rtol` / `atol` (diffrax solvers); false: constant `dt0_s`."""
    dt0_s: Positive = None
    """First step of an adaptive run; the constant step of a fixed-step one ("rk4": must divide `save_dt_s`)."""
    rtol: Positive = None
    """Relative tolerance of the adaptive step [-]."""
    atol: Positive = None
    """Absolute tolerance of the adaptive step, in the state's SI units [-]."""
    max_steps: Count = None
    """Bound on the solver's steps in one adaptive run (the work limit counts it) [-]."""

    @model_validator(mode="after")
    def _steps_divide(self) -> SimulationSection:
        errors = []
        t_end, dt, step = self.t_end_s, self.save_dt_s, self.dt0_s
        if t_end is not None and dt is not None and not divides(t_end, dt):
            errors.append(("save_dt_s", f"must divide t_end_s = {t_end}, got {dt}"))
        if self.solver in FIXED_STEP_SOLVERS and step is not None and dt is not None and not divides(dt, step):
            errors.append(("dt0_s", f"the fixed step of {self.solver!r} must divide save_dt_s = {dt}, got {step}"))
        if errors:
            raise field_errors(*errors)
        return self


class _SimulationOnly(ConfigModel):
    simulation: SimulationSection = None


def check_simulation(table: Any) -> list[tuple[str, str]]:
    """Every problem of a ``[simulation]`` table, as (``simulation.<key>``, message)."""
    return config_check(_SimulationOnly, {"simulation": table})


class MetricsSection(ConfigModel):
    """[metrics]: the start of the window the metrics are taken over [s]."""

    window_start_s: NonNegative = None
    """Start of the window the metrics (peaks, amplitudes, means) are taken over; before `simulation.t_end_s`."""


def _window_within_run(cfg: Any) -> list[tuple[str, str]]:
    start, t_end = cfg["metrics"]["window_start_s"], cfg["simulation"]["t_end_s"]
    return [] if start < t_end else [("metrics.window_start_s", f"must lie in [0, t_end_s), got {start!r}")]


# the metrics window starts before the run ends (else it holds no sample)
WINDOW_WITHIN_RUN = Rule(("metrics.window_start_s", "simulation.t_end_s"), _window_within_run)
