"""The configuration of the two-stage towfish, declared as pydantic models (``towjax.core.config``).

One model per section (keys and defaults: ``build.DEFAULT_CONFIG`` and ``build``'s docstring);
``[waves]`` is the sea-state layer's section (``towjax.environment.config.WavesSection``) and
``[simulation]`` the section every system shares (``towjax.analysis.config.SimulationSection``).
The rules across keys and sections (a pigtail that displaces water, a digital controller's
sample period against the save interval and the RK4 step) are ``towjax.core.config.Rule``s
(``RULES``), run wherever their inputs are valid on their own, so ``check`` reports every
problem at once.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Annotated, Any, Literal

from pydantic import Field, PlainValidator
from pydantic_core import PydanticCustomError

from towjax import presets
from towjax.analysis.config import MetricsSection, SimulationSection, divides
from towjax.core.config import (
    ConfigModel,
    Finite,
    NonNegative,
    Positive,
    Rule,
    check_all,
    literal_of,
)
from towjax.environment.config import WavesSection
from towjax.physics.wave_kinematics import GRAVITY

# the system's presets file (the paper's tables and the documented estimates; ``build.preset``)
PRESET_FILE = "two_stage_towfish_2005.toml"
# a pigtail of the lumped-mass model has one interior node at least
Elements = Annotated[int, Field(ge=2)]
# the towfish's buoyancy over its weight minus one (the paper's: 0.05, "trimmed 5 % buoyant"): a
# towed body is near neutral; from -0.5 (half its weight unsupported) to 1 (buoyancy twice its
# weight), beyond which the body's displaced volume no longer fits its hull (1e300 was a math
# domain error; issue 30's fuzzing)
BuoyancyFraction = Annotated[float, Field(gt=-0.5, le=1)]


def _vector3(value: Any) -> Any:
    def number(v: Any) -> bool:
        return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)

    ok = isinstance(value, list | tuple) and len(value) == 3 and all(number(v) for v in value)
    if not ok:
        text = f"must be 3 finite numbers [x, y, z] in cm, got {value!r}"
        raise PydanticCustomError("config_value_error", "{message}", {"message": text})
    return [float(v) for v in value]


Vector3 = Annotated[list, PlainValidator(_vector3, json_schema_input_type=list)]


class TowSection(ConfigModel):
    """[tow]: the ship's speed, the first stage (a catenary) and the depressor."""

    speed_mps: Positive = None
    """The ship's towing speed."""
    catenary_length_m: Positive = None
    """Length of the main catenary, the pendulum link from the ship to the depressor."""
    catenary_drag_area_m2: NonNegative = None
    """Drag area of the catenary (half its normal drag C_dn d l / 2)."""
    depressor_mass_kg: Positive = None
    """Mass of the depressor."""
    depressor_volume_m3: NonNegative = None
    """Displaced volume of the depressor."""
    depressor_drag_area_m2: NonNegative = None
    """Drag area C_D A of the depressor."""


class PigtailSection(ConfigModel):
    """[pigtail]: the second stage, a spring-damper (the paper's) or an elastic lumped-mass line."""

    length_m: Positive = None
    """Length of the pigtail, the second stage from the depressor to the towfish."""
    reference_tension_N: Positive = None
    """Tension of the static profile the spring-damper's Irvine stiffness and rest length are taken at."""
    normal_load_N_per_m: NonNegative = None
    """Normal load of the float-buoyed pigtail in the static profile (its sag)."""
    axial_stiffness_N: Positive = None
    """Axial stiffness EA of the umbilical."""
    damping_ratio: NonNegative = None
    """Damping of the towfish's surge on the pigtail spring, of critical (spring model) [-]."""
    model: literal_of(("spring", "elastic")) = None  # type: ignore[valid-type]
    """Pigtail model: "spring" the paper's spring-damper, "elastic" the lumped-mass elastic line
    (`physics.towline_elastic`)."""
    law: literal_of(("linear", "cable")) = None  # type: ignore[valid-type]
    """The spring pigtail's chord-tension law: "linear" the paper's spring-damper (Irvine's
    stiffness at reference_tension_N and normal_load_N_per_m), "cable" the elastic parabolic
    cable's chord-tension relation under the cable's own normal drag (no reference tension; for
    long pigtails, where the linearisation fails; `physics.pigtail_spring_damper`)."""
    elements: Elements = None
    """Elements of the elastic pigtail [-]."""
    diameter_m: Positive = None
    """Diameter of the pigtail cable, for its drag (both models: the elastic line's, and the spring
    model's normal drag area C_dn d l / 2 lumped at each end)."""
    mass_per_length_kg_per_m: Positive = None
    """Mass per metre of the elastic pigtail, in air."""
    submerged_weight_N_per_m: Finite = None  # below the weight in air (RULES)
    """Submerged weight per metre of the elastic pigtail (0: neutrally buoyant); below the weight in air."""
    normal_drag: NonNegative = None
    """Normal drag coefficient of the pigtail cable, read by both models (the spring model lumps
    C_dn d l / 2 at each end; 0: the spring model before issue 24) [-]."""
    tangential_drag: NonNegative = None
    """Tangential drag coefficient of the elastic pigtail, on the area pi d l [-]."""
    normal_added_mass: NonNegative = None
    """Normal added-mass coefficient of the elastic pigtail [-]."""
    line_damping_ratio: NonNegative = None
    """Axial material damping of the elastic pigtail, of critical [-]."""


class TowfishSection(ConfigModel):
    """[towfish]: mass, buoyancy, the centre of gravity below the centre of buoyancy and the
    instrument's working range (beyond it a run's status is out_of_range)."""

    mass_kg: Positive = None
    """Mass of the towfish."""
    buoyancy_fraction: BuoyancyFraction = None
    """Buoyancy over weight minus one (0.05: trimmed 5 % buoyant) [-]."""
    r_cg_cm: Vector3 = None
    """Centre of gravity relative to the centre of buoyancy [x, y, z] (x forward, y starboard, z down) [cm]."""
    r_cg_scale: NonNegative = None
    """Factor on `r_cg_cm` (a sweep axis) [-]."""
    working_roll_deg: Positive = None
    """The instrument's working range in roll: beyond it a run's status is out_of_range."""
    working_pitch_deg: Positive = None
    """The instrument's working range in pitch: beyond it a run's status is out_of_range."""


# the stern planes' size and station [m]: within 10 m, five lengths of the seed's 2.03 m towfish
# (a fin beyond it is not this body's, and its added mass overflows; issue 30's fuzzing)
FinSize = Annotated[float, Field(gt=0, le=10)]
FinStation = Annotated[float, Field(ge=-10, le=10)]


class FinsSection(ConfigModel):
    """[fins]: the stern planes' chord, span, position and stall angle."""

    chord_m: FinSize = None
    """Chord of each stern plane (NACA 0012)."""
    span_m: FinSize = None
    """Exposed span of each fin."""
    x_m: FinStation = None
    """Quarter-chord station (centre of pressure) of the fins, from the centre of buoyancy (negative aft)."""
    stall_angle_deg: Positive = None
    """Stall angle of the fins."""


class ActuatorSection(ConfigModel):
    """[actuator]: the planes' limit, motor rate, gearing, lag and encoder resolution."""

    limit_deg: Positive = None
    """Plane angle limit (the limit switches)."""
    motor_rate_deg_per_s: Positive = None
    """Motor rate, before the gearing."""
    gear_speedup: Positive = None
    """Speed-up of the chain and sprocket between motor and plane [-]."""
    time_constant_s: Positive = None
    """Time constant of the servo's position loop."""
    encoder_resolution_deg: NonNegative = None
    """Step of the shaft encoder's quantisation, at the plane (0: none)."""


class ControllerSection(ConfigModel):
    """[controller]: the PID loops of pitch and roll (gains left out, or None: the presets'
    Ziegler-Nichols gains at the nearest speed), digital (sampled) or continuous."""

    feedback: bool = None
    """The PID loops steer the planes; false: the planes hold their static angles."""
    mode: literal_of(("digital", "continuous")) = None  # type: ignore[valid-type]
    """PID: "digital" (zero-order hold at `sample_period_s`) or "continuous"."""
    nonlinearity: literal_of(("exact", "smooth", "ste")) = None  # type: ignore[valid-type]
    """The controller's nonlinearities (quantisers, dead zone, limits): "exact", "smooth" surrogates, or "ste" exact
    forward with the surrogate's gradient (straight-through, for tuning)."""
    sample_period_s: Positive = None
    """Sample period of the digital controller."""
    sensor_resolution_deg: NonNegative = None
    """Step of the tilt sensor's rounding quantiser (0: exact reading)."""
    dead_zone_deg: NonNegative = None
    """Dead zone around zero tilt."""
    static_elevator_deg: Finite = None
    """The operator's trim of the elevator (both planes together)."""
    static_aileron_deg: Finite = None
    """The operator's trim of the aileron (the planes against each other)."""
    pitch_Kc: NonNegative | None = None
    """Proportional gain of the pitch loop; left out: the presets' Ziegler-Nichols gain at the nearest speed [-]."""
    pitch_Ti_s: Positive | None = None
    """Integral time of the pitch loop; left out: Ziegler-Nichols."""
    pitch_Td_s: NonNegative | None = None
    """Derivative time of the pitch loop; left out: Ziegler-Nichols."""
    roll_Kc: NonNegative | None = None
    """Proportional gain of the roll loop; left out: Ziegler-Nichols [-]."""
    roll_Ti_s: Positive | None = None
    """Integral time of the roll loop; left out: Ziegler-Nichols."""
    roll_Td_s: NonNegative | None = None
    """Derivative time of the roll loop; left out: Ziegler-Nichols."""


class InitialSection(ConfigModel):
    """[initial]: start at the static trim ("equilibrium") or level at its positions ("level")."""

    start: literal_of(("equilibrium", "level")) = None  # type: ignore[valid-type]
    """"equilibrium": the static trim (with feedback: level attitude, planes trimmed, integrators holding the trim;
    without: the passive equilibrium); "level": level at the passive equilibrium's positions."""


class TowfishSimulation(SimulationSection):
    """[simulation]: the shared section and the elastic pigtail's implicit integrator (issue 31)."""

    integrator: Literal["rk4", "implicit"] = None
    """"rk4" (when left out): the engine's RK4 at the line's stable step (the reference); "implicit"
    the elastic pigtail by generalised-alpha and the bodies by RK4 at `implicit_dt_s` (only with
    pigtail.model = "elastic"; towjax.physics.towline_implicit)."""
    implicit_dt_s: Positive = None
    """The implicit integrator's step (0.02 s when left out); it must
    divide `save_dt_s` and the controller's sample period."""


class TowfishConfig(ConfigModel):
    """The whole configuration (every section; ``system`` names the system)."""

    system: str = None
    tow: TowSection = None
    pigtail: PigtailSection = None
    towfish: TowfishSection = None
    fins: FinsSection = None
    actuator: ActuatorSection = None
    controller: ControllerSection = None
    waves: WavesSection = None
    initial: InitialSection = None
    simulation: TowfishSimulation = None
    metrics: MetricsSection = None


def _implicit_steps_the_elastic_pigtail(cfg: Mapping[str, Any]) -> list[tuple[str, str]]:
    """``simulation.integrator = "implicit"`` steps the elastic pigtail (the spring pigtail has no
    line to step)."""
    if cfg["simulation"]["integrator"] == "implicit" and cfg["pigtail"]["model"] != "elastic":
        return [("simulation.integrator", 'the implicit integrator steps the elastic pigtail (pigtail.model = '
                 f'"elastic"), got "implicit" with pigtail.model = {cfg["pigtail"]["model"]!r}')]  # fmt: skip
    return []


def _implicit_step_fits(cfg: Mapping[str, Any]) -> list[tuple[str, str]]:
    """``simulation.implicit_dt_s`` only with the implicit integrator, and a divisor of the save
    interval and (digital control) of the sample period, on whose instants the run saves and samples."""
    sim, ctrl = cfg["simulation"], cfg["controller"]
    step = sim["implicit_dt_s"]
    if sim.get("integrator") != "implicit":
        return [("simulation.implicit_dt_s", f'only the implicit integrator takes it (simulation.integrator = '
                 f'"implicit"), got {step!r}')]  # fmt: skip
    periods = [("simulation.save_dt_s", sim["save_dt_s"])]
    if ctrl["mode"] == "digital":
        periods.append(("controller.sample_period_s", ctrl["sample_period_s"]))
    for name, period in periods:
        if not divides(period, step):
            return [("simulation.implicit_dt_s", f"must divide {name} = {period:g} s, got {step!r}")]
    return []


def _pigtail_displaces_water(cfg: Mapping[str, Any]) -> list[tuple[str, str]]:
    w, ws = cfg["pigtail"]["mass_per_length_kg_per_m"], cfg["pigtail"]["submerged_weight_N_per_m"]
    if ws >= w * GRAVITY:
        return [("pigtail.submerged_weight_N_per_m",
                 f"must be below the weight in air, mass_per_length_kg_per_m x g = {w * GRAVITY:.4g} N/m "
                 f"(the line would displace no water), got {ws!r}")]  # fmt: skip
    return []


# the pigtail's sag parameter q l / H (sag over span = q l / 8 H): the spring-damper's Irvine
# stiffness and rest length (physics.pigtail_spring_damper) describe a line that hangs as a
# parabola between its ends; at 10 (sag 1.25 spans) it no longer does. The seed's: 4 x 50 / 115 = 1.7
MAX_SAG_PARAMETER = 10.0


def _pigtail_hangs_as_a_parabola(cfg: Mapping[str, Any]) -> list[tuple[str, str]]:
    pg = cfg["pigtail"]
    if pg["model"] != "spring" or pg["law"] != "linear":  # only the linear law reads q and H
        return []
    sag = pg["normal_load_N_per_m"] * pg["length_m"] / pg["reference_tension_N"]
    if not sag <= MAX_SAG_PARAMETER:
        return [("pigtail.normal_load_N_per_m", f"gives a sag parameter q l / H = {sag:.4g} above "
                 f"{MAX_SAG_PARAMETER:g} (the line would hang far deeper than its span: no spring-damper), got "
                 f"{pg['normal_load_N_per_m']!r}")]  # fmt: skip
    return []


# the spring-damper's Irvine stiffness (physics.pigtail_spring_damper) is the small-strain theory
# of an elastic cable (Irvine 1981, ch. 2: the stretch H l / EA a small correction to the chord);
# at a strain H / EA of 10 % the umbilical's strength member has broken (steel wire 1-2 %, aramid
# 2-4 %, polyester 10-15 % at break). The seed's: 115 N / 1e6 N = 1.2e-4
MAX_REFERENCE_STRAIN = 0.1


def _reference_tension_stretches_little(cfg: Mapping[str, Any]) -> list[tuple[str, str]]:
    """The linear law's reference tension H is a static pull: H / EA below ``MAX_REFERENCE_STRAIN``.
    Before: a huge H (e.g. 1e300 N) gave the linear law a rest length of -5e295 m and a NaN static
    residual, which the error blamed on ``pigtail.length_m``."""
    pg = cfg["pigtail"]
    if pg["model"] != "spring" or pg["law"] != "linear":  # only the linear law reads H
        return []
    tension, ea = pg["reference_tension_N"], pg["axial_stiffness_N"]
    if not tension / ea <= MAX_REFERENCE_STRAIN:
        return [("pigtail.reference_tension_N", f"must stretch the pigtail by at most {MAX_REFERENCE_STRAIN:g} "
                 f"(H / EA, the small-strain cable the spring-damper's Irvine stiffness is taken from; an umbilical "
                 f"breaks before): at axial_stiffness_N = {ea:g} at most {MAX_REFERENCE_STRAIN * ea:.4g} N, "
                 f"got {tension!r}")]  # fmt: skip
    return []


def _sampling_fits_the_steps(cfg: Mapping[str, Any]) -> list[tuple[str, str]]:
    """A digital controller samples at instants the run saves and steps on: its period and the
    save interval are multiples of one another, and RK4's step divides the period."""
    ctrl, sim = cfg["controller"], cfg["simulation"]
    if ctrl["mode"] != "digital":
        return []
    period, save, dt0 = ctrl["sample_period_s"], sim["save_dt_s"], sim["dt0_s"]
    errors = []
    small, large = sorted((period, save))
    if abs(round(large / small) * small - large) > 1e-9 * large:
        text = f"and simulation.save_dt_s = {save:g} must be multiples of one another, got {period!r}"
        errors.append(("controller.sample_period_s", text))
    if sim["solver"] == "rk4" and abs(round(period / dt0) * dt0 - period) > 1e-9 * period:
        errors.append(("simulation.dt0_s", f"must divide controller.sample_period_s = {period:g}, got {dt0!r}"))
    return errors


def _hull_is_prolate(cfg: Mapping[str, Any]) -> list[tuple[str, str]]:
    """The hull is a prolate spheroid of the preset's length L whose volume is the fish's
    displacement, m (1 + buoyancy_fraction) / rho (``coefficients.hull_geometry``): its diameter
    d = sqrt(6 V / (pi L)) must stay below L, or the spheroid's added mass and wetted area (and
    the slender-body coefficients) have no meaning; the heaviest fish is rho pi L^3 / (6 (1 + b)).
    Before: a math domain error in ``hull_geometry`` (issue 30's fuzzing, e.g. mass_kg = 1e300)."""
    p = presets.load(PRESET_FILE, __package__)
    tf = cfg["towfish"]
    length, rho = float(p["towfish"]["hull_length_m"]), float(p["water"]["density_kg_per_m3"])
    heaviest = rho * math.pi * length**3 / (6.0 * (1.0 + tf["buoyancy_fraction"]))
    if not tf["mass_kg"] < heaviest:
        return [("towfish.mass_kg", f"must be below {heaviest:.4g} kg at buoyancy_fraction = "
                 f"{tf['buoyancy_fraction']:g}, where the hull (a prolate spheroid of length {length:g} m "
                 f"displacing the fish's volume) would be as wide as it is long, got {tf['mass_kg']!r}")]  # fmt: skip
    return []


RULES: tuple[Rule, ...] = (
    Rule(("pigtail.mass_per_length_kg_per_m", "pigtail.submerged_weight_N_per_m"), _pigtail_displaces_water),
    Rule(("pigtail.normal_load_N_per_m", "pigtail.length_m", "pigtail.reference_tension_N", "pigtail.model",
          "pigtail.law"),
         _pigtail_hangs_as_a_parabola),
    Rule(("pigtail.reference_tension_N", "pigtail.axial_stiffness_N", "pigtail.model", "pigtail.law"),
         _reference_tension_stretches_little),
    Rule(("controller.mode", "controller.sample_period_s", "simulation.save_dt_s", "simulation.dt0_s",
          "simulation.solver"), _sampling_fits_the_steps),
    Rule(("towfish.mass_kg", "towfish.buoyancy_fraction"), _hull_is_prolate),
    Rule(("simulation.integrator", "pigtail.model"), _implicit_steps_the_elastic_pigtail),
    Rule(("simulation.implicit_dt_s", "simulation.save_dt_s", "controller.mode", "controller.sample_period_s"),
         _implicit_step_fits),
)  # fmt: skip


def check(cfg: Mapping[str, Any]) -> list[tuple[str, str]]:
    """Every problem of a merged configuration as (dotted path, message naming the value), at once."""
    return check_all(TowfishConfig, dict(cfg), RULES)
