"""The scenario file of the tug-towline-barge system, declared as pydantic models.

One model per section; units are in the key names where they are not SI; ratios are to ship
lengths as in the paper. Each constraint is declared once, here: ``towjax.systems.tug_towline_barge.scenario.check``
validates scenario files against ``Scenario`` and ``towjax.systems.tug_towline_barge.params.validate`` checks the leaves
of built parameter pytrees against the same bounds (``leaf_bounds``).

A key left out is ``None`` here and is filled from the presets when the system is built.
"""

from __future__ import annotations

import math
from functools import cache
from typing import Annotated, Any, Literal

from pydantic import Field, ValidationInfo, create_model, field_validator, model_validator

import towjax.systems.tug_towline_barge.presets as presets
from towjax.analysis.config import SOLVER_NAMES as SOLVER_NAMES
from towjax.analysis.config import MetricsSection, SimulationSection
from towjax.core.config import (
    Bounds,
    ConfigModel,
    Count,
    Finite,
    Fraction,
    NonNegative,
    Positive,
    choice_of,
    field_bounds,
    field_errors,
    literal_of,
    or_words,
    raw_value,
)
from towjax.physics.hull_mmg import DERIVATIVE_NAMES

NAME = "tug_towline_barge"  # this system's registry name


def system_names() -> tuple[str, ...]:
    """The values the top-level ``system`` key accepts: the registered systems
    (``towjax.core.registry.names()``, sorted), read when a configuration is checked, so that
    importing this module imports no system (a system's folder may import this module)."""
    from towjax.core import registry

    return tuple(registry.names())



# principal dimensions of a hull (then its primed MMG derivatives, DERIVATIVE_NAMES)
HULL_DIMENSIONS = presets.HULL_DIMENSIONS

# ---- physical ranges (issue 16): each bound with its reason --------------------------------------
# the yaw radius of gyration over the length: a hull with all its mass at bow and stern has 0.5
RadiusOfGyration = Annotated[float, Field(gt=0, le=0.5)]
# tow points, measured from the CG (amidships) in ship lengths: the tug's hook on the tug; the
# barge's on its hull or ahead of its bow at a bridle's apex (the effective tow point, section 6),
# up to 1.5 barge lengths ahead of the bow, the range of the paper's stability diagrams (Figs. 11, 12)
OnHull = Annotated[float, Field(ge=-0.5, le=0.5)]
OnHullOrBridle = Annotated[float, Field(ge=-0.5, le=2.0)]
# autopilot gains (eq. (16), delta = -G1 (psi - psi_t) - G2 r): a negative gain steers away from the
# course; above G1 = 100 (G2 = 1000 s) a 0.35 deg heading error (0.035 deg/s rate) already asks for
# the 35 deg rudder limit, a bang-bang controller that the linear PD law and the steering machine's
# rate limit no longer describe (the tuner's default bounds are G1 <= 30, G2 <= 60 s)
ProportionalGain = Annotated[float, Field(ge=0, le=100)]
DerivativeGain = Annotated[float, Field(ge=0, le=1000)]
# propeller shaft speed: marine propellers run from about 100 rpm (large slow-speed engines) to about
# 2000 rpm (small high-speed craft, through gearboxes); 3000 rpm leaves a margin
ShaftSpeed = Annotated[float, Field(gt=0, le=3000)]
# blade tip speed pi D n / 60: marine propellers stay below about 50 m/s (cavitation, erosion);
# 80 m/s leaves a margin and still refuses an rpm or a diameter no engine and ship can have
MAX_TIP_SPEED_MPS = 80.0
# water density: fresh water at 40 deg C (992) to the densest sea water (about 1050); 950 to 1100
WaterDensity = Annotated[float, Field(ge=950, le=1100)]
# a rudder deflects at most a quarter turn
RudderAngle = Annotated[float, Field(gt=0, le=90)]

# the descriptions of the hull's keys (create_model's fields have no docstrings)
_DIMENSION_TEXT = {"length": "Length between perpendiculars L [m]", "breadth": "Breadth B [m]",
                   "draft": "Draft d [m]", "volume": "Displaced volume [m^3]"}  # fmt: skip


def _derivative_text(name: str) -> str:
    if name in ("mx", "my"):
        return f"Added mass m'_{name[1]} in {'surge' if name == 'mx' else 'sway'}, over rho L^2 d / 2 (Table 2) [-]"
    if name == "Jz":
        return "Added moment of inertia J'_z in yaw, over rho L^4 d / 2 (Table 2) [-]"
    force = {"X": "surge force", "Y": "sway force", "N": "yaw moment"}[name[0]]
    return (f"Hydrodynamic derivative {name[0]}'_{name[1:]} of the hull's {force} (MMG, eq. (15)-(17); Table 2, "
            "primed as Table 4) [-]")


_Hull = create_model(
    "_Hull",
    __base__=ConfigModel,
    **{k: (Positive, Field(None, description=_DIMENSION_TEXT[k])) for k in HULL_DIMENSIONS[:-1]},
    kzz_over_L=(RadiusOfGyration, Field(None, description="Yaw radius of gyration over the length [-]")),
    **{k: (Finite, Field(None, description=_derivative_text(k))) for k in DERIVATIVE_NAMES},
)


# the hull force models (``physics.hull_mmg``, ``physics.hull_crossflow``): "mmg" Table 2's
# polynomial (eq. (15)-(17)); "crossflow" its linear derivatives with cross-flow drag (large drift)
HULL_MODELS: tuple[str, ...] = ("mmg", "crossflow")
# a hull's lateral drag coefficient in pure sway: bluff sections in deep water reach about 2 (a flat
# plate broadside, Hoerner 1965); shallow water triples a ship's (UFC 4-159-03 Table 4-6): 0 < C_D <= 6
CrossflowCoefficient = Annotated[float, Field(gt=0, le=6)]


class _HullModel(_Hull):  # type: ignore[misc, valid-type]
    hull_model: literal_of(HULL_MODELS) = None  # type: ignore[valid-type]
    """Hull force model: "mmg" the polynomial of Table 2 (eq. (15)-(17)), "crossflow" its linear derivatives with
    cross-flow drag for large drift (`physics.hull_crossflow`)."""
    crossflow_cd: CrossflowCoefficient = None  # C_D; left out: UFC 4-159-03's from the dimensions
    """Lateral drag coefficient C_D in pure sway of the cross-flow model; left out: UFC 4-159-03's from the
    dimensions and depth [-]."""

    @model_validator(mode="after")
    def _cd_with_crossflow(self) -> _HullModel:
        if self.crossflow_cd is not None and self.hull_model != "crossflow":
            raise field_errors(("crossflow_cd", 'only the cross-flow hull model takes it (hull_model = "crossflow"), '
                                f"got {self.crossflow_cd!r}"))  # fmt: skip
        return self


class Tug(_HullModel):  # type: ignore[misc, valid-type]
    """[tug]: preset (Table 1, SL = L1 / L2), then any hull field to override; ``hull_model``
    "mmg" (default) or "crossflow" (``physics.hull_crossflow``, with ``crossflow_cd``)."""

    preset: literal_of(presets.tug_names()) = None  # type: ignore[valid-type]
    """The tug of Table 1 (its length ratio SL = L1 / L2 in the name); its hull values are the defaults of this
    section's other keys."""


class Barge(_HullModel):  # type: ignore[misc, valid-type]
    """[barge]: preset "2B" (bare) or "2Bs" (with skegs), then any hull field to override;
    ``hull_model`` "mmg" (default) or "crossflow" (``physics.hull_crossflow``, ``crossflow_cd``)."""

    preset: literal_of(presets.barge_names()) = None  # type: ignore[valid-type]
    """The barge of Table 1, bare ("2B") or with skegs ("2Bs"); its hull values are the defaults of this section's other
    keys."""


# readings of section 4.1 (docs/tug_towline_barge.md, "Propulsion and rudder"): what the CPP's pitch is set for
CALIBRATIONS: tuple[str, ...] = ("tug_alone_7kn", "tow_7kn", "engine_power")
OPEN_WATER_MODELS: tuple[str, ...] = ("mmg_standard", "wageningen_b")
RUDDER_INFLOWS: tuple[str, ...] = ("propeller_race", "hull_wake")


class PropellerSection(ConfigModel):
    """[propeller] (section 4.1). The pitch is set by ``calibration`` unless ``pitch_factor``
    fixes it: "tug_alone_7kn" the tug alone holds ``design_speed_knots``; "tow_7kn" the whole tow
    does, in straight running; "engine_power" the propellers absorb ``max_power_kW`` in straight
    towing. ``open_water``: "mmg_standard" (K_T of kt0..kt2 at J / pitch_factor) or
    "wageningen_b" (B-series with ``blade_count``, ``blade_area_ratio``, P/D = pitch_factor).
    ``power_limit``: take the pitch back whenever the propellers would absorb more than
    ``max_power_kW``."""

    diameter: Positive = None  # m
    """Propeller diameter D (blade tip speed pi D rpm / 60 at most 80 m/s) [m]."""
    rpm: ShaftSpeed = None
    """Shaft speed, constant [1/min]."""
    kt0: Finite = None
    """Open-water thrust coefficient K_T = kt0 + kt1 J + kt2 J^2, constant term ("mmg_standard") [-]."""
    kt1: Finite = None
    """K_T's coefficient of the advance ratio J [-]."""
    kt2: Finite = None
    """K_T's coefficient of J^2 [-]."""
    wake_fraction: Fraction = None  # w_p in [0, 1)
    """Effective wake fraction w_p at the propeller [-]."""
    thrust_deduction: Fraction = None  # t1 in [0, 1)
    """Thrust deduction factor t_1 [-]."""
    design_speed_knots: Positive = None
    """Speed the pitch is calibrated for ("tug_alone_7kn", "tow_7kn") [kn]."""
    pitch_factor: Positive = None
    """Fixed pitch ratio P/D (Wageningen B) or the factor on J (mmg_standard); left out: set by `calibration` [-]."""
    calibration: literal_of(CALIBRATIONS) = None  # type: ignore[valid-type]
    """What the pitch is set for (section 4.1): the tug alone or the whole tow holding `design_speed_knots`, or the
    propellers absorbing `max_power_kW` in straight towing."""
    open_water: literal_of(OPEN_WATER_MODELS) = None  # type: ignore[valid-type]
    """Open-water model: "mmg_standard" (K_T of kt0..kt2) or "wageningen_b" (B-series of `blade_count`,
    `blade_area_ratio`)."""
    blade_count: Count = None
    """Blades per propeller (Wageningen B) [-]."""
    blade_area_ratio: Positive = None  # A_E / A_0
    """Expanded blade area ratio A_E / A_0 (Wageningen B) [-]."""
    max_power_kW: Positive = None  # total of all engines
    """Engine power, the total of all engines (`calibration` "engine_power", `power_limit`)."""
    power_limit: bool = None
    """Take the pitch back whenever the propellers would absorb more than `max_power_kW`."""

    @model_validator(mode="after")
    def _tip_speed(self) -> PropellerSection:
        diameter = self.diameter if self.diameter is not None else presets.propeller_fields()["diameter"]
        if self.rpm is not None or self.diameter is not None:
            rpm = self.rpm if self.rpm is not None else presets.propeller_fields()["rpm"]
            tip = math.pi * diameter * rpm / 60.0
            if tip > MAX_TIP_SPEED_MPS:
                key = "rpm" if self.rpm is not None else "diameter"
                value = rpm if key == "rpm" else diameter
                raise field_errors((key, f"the blade tip speed pi diameter rpm / 60 = {tip:.4g} m/s must be <= "
                                         f"{MAX_TIP_SPEED_MPS:g} m/s (diameter {diameter:g} m, {rpm:g} rpm), "
                                         f"got {value:g}"))  # fmt: skip
        return self


class RudderSection(ConfigModel):
    """[rudder] (Table 3); ``inflow``: "propeller_race" (u_R of eq. (24)) or "hull_wake"
    (u_R = epsilon u (1 - w_p), the rudders outside the propellers' race)."""

    area: Positive = None  # m^2
    """Rudder area A_R, each rudder [m^2]."""
    f_alpha: Positive = None
    """Rudder lift gradient f_alpha of the normal force F_N = rho A_R f_alpha U_R^2 sin(alpha_R) / 2 [-]."""
    tR: Finite = None
    """Steering resistance deduction t_R (Table 3) [-]."""
    aH: Finite = None
    """Rudder-hull interaction factor a_H (Table 3) [-]."""
    xH_prime: Finite = None
    """Position x'_H of the additional lateral force, over L1 (Table 3) [-]."""
    xR_prime: Finite = None
    """Rudder position x'_R, over L1 (Table 3) [-]."""
    epsilon: Positive = None
    """Ratio epsilon of the wake fraction at the rudder to that at the propeller (Table 3) [-]."""
    gammaR: Finite = None
    """Flow straightening coefficient gamma_R (Table 3) [-]."""
    lR_prime: Finite = None
    """Effective rudder position l'_R for the flow straightening, over L1 (Table 3) [-]."""
    eta: Positive = None
    """Propeller diameter over rudder height eta (Table 3) [-]."""
    kappa: Finite = None
    """Propeller race factor kappa of the inflow speed u_R (eq. (24)) [-]."""
    max_angle_deg: RudderAngle = None
    """Rudder angle limit of the steering machine."""
    max_rate_deg_per_s: Positive = None
    """Rudder rate limit of the steering machine."""
    time_constant_s: Positive = None
    """Time constant of the steering machine's first-order lag."""
    inflow: literal_of(RUDDER_INFLOWS) = None  # type: ignore[valid-type]
    """Rudder inflow: "propeller_race" (u_R of eq. (24)) or "hull_wake" (epsilon u (1 - w_p): the rudders outside the
    race)."""


# the towline models of the system (``towjax.systems.tug_towline_barge.line_model``)
LINE_MODELS: tuple[str, ...] = ("rigid", "elastic")
LINE_MODEL_KEYS: tuple[str, ...] = ("model", "axial_stiffness_N", "damping_ratio")  # [towline], no preset
# an elastic line's axial stiffness EA: from a soft fibre rope (about 1e5 N) to far stiffer than
# any steel wire of this diameter (1e11 N; the stable RK4 step shrinks as 1 / sqrt(EA))
AxialStiffness = Annotated[float, Field(ge=1e3, le=1e11)]


class TowlineSection(ConfigModel):
    """[towline] (section 4.4); its length is ``length_over_L2`` barge lengths. ``model``: "rigid"
    (the default: the chain of rigid segments) or "elastic" (``towline_elastic`` with the same mass
    and drag, ``axial_stiffness_N`` EA and ``damping_ratio``, which only the elastic line takes)."""

    length_over_L2: Positive = None
    """Towline length l'."""
    nodes: Count = None
    """Lumped masses N of the line, joined by N + 1 rigid segments (the paper compares 20, 30, 40) [-]."""
    CD: NonNegative = None
    """Normal drag coefficient C_D of the line (section 4.4) [-]."""
    CF: NonNegative = None
    """Axial (friction) drag coefficient C_F of the line [-]."""
    kF: NonNegative = None
    """Added-mass coefficient k_F of the line, normal to it (section 4.4) [-]."""
    diameter: Positive = None  # m
    """Line diameter, for the drag [m]."""
    mass_per_length: Positive = None  # kg/m
    """Mass per metre of line [kg/m]."""
    model: literal_of(LINE_MODELS) = None  # type: ignore[valid-type]
    """Line model: "rigid" the chain of rigid segments, or "elastic" (`physics.towline_elastic`, same mass and drag)."""
    axial_stiffness_N: AxialStiffness = None
    """Axial stiffness EA of the elastic line (only with `model = "elastic"`)."""
    damping_ratio: Annotated[float, Field(ge=0, le=10)] = None  # axial material damping, of critical
    """Axial material damping of the elastic line, as a ratio of critical (only with `model = "elastic"`) [-]."""

    @model_validator(mode="after")
    def _elastic_keys(self) -> TowlineSection:
        if self.model != "elastic":
            given = [k for k in ("axial_stiffness_N", "damping_ratio") if getattr(self, k) is not None]
            if given:
                raise field_errors(*[(k, f'only the elastic line takes it (towline.model = "elastic"), got '
                                         f'{getattr(self, k)!r} with towline.model = {self.model or "rigid"!r}')
                                     for k in given])  # fmt: skip
        return self


class TowPoints(ConfigModel):
    """[tow_points]: l'_T (negative aft of the tug's CG) and l'_B."""

    tug_over_L1: OnHull = None  # within the tug's length (the CG amidships)
    """Tow point (hook) l'_T on the tug, from its CG, negative aft."""
    barge_over_L2: OnHullOrBridle = None  # on the barge, or a bridle's apex ahead of its bow
    """Tow point l'_B on the barge, from its CG, positive forward: on the hull, or an effective tow point ahead of
    the bow (section 6); with a bridle, the bow points' x."""


# a bridle's apex direction from the barge's centreline: at 90 deg the apex would lie abeam of the bow
TowAngle = Annotated[float, Field(gt=-90.0, lt=90.0)]
# the bow points' spread over the barge's breadth: on the deck
BowSpread = Annotated[float, Field(gt=0.0, le=1.0)]


class BridleSection(ConfigModel):
    """[bridle] (seed 000 section 6; seeds 002/003): ``legs`` 0 (the line ends at the tow point)
    or 2 (a bridle of two inextensible legs from bow points at x = l'_B L2, ``bow_spread_over_B``
    B2 apart, to an apex ``apex_distance_over_B`` B2 from their middle at ``tow_angle_deg`` from
    the centreline, positive to starboard; ``physics.bridle.ChainBridle``)."""

    legs: Literal[0, 2] = None
    """Bridle legs: 0 (the line ends at the tow point) or 2."""
    apex_distance_over_B: Positive = None
    """Distance of the apex from the middle of the bow points."""
    bow_spread_over_B: BowSpread = None
    """Distance between the two bow points."""
    tow_angle_deg: TowAngle = None
    """Direction of the apex from the barge's centreline, positive to starboard."""


class AutopilotSection(ConfigModel):
    """[autopilot] (section 4.3)."""

    engaged: bool = None
    """The tug steers with the PD autopilot of eq. (16); false: rudder amidships."""
    G1: ProportionalGain = None
    """Proportional gain G1 of delta = -G1 (psi - psi_t) - G2 r [-]."""
    G2_s: DerivativeGain = None
    """Derivative gain G2."""
    psi_target_deg: Finite = None
    """Target heading psi_t of the tug."""


class Water(ConfigModel):
    """[water]."""

    rho: WaterDensity = None  # kg/m^3
    """Water density [kg/m^3]."""


class Initial(ConfigModel):
    """[initial]: the line angle and headings; the speed a number or "equilibrium"."""

    line_angle_deg: Finite = None
    """Initial angle of every towline segment to X, the tug at the origin (10 deg: section 4.4's start)."""
    speed_mps: or_words(Positive, "equilibrium") = None  # type: ignore[valid-type]
    """Initial speed of the tow, or "equilibrium": its straight-towing speed."""
    psi1_deg: Finite = None
    """Initial heading of the tug."""
    psi2_deg: Finite = None
    """Initial heading of the barge."""


class Simulation(SimulationSection):
    """[simulation]: the shared section (``towjax.analysis.config.SimulationSection``) and the
    elastic line's automatic fixed step, ``step_fraction`` of the line's stable RK4 step."""

    step_fraction: Annotated[float, Field(gt=0, le=1)] = None
    """The elastic line's fixed RK4 step as a fraction of its stable step [-]."""
    integrator: Literal["rk4", "implicit"] = None
    """The elastic line's integrator: "rk4" (when left out) explicit RK4 at the line's stable step
    (the reference); "implicit" the line by generalised-alpha and the ships by RK4 at
    `implicit_dt_s` (only with towline.model = "elastic"; towjax.physics.towline_implicit)."""
    implicit_dt_s: Positive = None
    """The implicit integrator's step (0.05 s when left out); it must divide `save_dt_s`."""


# [metrics]: the metrics window starts at ``window_start_s`` (< simulation.t_end_s, ``Scenario``'s rule)
Metrics = MetricsSection


class Scenario(ConfigModel):
    """A scenario file of the tug-towline-barge system."""

    system: choice_of(system_names, "system") = NAME  # type: ignore[valid-type]
    tug: Tug = None
    barge: Barge = None
    propeller: PropellerSection = None
    rudder: RudderSection = None
    towline: TowlineSection = None
    tow_points: TowPoints = None
    bridle: BridleSection = None
    autopilot: AutopilotSection = None
    water: Water = None
    initial: Initial = None
    simulation: Simulation = None
    metrics: Metrics = None

    @field_validator("metrics")
    @classmethod
    def _window_before_end(cls, metrics: Metrics | None, info: ValidationInfo) -> Metrics | None:
        sim = info.data.get("simulation")  # present when [simulation] is valid (it comes first)
        t_end = sim.t_end_s if sim is not None else raw_value(info, "simulation.t_end_s", Positive)
        window = metrics.window_start_s if metrics is not None else None
        if t_end is not None and window is not None and window >= t_end:
            raise field_errors(("window_start_s", f"must be < simulation.t_end_s = {t_end}, got {window}"))
        return metrics

    @model_validator(mode="after")
    def _bow_points_on_the_barge(self) -> Scenario:
        legs = self.bridle.legs if self.bridle is not None else None
        x = self.tow_points.barge_over_L2 if self.tow_points is not None else None
        if legs == 2 and x is not None and not -0.5 <= x <= 0.5:
            raise field_errors(("tow_points.barge_over_L2", "with a bridle (bridle.legs = 2) this is the bow points' x "
                                f"and must lie on the barge, within [-0.5, 0.5], got {x}"))  # fmt: skip
        return self


SECTIONS: tuple[str, ...] = tuple(k for k in Scenario.model_fields if k != "system")
# the sections that become leaves of the parameter pytree (the others: initial state, run options)
# (the bridle's keys are not leaves: they become the ChainBridle's geometry, checked here)
_NOT_LEAVES = ("initial", "simulation", "metrics", "bridle")
PARAMETER_SECTIONS: tuple[str, ...] = tuple(s for s in SECTIONS if s not in _NOT_LEAVES)

# config key -> (parameter-pytree leaf, the factor from the key's unit to the leaf's), where they
# differ. A ratio times a ship length has no fixed factor (None): a bound at zero carries over (a
# positive scaling), any other is checked on the ratio only (``params.validate`` checks the
# tow points against the hull lengths itself).
_LEAVES: dict[str, tuple[str, float | None]] = {
    "water.rho": ("rho", 1.0),
    "towline.length_over_L2": ("towline.length", None),
    "rudder.max_angle_deg": ("rudder.max_angle", math.pi / 180.0),
    "rudder.max_rate_deg_per_s": ("rudder.max_rate", math.pi / 180.0),
    "rudder.time_constant_s": ("rudder.time_constant", 1.0),
    "propeller.max_power_kW": ("propeller.max_power", 1e3),
    "autopilot.G2_s": ("autopilot.G2", 1.0),
    "autopilot.psi_target_deg": ("autopilot.psi_target", math.pi / 180.0),
    "tow_points.tug_over_L1": ("tow_point_tug", None),
    "tow_points.barge_over_L2": ("tow_point_barge", None),
    "tug.crossflow_cd": ("tug_crossflow.cd", 1.0),
    "barge.crossflow_cd": ("barge_crossflow.cd", 1.0),
}


def section_keys(section: str) -> tuple[str, ...]:
    """The keys of a section, in declaration order."""
    return tuple(_section_model(section).model_fields)


def _section_model(section: str) -> Any:
    return Scenario.model_fields[section].annotation


@cache
def leaf_bounds() -> dict[str, Bounds]:
    """Bounds of the parameter-pytree leaves (``"towline.length"``, ``"rho"``, ...), derived
    from the scenario declarations: what ``params.validate`` checks besides finiteness."""
    out: dict[str, Bounds] = {}
    for section in PARAMETER_SECTIONS:
        for key, info in _section_model(section).model_fields.items():
            bounds = field_bounds(info)
            if bounds == (None, False, None, False):
                continue
            path = f"{section}.{key}"
            leaf, factor = _LEAVES.get(path, (path, 1.0))
            lo, lo_inc, hi, hi_inc = bounds
            if factor is None:  # only a bound at zero carries over
                lo, lo_inc = (lo, lo_inc) if lo == 0 else (None, False)
                hi, hi_inc = (hi, hi_inc) if hi == 0 else (None, False)
                if lo is None and hi is None:
                    continue
            else:
                lo = None if lo is None else lo * factor
                hi = None if hi is None else hi * factor
            out[leaf] = (lo, lo_inc, hi, hi_inc)
    return out
