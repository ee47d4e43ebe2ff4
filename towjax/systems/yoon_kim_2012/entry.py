"""The scenario schema, the case builder and the registry entry of the yoon_kim_2012 system.

Scenario file (units in the key names; every key optional, the defaults are seed 001's data and
the documented assumptions of ``towjax/systems/yoon_kim_2012/yoon_kim_2012.toml``)::

    system = "yoon_kim_2012"
    [manoeuvre]
    type = "course_change"      # "straight" | "course_change" | "zigzag" | "turning"
    direction = "port"          # "port" | "starboard"
    start_s = 300.0             # straight running before the manoeuvre (Table 3)
    heading_change_deg = 45.0   # course change: new course; zig-zag: check heading
    rudder_deg = 35.0           # zig-zag / turning rudder angle
    G1 = 2.0                    # PD autopilot: delta = -G1 (psi - psi_target) - G2 r
    G2_s = 10.0
    [towline]
    length_m = 115.0, diameter_m = 0.05, mass_per_length_kg_per_m = 1.725 (in air),
    volume_diameter_m = 0.040 (buoyancy), axial_stiffness_N = 1.57e6, breaking_load_t = 16.0,
    elements = 11, damping_ratio = 0.5 (towjax.physics.towline_elastic documents each reading)
    [tug] / [barge]
    resistance_coefficient, tow_point_x_m, tow_point_z_m (and the tug's roll_damping_ratio)
    barge: hull_model = "captive_2Bs" (default: seed 000's captive-test MMG derivatives of the
    barge with skegs) | "captive_2B" (the same barge bare) | "kijima" (the paper's formulae) |
    "crossflow" (Kijima's linear derivatives + cross-flow drag), crossflow_cd
    [propeller]
    design_speed_mps = 2.0      # the pitch is set so that the tow runs at this speed
    [initial]
    tow_point_distance_m = 30.0 # horizontal distance of the tow points at rest (<= the line length)
    [waves]                     # towjax.environment.config; an empty table is calm water
    [current]                   # speed_kn, direction_deg (flowing TO, from north)
    [simulation]
    t_end_s = 600.0, save_dt_s = 1.0, step_fraction = 1.0 (of the line's stable step)
    integrator = "rk4"          # "rk4" (the reference) | "implicit" (issue 31, model.implicit_step)
    implicit_dt_s = 0.025       # the implicit integrator's step; must divide the 0.5 s sample period

The fixed RK4 step is the largest divisor of the sample period (0.5 s) not above step_fraction
times ``towline_elastic.stable_time_step`` of the line (its fastest mode): an explicit step
chosen from the stiffness, elements and mass of each case, so a stiffer or finer line gets a
smaller step and no case runs above its stability limit.
"""

from __future__ import annotations

import math
from functools import cache
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import Field, model_validator

import towjax.systems.tug_towline_barge.presets as tug_presets
from towjax import presets as presets_module
from towjax.analysis.config import MetricsSection
from towjax.core.config import ConfigModel, Finite, NonNegative, Positive, field_errors
from towjax.core.config import check as config_check
from towjax.core.registry import Case, ConfigError, Configuration, Outputs, SimulationOptions, SystemEntry
from towjax.environment.config import build_current, build_waves, check_current, check_waves
from towjax.systems.tug_towline_barge.schema import CrossflowCoefficient

NAME = "yoon_kim_2012"
PRESET_FILE = "yoon_kim_2012.toml"
SAMPLE_PERIOD = 0.5  # s, the zig-zag switch's check interval
RELATIVE_SPEED = 5.0  # m/s, the largest line speed through the water the drag's step limit allows for
# s: the implicit integrator's default step (issue 31), a divisor of SAMPLE_PERIOD: the default
# case's metrics within 0.45 % of RK4's at 0.025 and 0.05 s, but only at 0.025 s does the slack
# line's end segment at the tug follow RK4 before the tow is taken up (onset 40 s; at 0.05 s the
# two Newton iterations do not converge across its slack/taut switch, onset 34 s)
IMPLICIT_DT = 0.025


@cache
def preset() -> dict[str, Any]:
    """The seed's tables and the assumptions (``towjax/systems/yoon_kim_2012/yoon_kim_2012.toml``)."""
    return presets_module.load(PRESET_FILE, __package__)


def default_config() -> dict[str, Any]:
    p = preset()
    a = p["assumptions"]
    return {
        "manoeuvre": {"type": "straight", "direction": "port", "start_s": p["scenario"]["start_s"],
                      "heading_change_deg": p["scenario"]["course_change_deg"], "rudder_deg": 35.0,
                      "G1": a["autopilot_G1"], "G2_s": a["autopilot_G2_s"]},
        "towline": {"length_m": p["towline"]["length_m"], "diameter_m": p["towline"]["diameter_m"],
                    "mass_per_length_kg_per_m": p["towline"]["mass_per_length_kg_per_m"],
                    "volume_diameter_m": a["volume_diameter_m"], "axial_stiffness_N": a["axial_stiffness_N"],
                    "breaking_load_t": p["towline"]["breaking_load_t"], "elements": p["towline"]["elements"],
                    "damping_ratio": p["towline"]["damping_ratio"]},
        "tug": {"resistance_coefficient": a["tug_resistance_coefficient"],
                "tow_point_x_m": p["tug"]["tow_point_x_m"], "tow_point_z_m": p["tug"]["tow_point_z_m"],
                "roll_damping_ratio": a["roll_damping_ratio"]},
        "barge": {"resistance_coefficient": a["barge_resistance_coefficient"],
                  "tow_point_x_m": p["barge"]["tow_point_x_m"], "tow_point_z_m": p["barge"]["tow_point_z_m"],
                  "hull_model": DEFAULT_BARGE_HULL_MODEL},
        "bridle": {"legs": 0, "apex_distance_over_B": 1.0, "bow_spread_over_B": 1.0, "tow_angle_deg": 0.0,
                   "leg_axial_stiffness_N": a["axial_stiffness_N"]},
        "propeller": {"design_speed_mps": a["design_speed_mps"]},
        "initial": {"tow_point_distance_m": a["tow_point_distance_m"]},
        "waves": {},
        "current": {"speed_kn": 0.0, "direction_deg": 90.0},
        "simulation": {"t_end_s": 600.0, "save_dt_s": 1.0, "step_fraction": 1.0},
        "metrics": {"window_start_s": 0.0},
    }  # fmt: skip


# ---- schema -----------------------------------------------------------------------------------------


class ManoeuvreSection(ConfigModel):
    type: Literal["straight", "course_change", "zigzag", "turning"] | None = None
    """The manoeuvre: straight running, a course change by the PD autopilot, a zig-zag or a turning circle."""
    direction: Literal["port", "starboard"] | None = None
    """Side of the course change, the zig-zag's first rudder or the turn."""
    start_s: NonNegative | None = None
    """Straight running before the manoeuvre starts (Table 3)."""
    heading_change_deg: Positive | None = None
    """Course change: the change of course; zig-zag: the heading at which the rudder is reversed."""
    rudder_deg: Positive | None = None
    """Rudder angle of the zig-zag and the turning circle."""
    G1: NonNegative | None = None
    """Proportional gain of the PD autopilot, delta = -G1 (psi - psi_target) - G2 r [-]."""
    G2_s: NonNegative | None = None
    """Derivative gain G2 of the PD autopilot."""


# the structural damping of the line's axial modes as a ratio of critical (the seed: 0.5): at most
# critical, where the modes no longer oscillate; above it the explicit step (``time_step``) falls
# as 1 / (2 zeta omega) without bound (issue 30's fuzzing found 1e300 dividing by zero)
LineDampingRatio = Annotated[float, Field(ge=0, le=1)]


# the line's elements: 1e300 (an integral float) overflowed the jitted build (issue 30's fuzzing); the
# stable step shrinks with the element length, so a few hundred are already a long run
Elements = Annotated[int, Field(ge=1, le=1000)]


class TowlineSection(ConfigModel):
    length_m: Positive | None = None
    """Unstretched towline length."""
    diameter_m: Positive | None = None
    """Line diameter, for its drag."""
    mass_per_length_kg_per_m: Positive | None = None
    """Mass per metre of line, in air."""
    volume_diameter_m: Positive | None = None
    """Diameter of the line's displaced volume, for its buoyancy."""
    axial_stiffness_N: Positive | None = None
    """Axial stiffness EA (the seed gives none: the breaking load at 10 % strain, a fibre rope)."""
    breaking_load_t: Positive | None = None
    """Breaking load, in tonnes-force: a tension above it flags the run's first break."""
    elements: Elements | None = None
    """Elements of the elastic multi-element line (the stable step shrinks with their length) [-]."""
    damping_ratio: LineDampingRatio | None = None
    """Structural damping of the line's axial modes, of critical [-]."""


class TugSection(ConfigModel):
    resistance_coefficient: Finite | None = None
    """The tug's resistance coefficient X'_uu = R / ((1/2) rho L d U^2), negative (Kijima hull) [-]."""
    tow_point_x_m: Finite | None = None
    """Tow point from the body origin (midship, waterline, centre line), forward positive."""
    tow_point_z_m: Finite | None = None
    """Height of the tow point above the waterline (up positive)."""
    roll_damping_ratio: NonNegative | None = None
    """Viscous roll damping of the tug (bilge, skeg), of critical, added to the radiation damping [-]."""


# the barge's hull force models (issue 26): "kijima" Kijima et al.'s (1990) formulae (the paper's);
# "crossflow" Kijima's linear derivatives with the sections' cross-flow drag for the nonlinear part
# (``physics.hull_crossflow.kijima_hull_forces``: the barge's L / B = 3.2 is outside Kijima's 4-8);
# C_D's bounds are seed 000's (``tug_towline_barge.schema.CrossflowCoefficient``: 0 < C_D <= 6);
# "captive_2Bs" / "captive_2B" the MMG derivatives from captive model tests of Fitriadhy & Yasukawa's
# (2011, Table 2) barge with skegs / bare (seed 000's presets, ``_barge_captive``)
CAPTIVE_BARGES: dict[str, str] = {"captive_2Bs": "2Bs", "captive_2B": "2B"}  # hull_model -> seed 000's preset
# the default (issue 26): the captive-test derivatives of the barge with skegs. MODEL CHOICE: the
# paper's Kijima formulae are regressions on conventional ships of L/B 4-8; seed 001's barge (L/B
# 3.2) is outside, and there they give N'rr = 0.5 C_b B / L - 0.09 = +0.043, a yaw damping that
# vanishes at r' = 0.49 (docs/yoon_kim_2012.md, the barge's hull models); the captive derivatives were
# measured on a barge of similar L/B (2.86) and C_b (0.924), with skegs, as towed barges carry.
# ASSUMPTIONS left open: seed 001 states no skegs, and the two barges' B/d differ (15 and 7.8).
# "kijima" stays selectable as the paper's model.
DEFAULT_BARGE_HULL_MODEL = "captive_2Bs"


class BargeSection(ConfigModel):
    resistance_coefficient: Finite | None = None
    """The barge's resistance coefficient X'_uu = R / ((1/2) rho L d U^2), negative [-]."""
    tow_point_x_m: Finite | None = None
    """Tow point from the body origin (midship, waterline, centre line), forward positive."""
    tow_point_z_m: Finite | None = None
    """Height of the tow point above the waterline (up positive)."""
    hull_model: Literal["kijima", "crossflow", "captive_2Bs", "captive_2B"] | None = None
    """Hull force model: "captive_2Bs" (default) / "captive_2B" the MMG derivatives of a barge of similar
    form from captive model tests, Fitriadhy & Yasukawa's (2011, Table 2) barge with skegs / bare (L/B 2.86,
    C_b 0.92; seed 000's presets), on this barge's L, d and resistance coefficient (`physics.hull_mmg`);
    "kijima" Kijima et al.'s (1990) formulae (the paper's; outside their L/B range, 4-8, on this barge);
    "crossflow" Kijima's linear derivatives with the sections' cross-flow drag for large drift and yaw rate
    (`physics.hull_crossflow`)."""
    crossflow_cd: CrossflowCoefficient | None = None
    """Lateral drag coefficient C_D in pure sway of the cross-flow model; left out: UFC 4-159-03's deep-water value
    from the barge's dimensions (0.426) [-]."""

    @model_validator(mode="after")
    def _cd_with_crossflow(self) -> BargeSection:
        if self.crossflow_cd is not None and self.hull_model != "crossflow":
            raise field_errors(("crossflow_cd", 'only the cross-flow hull model takes it (hull_model = "crossflow"), '
                                f"got {self.crossflow_cd!r}"))  # fmt: skip
        return self


class BridleSection(ConfigModel):
    """[bridle] (issue 14): ``legs`` 0 (the line ends at the barge's tow point) or 2 (a bridle of
    two elastic legs from bow points at the tow point's x and height, ``bow_spread_over_B``
    breadths apart, to an apex ``apex_distance_over_B`` breadths from their middle at
    ``tow_angle_deg`` from the centreline, + starboard); each leg of axial stiffness
    ``leg_axial_stiffness_N`` (default: the towline's EA, the same rope), pulling only when taut
    (``physics.bridle.Bridle``)."""

    legs: Literal[0, 2] | None = None
    """0: the line ends at the barge's tow point; 2: a bridle of two elastic legs."""
    apex_distance_over_B: Positive | None = None
    """Distance of the apex from the middle of the bow points."""
    bow_spread_over_B: Positive | None = None
    """Distance between the bow points, at most B (on the deck)."""
    tow_angle_deg: Finite | None = None
    """Direction of the apex from the centreline, positive to starboard, in (-90, 90)."""
    leg_axial_stiffness_N: Positive | None = None
    """Axial stiffness of each leg (the default: the towline's EA, the same rope); a leg pulls only when taut."""

    @model_validator(mode="after")
    def _rules(self) -> BridleSection:
        errors = []
        if self.tow_angle_deg is not None and not -90.0 < self.tow_angle_deg < 90.0:
            errors.append(("tow_angle_deg", f"must lie in (-90, 90) deg (the apex ahead of the bow), got "
                                            f"{self.tow_angle_deg!r}"))  # fmt: skip
        if self.bow_spread_over_B is not None and self.bow_spread_over_B > 1.0:
            errors.append(("bow_spread_over_B", f"must lie in (0, 1] (bow points on the deck), got "
                                                f"{self.bow_spread_over_B!r}"))  # fmt: skip
        if errors:
            raise field_errors(*errors)
        return self


class PropellerSection(ConfigModel):
    design_speed_mps: Positive | None = None
    """The pitch is set so that the tow runs straight at this speed."""


class InitialSection(ConfigModel):
    tow_point_distance_m: Positive | None = None
    """Horizontal distance of the tow points at rest; the line must reach it."""


class SimulationSection(ConfigModel):
    t_end_s: Positive | None = None
    """Length of the run; a whole multiple of `save_dt_s`."""
    save_dt_s: Positive | None = None
    """Interval of the saved samples; a whole multiple of the 0.5 s sample period."""
    step_fraction: Positive | None = None
    """The fixed RK4 step as a fraction of the line's stable step, in (0, 1] [-]."""
    integrator: Literal["rk4", "implicit"] | None = None
    """"rk4" (when left out): explicit RK4 at the line's stable step (the reference); "implicit":
    the line by generalised-alpha at `implicit_dt_s`, the bodies by RK4 at that step (issue 31)."""
    implicit_dt_s: Positive | None = None
    """The step of the implicit integrator (0.025 s when left out); it must divide the 0.5 s sample period."""

    @model_validator(mode="after")
    def _rules(self) -> SimulationSection:
        errors = []
        if self.implicit_dt_s is not None:
            k = SAMPLE_PERIOD / self.implicit_dt_s
            if abs(k - round(k)) > 1e-9 * max(k, 1.0) or round(k) < 1:
                errors.append(("implicit_dt_s", f"must divide the {SAMPLE_PERIOD} s sample period (0.5 / n s), got "
                                                f"{self.implicit_dt_s!r}"))  # fmt: skip
        if self.step_fraction is not None and self.step_fraction > 1.0:
            errors.append(
                ("step_fraction", f"must be in (0, 1] (a fraction of the stable step), got {self.step_fraction!r}")
            )
        if self.save_dt_s is not None:
            k = self.save_dt_s / SAMPLE_PERIOD
            if abs(k - round(k)) > 1e-9 or round(k) < 1:
                errors.append(("save_dt_s", f"must be a whole multiple of the {SAMPLE_PERIOD} s sample period, got "
                                            f"{self.save_dt_s!r}"))  # fmt: skip
            elif self.t_end_s is not None:
                n = self.t_end_s / self.save_dt_s
                if abs(n - round(n)) > 1e-9 or round(n) < 1:  # 1e-300 s saved no sample (issue 30's fuzzing)
                    errors.append(("t_end_s", f"must be a whole multiple (>= 1) of save_dt_s = {self.save_dt_s:g}, "
                                              f"got {self.t_end_s!r}"))  # fmt: skip
        if errors:
            raise field_errors(*errors)
        return self


class Scenario(ConfigModel):
    system: Literal["yoon_kim_2012"] | None = None
    manoeuvre: ManoeuvreSection | None = None
    towline: TowlineSection | None = None
    tug: TugSection | None = None
    barge: BargeSection | None = None
    bridle: BridleSection | None = None
    propeller: PropellerSection | None = None
    initial: InitialSection | None = None
    waves: dict | None = None
    """The shared `[waves]` table, checked by `towjax.environment.config.check_waves` (the keys of
    towfish_two_stage's [waves]); an empty table is calm water."""
    current: dict | None = None
    """The shared `[current]` table, `towjax.environment.config.CurrentSection`: `speed_kn`, `direction_deg` (flowing
    TO, from north), `profile`, `profile_depth_m`."""
    simulation: SimulationSection | None = None
    metrics: MetricsSection | None = None


def check(config: dict[str, Any]) -> list[tuple[str, str]]:
    """Every problem of a merged configuration as (dotted path, message), before anything is built."""
    errors = config_check(Scenario, config)
    waves = config.get("waves")
    if isinstance(waves, dict) and waves:
        errors += check_waves(waves)
    current = config.get("current")
    if isinstance(current, dict):
        errors += check_current(current)
    # cross-section rule: the line must reach between the tow points at the start (values left out
    # of a partial configuration, as the sweep engine's probes are, take the defaults); it runs
    # beside the other errors unless one of its inputs has an error of its own (issue 30: every
    # problem at once)
    inputs = ("towline.length_m", "initial.tow_point_distance_m", "bridle", "barge.tow_point_z_m", "tug.tow_point_z_m")
    if any(p == i or p.startswith(i + ".") or i.startswith(p + ".") for p, _ in errors for i in inputs):
        return errors
    defaults = default_config()

    def value(section: str, key: str) -> float:
        table = config.get(section)
        v = table.get(key) if isinstance(table, dict) else None
        return float(defaults[section][key] if v is None else v)

    length, distance = value("towline", "length_m"), value("initial", "tow_point_distance_m")
    legs = (config.get("bridle") or {}).get("legs", 0)
    if legs == 2:  # the line runs from the tug to the apex, which lies ahead of the bow points
        reach = value("bridle", "apex_distance_over_B") * preset()["barge"]["breadth_m"]
        if reach >= distance:
            errors.append(("bridle.apex_distance_over_B", f"puts the apex {reach:g} m ahead of the bow points, at or "
                                                          "past "
                                                          f"the tug's tow point {distance:g} m ahead "
                                                          "(initial.tow_point_distance_m)"))  # fmt: skip
            return errors
    chord = math.hypot(distance, value("barge", "tow_point_z_m") - value("tug", "tow_point_z_m"))
    if length < chord:
        errors.append(
            (
                "towline.length_m",
                f"must be >= the {chord:g} m between the tow points at the start "
                f"(initial.tow_point_distance_m = {distance:g}), got {length!r}",
            )
        )
    return errors


# ---- build --------------------------------------------------------------------------------------------


@cache
def _hydro(name: str) -> Any:
    from towjax.hydro.database import load

    return load(name)


@cache
def _radiation() -> Any:
    """The tug's heave-roll-pitch radiation memory fitted once per process (numpy/scipy): ERA of
    order <= 6 on K(t) over 30 s (the tug's heave, roll and pitch kernels have decayed to < 1 % by
    then); cross terms below 2 % of the diagonal damping left out (the Wigley hull is symmetric
    fore and aft, so heave-pitch and roll-pitch coupling are zero up to the mesh's noise). Fit
    errors (damping, added mass over the energetic band, impulse response): heave 0.9 %, 3.8 %,
    0.8 %; roll 2.1 %, 0.8 %, 1.8 %; pitch 0.9 %, 2.0 %, 1.5 %."""
    from towjax.physics.radiation import fit_radiation

    db = _hydro("tug_yoon_kim")
    import equinox as eqx

    model = fit_radiation(np.asarray(db.frequency), np.asarray(db.added_mass), np.asarray(db.damping),
                          np.asarray(db.added_mass_inf), dofs=(2, 3, 4), order=6, t_max=30.0,
                          coupling_threshold=0.02).model  # fmt: skip
    return eqx.tree_at(lambda m: m.added_mass_inf, model, _symmetric(np.asarray(model.added_mass_inf)))


def _symmetric(matrix: np.ndarray) -> np.ndarray:
    """A (3, 3) heave-roll-pitch matrix with the port-starboard antisymmetric couplings (roll with
    heave and pitch) set to zero: they vanish for a hull symmetric about its centre plane and are
    mesh noise in the database (a few 1e-4 of the diagonal), which would break mirror symmetry."""
    out = np.array(matrix, dtype=float)
    out[1, [0, 2]] = 0.0
    out[[0, 2], 1] = 0.0
    return out


def _calm_waves(n: int = 10) -> Any:
    from towjax.physics.wave_kinematics import GRAVITY, WaveComponents

    z = np.zeros(n)
    w = np.linspace(0.5, 1.5, n)
    return WaveComponents(amplitude=z, frequency=w, wavenumber=w**2 / GRAVITY, phase=z, direction=z,
                          depth=np.asarray(np.inf), gravity=np.asarray(GRAVITY))  # fmt: skip


def build_system(config: dict[str, Any], seed: int = 0) -> Any:
    """The ``YoonKimTow`` of a checked configuration (numpy leaves)."""
    import jax.numpy as jnp

    from towjax.physics import towline_elastic
    from towjax.physics.hull_kijima import kijima_hull
    from towjax.physics.propeller import Propeller, pitch_for_thrust
    from towjax.physics.rudder import Rudder
    from towjax.systems.yoon_kim_2012.model import Barge, Manoeuvre, Tug, YoonKimTow

    p, a = preset(), preset()["assumptions"]
    rho, g = 1025.0, 9.80665
    f = np.asarray

    def hull_of(section: str, db_name: str) -> tuple[Any, dict[str, float]]:
        t, c = p[section], config[section]
        L, B, d = t["L_overall_m"], t["breadth_m"], t["draft_m"]
        mass = 1e3 * t["displacement_t"]
        db = _hydro(db_name)
        a0 = np.asarray(db.added_mass)[0]  # lowest frequency: the manoeuvring (low-frequency) added masses
        mx_prime = a0[0, 0] / (0.5 * rho * L * L * d)
        hull = kijima_hull(L, B, d, mass / rho, c["resistance_coefficient"], mx_prime)
        return jax_np(hull), {"L": L, "B": B, "d": d, "mass": mass, "a0": a0}

    def jax_np(tree: Any) -> Any:
        import jax

        return jax.tree.map(np.asarray, tree)

    tug_hull, td = hull_of("tug", "tug_yoon_kim")
    barge_hull, bd = hull_of("barge", "barge_yoon_kim")
    ct, cb = config["tug"], config["barge"]
    m1, L1, B1 = td["mass"], td["L"], td["B"]
    radiation = _radiation()
    db1 = _hydro("tug_yoon_kim")
    ixx, iyy, izz = m1 * (a["kxx_over_B"] * B1) ** 2, m1 * (a["kyy_over_L"] * L1) ** 2, m1 * (a["kzz_over_L"] * L1) ** 2
    c44 = float(np.asarray(db1.hydrostatic_stiffness)[3, 3])
    a44 = float(np.asarray(radiation.added_mass_inf)[1, 1])
    roll_damping = 2.0 * ct["roll_damping_ratio"] * math.sqrt(c44 * (ixx + a44))
    tug = Tug(
        hull=tug_hull, mass=f(m1), inertia_z=f(izz), added_mass_surge=f(td["a0"][0, 0]),
        added_mass_sway=f(td["a0"][1, 1]), added_inertia_yaw=f(td["a0"][5, 5]),
        vertical_mass=np.diag([m1, ixx, iyy]), roll_damping=f(roll_damping),
        vertical_stiffness=_symmetric(np.asarray(db1.hydrostatic_stiffness)[2:5, 2:5]),
        tow_point_x=f(float(ct["tow_point_x_m"])), tow_point_z=f(float(ct["tow_point_z_m"])),
        hull_force_depth=f(a["hull_force_depth_over_draft"] * td["d"]), rudder_depth=f(a["rudder_depth_m"]),
        sway_roll_added_mass=f(td["a0"][3, 1]),
    )  # fmt: skip
    m2, L2 = bd["mass"], bd["L"]
    barge = Barge(
        hull=barge_hull, mass=f(m2), inertia_z=f(m2 * (a["kzz_over_L"] * L2) ** 2),
        added_mass_surge=f(bd["a0"][0, 0]), added_mass_sway=f(bd["a0"][1, 1]), added_inertia_yaw=f(bd["a0"][5, 5]),
        tow_point_x=f(float(cb["tow_point_x_m"])), tow_point_z=f(float(cb["tow_point_z_m"])),
        crossflow=_barge_crossflow(cb, bd, rho), captive=_barge_captive(cb, bd, rho, a["kzz_over_L"]),
    )  # fmt: skip
    rf = tug_presets.rudder_fields()  # seed 000's rudder (documented assumption of seed 001)
    rudder = Rudder(
        area=f(a["rudder_area_m2"]), f_alpha=f(rf["f_alpha"]), tR=f(rf["tR"]), aH=f(rf["aH"]),
        xH_prime=f(rf["xH_prime"]), xR_prime=f(rf["xR_prime"]), epsilon=f(rf["epsilon"]), gammaR=f(rf["gammaR"]),
        lR_prime=f(rf["lR_prime"]), eta=f(rf["eta"]), kappa=f(rf["kappa"]),
        max_angle=f(math.radians(a["rudder_max_angle_deg"])), max_rate=f(math.radians(a["rudder_max_rate_deg_per_s"])),
        time_constant=f(a["rudder_time_constant_s"]), race_inflow=f(1.0), count=int(a["rudder_count"]),
    )  # fmt: skip

    def propeller(pitch: float) -> Propeller:
        return Propeller(
            diameter=f(a["propeller_diameter_m"]), rpm=f(a["propeller_rpm"]), kt0=f(0.2931), kt1=f(-0.2753),
            kt2=f(-0.1359), pitch_factor=f(pitch), wake_fraction=f(a["wake_fraction"]),
            thrust_deduction=f(a["thrust_deduction"]), wageningen=False, blade_count=f(4.0),
            blade_area_ratio=f(0.431), max_power=f(1e9), power_limited=False, count=int(a["propeller_count"]),
        )  # fmt: skip

    from towjax.physics.hull_kijima import hull_forces

    V = float(config["propeller"]["design_speed_mps"])
    resistance = -sum(float(hull_forces(h, rho, V, 0.0, 0.0)[0]) for h in (tug_hull, barge_hull))
    # X_P + rudder drag at zero rudder (X_R = 0 at delta = 0) balances both hulls' resistance
    pitch = float(pitch_for_thrust(propeller(1.0), jnp.asarray(rho), jnp.asarray(V), jnp.asarray(resistance)))
    if not (math.isfinite(pitch) and pitch > 0):  # no pitch gives the thrust (issue 30's fuzzing: NaN, silently)
        text = (
            f"no propeller pitch gives the thrust that balances both hulls' resistance {resistance:.4g} N at "
            f"{V:g} m/s (pitch {pitch!r}); check the hulls' resistance_coefficient and the propeller"
        )
        raise ConfigError([("propeller.design_speed_mps", text)])
    prop = propeller(pitch)

    line = _make_line(towline_elastic, config["towline"], g)

    mc = config["manoeuvre"]
    kind = mc["type"]
    sign = 1.0 if mc["direction"] == "starboard" else -1.0
    heading = mc["heading_change_deg"]
    manoeuvre = Manoeuvre(start_time=f(float(mc["start_s"])), heading_change=f(math.radians(heading)),
                          rudder_order=f(math.radians(mc["rudder_deg"])), sign=f(sign), G1=f(float(mc["G1"])),
                          G2=f(float(mc["G2_s"])))  # fmt: skip
    waves_cfg = config.get("waves") or {}
    waves = build_waves(waves_cfg, seed) if waves_cfg else _calm_waves()
    waves = jax_np(waves)
    current = jax_np(build_current(config["current"]))
    bridle = _make_bridle(config["bridle"], cb, bd["B"])
    system = YoonKimTow(rho=f(rho), tug=tug, barge=barge, propeller=prop, rudder=rudder, line=line,
                        manoeuvre_params=manoeuvre, current=current, waves=waves, tug_db=db1, radiation=radiation,
                        time_step=f(np.nan), manoeuvre=kind, period=SAMPLE_PERIOD, bridle=bridle)  # fmt: skip
    return system


def _hull_model(section: dict[str, Any]) -> str:
    """The [barge] table's ``hull_model``, the default where it is left out or None."""
    return section.get("hull_model") or DEFAULT_BARGE_HULL_MODEL


def _barge_crossflow(section: dict[str, Any], dims: dict[str, float], rho: float) -> Any:
    """The barge's ``CrossflowDrag`` where ``hull_model = "crossflow"`` (None for Kijima's formulae):
    ``crossflow_cd``, or UFC 4-159-03's deep-water C_D = 0.22 sqrt(L C_m / (B C_b)) of the barge's
    Table 1 dimensions (``physics.hull_crossflow.ufc_lateral_drag_coefficient``: C_b 0.849, C_m
    0.996 by Kerlen's relation, C_D 0.426), as seed 000's cross-flow hulls."""
    if _hull_model(section) != "crossflow":
        return None
    from towjax.physics.hull_crossflow import CrossflowDrag, ufc_lateral_drag_coefficient

    cd = section.get("crossflow_cd")
    if cd is None:
        cd = ufc_lateral_drag_coefficient(dims["L"], dims["B"], dims["d"], dims["mass"] / rho)
    return CrossflowDrag(cd=np.asarray(float(cd)))


def _barge_captive(section: dict[str, Any], dims: dict[str, Any], rho: float, kzz_over_L: float) -> Any:
    """The barge's MMG ``Hull`` where ``hull_model`` is "captive_2Bs" or "captive_2B" (None otherwise).

    Source: the derivatives of Fitriadhy & Yasukawa (2011), "Course stability of a ship towing
    system", Ship Technology Research 58(1), Table 2, from captive model tests of their barge with
    skegs port and starboard aft ("2Bs": L 60.96 m, B 21.34 m, d 2.74 m, L/B 2.86, B/d 7.8, C_b 0.924,
    course stable, C = 0.023) and bare ("2B", the same hull, course unstable, C = -0.251): seed
    000's presets (``tug_towline_barge.presets.hull_fields("barge", ...)``, the package's
    ``presets/fitriadhy_yasukawa_2011.toml``). Seed 001's barge (Table 1: L 48 m, B 15 m, d 1 m,
    626.4 t: L/B 3.2, B/d 15, C_b 0.849) has no captive data; ASSUMPTION: the non-dimensional
    derivatives of a barge of similar L/B and C_b transfer (both wall-sided pontoons; the B/d differ).

    Conventions checked: Table 2 is in the v-form (Y'v, N'v, v' = v / U, r' = r L / U), forces by
    (1/2) rho L d U^2, moments by (1/2) rho L^2 d U^2, of the MMG equations (m + m_y) v_dot +
    (m + m_x) u r = Y_H and (I_z + J_z) r_dot = N_H (the Munk moment inside N'v), which are seed
    001's barge equations (``model.vector_field``, x forward, y starboard): ``hull_mmg.hull_forces``
    takes the set as it is, no sign or form change (Kijima's beta-form Y'_beta = -Y'v is not
    involved). The force is dimensionalised on seed 001's L = 48 m and d = 1 m.

    Surge: X'_uu is seed 001's resistance coefficient (``barge.resistance_coefficient``, the
    straight run unchanged); X'_vv, X'_vr, X'_rr are the captive set's. The masses stay seed 001's
    (its database's added masses, in the equations of motion): the ``Hull``'s m'_x, m'_y, J'_z and
    k_zz / L are seed 001's, primed, recorded and not used by the forces."""
    name = CAPTIVE_BARGES.get(_hull_model(section))
    if name is None:
        return None
    from towjax.physics.hull_mmg import DERIVATIVE_NAMES, Hull

    fields = tug_presets.hull_fields("barge", name)
    L, d, a0 = dims["L"], dims["d"], dims["a0"]
    half = 0.5 * rho * L * L * d
    values = {k: float(fields[k]) for k in DERIVATIVE_NAMES}
    values.update(Xuu=float(section["resistance_coefficient"]), mx=float(a0[0, 0]) / half,
                  my=float(a0[1, 1]) / half, Jz=float(a0[5, 5]) / (half * L * L))  # fmt: skip
    dimensions = {"length": L, "breadth": dims["B"], "draft": d, "volume": dims["mass"] / rho, "kzz_over_L": kzz_over_L}
    return Hull(**{k: np.asarray(float(v)) for k, v in {**dimensions, **values}.items()})


def _make_bridle(bc: dict[str, Any], barge: dict[str, Any], breadth: float) -> Any:
    """The ``physics.bridle.Bridle`` of the [bridle] table (None for ``legs = 0``): bow points at the
    barge's tow point x and height (body axes, z down), legs of stiffness EA_leg / l_i."""
    if int(bc.get("legs", 0)) != 2:
        return None
    from towjax.physics.bridle import Bridle, legs_for_tow_angle

    spread = float(bc["bow_spread_over_B"]) * breadth
    angle, distance = math.radians(float(bc["tow_angle_deg"])), float(bc["apex_distance_over_B"]) * breadth
    legs = legs_for_tow_angle(spread, angle, distance)
    x, z = float(barge["tow_point_x_m"]), -float(barge["tow_point_z_m"])
    ea = float(bc["leg_axial_stiffness_N"])
    return Bridle(bow_points=np.array([[x, -0.5 * spread, z], [x, 0.5 * spread, z]]), leg_lengths=np.asarray(legs),
                  leg_stiffness=np.array([ea / legs[0], ea / legs[1]]))  # fmt: skip


def _make_line(towline_elastic: Any, lc: dict[str, Any], g: float) -> Any:
    """The ``ElasticLine`` of the [towline] table: the seed's line (``towline_elastic.yoon_kim_2012_line``,
    drag and added-mass coefficients from there) with the table's values."""
    f = np.asarray
    line = towline_elastic.yoon_kim_2012_line(
        int(lc["elements"]), unstretched_length=f(float(lc["length_m"])),
        axial_stiffness=f(float(lc["axial_stiffness_N"])), diameter=f(float(lc["diameter_m"])),
        volume_diameter=f(float(lc["volume_diameter_m"])), mass_per_length=f(float(lc["mass_per_length_kg_per_m"])),
        breaking_load=f(1e3 * g * float(lc["breaking_load_t"])), damping_ratio=f(float(lc["damping_ratio"])),
    )  # fmt: skip
    import jax

    return jax.tree.map(np.asarray, line)


MIN_STEP_S = 1e-7  # s: below it a run of the line needs over 10^7 steps per simulated second


def time_step(system: Any, save_dt: float, fraction: float) -> float:
    """The fixed RK4 step [s]: SAMPLE_PERIOD / n, the largest not above ``fraction`` times the line's
    stable step (``towline_elastic.stable_time_step``)."""
    from towjax.physics import towline_elastic

    stable = float(towline_elastic.stable_time_step(system.line, relative_speed=RELATIVE_SPEED))
    if not (math.isfinite(stable) and fraction * stable >= MIN_STEP_S):  # e.g. a 1e300 m diameter's drag
        raise ConfigError([("towline", f"the line's stable RK4 step is {stable:.3g} s (below {MIN_STEP_S:g} s: "
                            f"more than {SAMPLE_PERIOD / MIN_STEP_S:.0e} steps per sample); its diameter, mass, "
                            "stiffness and damping give modes no fixed step can follow")])  # fmt: skip
    n = max(1, math.ceil(SAMPLE_PERIOD / (fraction * stable) - 1e-12))
    return SAMPLE_PERIOD / n


def build_case(config: dict[str, Any], seed: int = 0) -> Case:
    errors = check(config)
    if errors:
        raise ConfigError(errors)
    import equinox as eqx

    from towjax.systems.yoon_kim_2012.model import initial_state

    system = build_system(config, seed)
    s = config["simulation"]
    integrator = s.get("integrator") or "rk4"
    if integrator == "rk4":
        dt = time_step(system, float(s["save_dt_s"]), float(s["step_fraction"]))
    else:  # the implicit line's step (issue 31): SAMPLE_PERIOD / n, checked by the schema
        dt = SAMPLE_PERIOD / round(SAMPLE_PERIOD / float(s.get("implicit_dt_s") or IMPLICIT_DT))
    system = eqx.tree_at(lambda m: m.time_step, system, np.asarray(dt))
    y0 = initial_state(system, float(config["initial"]["tow_point_distance_m"]))
    fields = [k for k in y0.__dataclass_fields__ if k != "node_acceleration"]  # None with RK4: no leaf
    y0 = type(y0)(**{k: np.asarray(getattr(y0, k)) for k in fields})
    sign = float(system.manoeuvre_params.sign)
    y0 = type(y0)(**{**{k: getattr(y0, k) for k in fields}, "zigzag_sign": np.asarray(sign)})
    if integrator == "implicit":
        from dataclasses import replace

        from towjax.systems.yoon_kim_2012.model import line_rates

        system = replace(system, integrator="implicit")
        # generalised-alpha starts from the true acceleration of the line's initial state
        y0 = replace(y0, node_acceleration=np.asarray(line_rates(system, y0).node_velocity_dot))
    options = SimulationOptions(t_end=float(s["t_end_s"]), save_dt=float(s["save_dt_s"]), solver="rk4",
                                adaptive=False, dt0=dt, max_steps=10_000_000)  # fmt: skip
    return Case(system, y0, options, float(config["metrics"]["window_start_s"]), config)


def summary(config: dict[str, Any]) -> str:
    m = config["manoeuvre"]
    return f"yoon_kim_2012 {m['type']} ({m['direction']}), line {config['towline']['length_m']:g} m"


def presets() -> dict[str, list[str]]:
    return {"manoeuvre": ["straight", "course_change", "zigzag", "turning"]}


def make_entry() -> SystemEntry:
    from towjax.systems.yoon_kim_2012.model import YoonKimTow

    return SystemEntry(
        name=NAME,
        description="6-DOF tug, elastic multi-element towline and 3-DOF barge of Yoon & Kim (2012), manoeuvres",
        system_type=YoonKimTow,
        configuration=Configuration(
            defaults=default_config(),
            check=check,
            build_case=build_case,
            # static: the structure, and the line's keys that set each case's fixed RK4 step (``time_step``):
            # cases of one group share one compiled program, hence one step
            # (the [simulation] section, integrator and implicit_dt_s included, is part of every
            # group's structure already: ``sweep.cases.structure``)
            static_paths=("manoeuvre.type", "towline.elements", "waves.components", "waves.spectrum", "bridle.legs",
                          "towline.length_m", "towline.axial_stiffness_N", "towline.mass_per_length_kg_per_m",
                          "towline.diameter_m", "towline.damping_ratio", "barge.hull_model"),
            integer_paths=frozenset({"towline.elements", "waves.sea_state", "waves.components", "waves.seed",
                                     "bridle.legs"}),
            presets=presets,
            summary=summary,
            schema=Scenario,
        ),
        outputs=Outputs(
            plots=_plots(),
            conventions={
                "subscripts": "1 tug, 2 barge",
                "frames": "earth X north, Y east, Z down; ship x forward, y starboard, z down; roll + starboard down",
                "wave_direction": "waves.heading_deg: direction the waves travel TO, clockwise from north",
                "current_direction": "current.direction_deg: direction the water flows TO, clockwise from north",
            },
        ),
        module="towjax.systems.yoon_kim_2012",
    )  # fmt: skip


def _plots() -> dict[str, Any]:
    def run(ts: Any, channels: Any, title: str = "") -> Any:
        from towjax.systems.yoon_kim_2012.plots import figure_run

        return figure_run(ts, channels, title=title)

    return {"run": run}
