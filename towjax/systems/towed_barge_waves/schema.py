"""The configuration of ``towed_barge_waves``, declared as pydantic models (``towjax.core.config``).

One model per section (the keys and their defaults: ``entry.DEFAULT_CONFIG`` and the module
docstring of ``entry``); ``[simulation]`` is the section every system shares
(``towjax.analysis.config.SimulationSection``). Each single-field bound is declared once here,
with its reason; the rules across fields and sections (a preset's table, the legs' geometry, the
hydrodynamic database's frequency range) are ``towjax.core.config.Rule``s in ``RULES``, which
``check`` runs wherever their inputs are valid on their own, so every problem is reported at
once.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping
from typing import Annotated, Any, Literal

from pydantic import Field, PlainValidator
from pydantic_core import PydanticCustomError

from towjax.analysis.config import WINDOW_WITHIN_RUN, MetricsSection, SimulationSection
from towjax.core.config import (
    ConfigModel,
    Finite,
    NonNegative,
    Positive,
    Rule,
    check_all,
    choice_of,
)
from towjax.systems.towed_barge_waves.model import DOF_NAMES

PRESET_FILE = "bridle_towline_cfd.toml"


def hulls() -> dict[str, dict[str, Any]]:
    """The barge presets of this system (``bridle_towline_cfd.toml``'s ``[barge.*]``)."""
    from towjax import presets

    return presets.load(PRESET_FILE, __package__)["barge"]


def derivative_names() -> list[str]:
    """The MMG derivative sets of seed 000's Table 2 (shared presets)."""
    from towjax import presets

    return sorted(presets.load()["hull_derivatives"])


def parse_dofs(text: str) -> tuple[int, ...]:
    """"surge,heave,pitch" -> (0, 2, 4); "all" -> (0, ..., 5). ValueError naming a bad name."""
    if text.strip() == "all":
        return tuple(range(6))
    names = [n.strip() for n in text.split(",") if n.strip()]
    bad = [n for n in names if n not in DOF_NAMES]
    if bad or not names:
        raise ValueError(f"unknown DOF {bad[0]!r}" if bad else "no DOF given")
    if len(set(names)) != len(names):
        raise ValueError("a DOF is named twice")
    return tuple(sorted(DOF_NAMES.index(n) for n in names))


def _dofs(value: Any) -> Any:
    if not isinstance(value, str):
        raise PydanticCustomError("config_value_error", "{message}", {"message": f"must be text, got {value!r}"})
    try:
        parse_dofs(value)
    except ValueError as exc:
        text = f"{exc}; give names of {list(DOF_NAMES)} separated by commas, or 'all'"
        raise PydanticCustomError("config_value_error", "{message}", {"message": text}) from None
    return value


Dofs = Annotated[str, PlainValidator(_dofs, json_schema_input_type=str)]
# the radiation model, the hydrostatics and the towline's geometry are linear in the angles: the
# starting trim and yaw are small disturbances (below 30 deg, where sin x = x is 5 % off)
SmallAngle = Annotated[float, Field(gt=-30, lt=30)]
# a radius of gyration over the length (pitch, yaw) or the breadth (roll): a hull with all its
# mass at its ends (or sides) has 0.5
RadiusOfGyration = Annotated[float, Field(gt=0, le=0.5)]
# the main line's length in barge lengths: ocean tows run at 1 to about 10 L (the seeds: 1 to 3);
# 100 L leaves a wide margin (1e300 overflowed the tug's start position; issue 30's fuzzing)
TowlineLength = Annotated[float, Field(gt=0, le=100)]
MAX_LEG_OVER_L = 100.0  # a given bridle leg, in barge lengths: the main line's bound
# a tow point on the hull, from midship to the bow, in barge lengths (l'_b)
ForeBody = Annotated[float, Field(ge=0, le=0.5)]
# the bridle's apex ahead of the bow: at +-90 deg it would lie on the line through the bow points
TowAngle = Annotated[float, Field(gt=-90, lt=90)]
# the bow points lie on the deck: their distance is at most the breadth
BowSpread = Annotated[float, Field(gt=0, le=1)]


# the Froude scale ratio lambda of a model (1: full scale): the database is scaled by up to lambda^5,
# which underflowed to zero at 1e-300 (a ZeroDivisionError in a sweep's checks, issue 30's fuzzing);
# basin models lie within 1:1 to 1:1000
FroudeScale = Annotated[float, Field(ge=1, le=1000)]


class BargeSection(ConfigModel):
    """[barge]: the hull preset, its Froude scale, the free DOFs, radii of gyration, the MMG
    derivatives of the manoeuvring forces and the starting disturbance."""

    preset: choice_of(lambda: sorted(hulls()), "barge") = None  # type: ignore[valid-type]
    """The hull: "1B" (seed 002, hull barge_1B) or "2B" (seed 003, hull barge_2B)."""
    hull_form: Literal["box", "raked"] = None
    """The hull's shape for the hydrodynamic database and the displaced mass: "box" the
    rectangular box L x B x d (Cb = 1; databases barge_1B, barge_2B); "raked" rectangular sections
    with a flat bottom rising linearly to the waterline over the last r metres at bow and stern,
    r = L (1 - V / (L B d)), so that the hull displaces the preset's (seed's) volume, Cb 0.92
    (databases barge_1B_raked, barge_2B_raked; towjax.hydro.make_db.raked_mesh)."""
    scale: FroudeScale = None  # Froude scale ratio lambda [-]
    """Froude scale ratio lambda of the case: 50 model scale, 1 full scale [-]."""
    dofs: Dofs = None
    """The free DOFs: comma-separated names of surge, sway, heave, roll, pitch, yaw, or "all"; the others are held."""
    kyy_over_L: RadiusOfGyration = None  # [-]
    """Pitch radius of gyration over L (seed 002 Table 1)."""
    kzz_over_L: RadiusOfGyration = None  # [-]
    """Yaw radius of gyration over L (assumed equal to kyy)."""
    kxx_over_B: RadiusOfGyration = None  # [-]
    """Roll radius of gyration over B (assumed)."""
    derivatives: choice_of(derivative_names, "MMG derivatives") = None  # type: ignore[valid-type]
    """MMG derivative set of seed 000's Table 2 for the manoeuvring forces
    (towjax/presets/fitriadhy_yasukawa_2011.toml)."""
    resistance: Literal["constant", "ittc1957"] = None
    """The calm-water resistance in surge: "constant" R = -X'uu (1/2) rho L d u|u| with seed 000's
    X'uu of `derivatives` (grows exactly as u^2); "ittc1957" the viscous resistance
    (1 + k) C_F(Re) (1/2) rho S u|u| of the ITTC-1957 line at the case's own Reynolds number
    u L / nu (model scale at scale 50), the box's wetted surface and Holtrop & Mennen's (1982)
    form factor from the preset's Cb (towjax.physics.ship_resistance); no wave-making part."""
    forward_speed: Literal["encounter", "stf", "stf_radiation"] = None
    """How the forward speed enters the hydrodynamics: "encounter" the zero-speed coefficients at
    the encounter frequency only; "stf" with Salvesen, Tuck & Faltinsen's (1970) forward-speed
    terms of the heave-pitch radiation (B35 + U A33, A55 + U^2 A33 / w^2, ...) and of the
    diffraction pitch moment (-U / (i w_e) F_D,3); "stf_radiation" the radiation's terms alone.
    Needs heave and pitch free; sway and yaw keep the MMG hull's speed terms (the model's
    docstring)."""
    initial_trim_deg: SmallAngle = None
    """Trim at t = 0, bow up (seed 002)."""
    initial_yaw_deg: SmallAngle = None
    """Yaw at t = 0, bow to starboard: the disturbance that starts slewing."""


class TowSection(ConfigModel):
    """[tow]: the tug's constant speed and the main line (a linear spring with damping)."""

    speed_mps: NonNegative = None
    """The tug's constant speed."""
    towline_length_over_L: TowlineLength = None
    """Unstretched main line, tug to apex (or to the tow point), over L."""
    towline_stiffness_N_per_m: NonNegative = None
    """Stiffness of the main line, a linear spring."""
    towline_damping_Ns_per_m: NonNegative = None
    """Damping of the main line (a single line only; refused with a bridle)."""
    towline: Literal["spring", "catenary"] = None
    """The main line's model: "spring" the seeds' massless straight spring; "catenary" the same
    line (EA = stiffness x unstretched length) given `towline_weight_N_per_m` and hung as a
    quasi-static elastic catenary, so that its sag pulls the bow down and the pull's angle changes
    with the line's length and the tow points' heights (a single line, or the main line to the
    bridle's apex; towjax.physics.towline_spring.catenary_force)."""
    towline_weight_N_per_m: NonNegative = None
    """Submerged weight per unit length of the main line at the case's scale, for towline = "catenary"
    (refused with "spring", which has no weight)."""
    tow_point_x_over_L: ForeBody = None
    """l'_b: the bow points (or the tow point) ahead of midship, over L."""
    tow_point_height_m: Finite = None
    """Height of the barge's tow point above the waterline."""
    tug_point_height_m: Finite = None
    """Height of the tug's tow point above the waterline."""


class BridleSection(ConfigModel):
    """[bridle]: 2 legs from the bow points to an apex, or 0 (a single line to the tow point)."""

    legs: Literal[0, 2] = None
    """2: a bridle; 0: a single line to the tow point on the centreline."""
    tow_angle_deg: TowAngle = None
    """Apex direction from the centreline, positive to starboard; 0 symmetrical."""
    apex_distance_over_B: Positive = None
    """Distance of the apex from the middle of the bow points, over B."""
    bow_spread_over_B: BowSpread = None
    """Distance between the bow points, over B."""
    leg_length_port_m: NonNegative = None  # 0: from the tow angle and apex distance
    """Unstretched port leg; give both legs or neither (0): given, they replace tow angle and apex distance and must
    reach an apex."""
    leg_length_starboard_m: NonNegative = None
    """Unstretched starboard leg (with `leg_length_port_m`)."""
    leg_stiffness_over_towline: Positive = None
    """Each leg's stiffness over the main line's (large: rigid legs) [-]."""


class RegularWaveSection(ConfigModel):
    """[waves]: one regular wave, ramped in over ``ramp_s``; ``heading_deg`` the direction it
    travels to relative to the tow's course (180 head seas)."""

    wavelength_over_L: Annotated[float, Field(gt=0)] = None  # a wave length of zero has no wave
    """Wave length over L."""
    height_m: NonNegative = None
    """Wave height, crest to trough."""
    heading_deg: Finite = None
    """Direction the wave travels to, relative to the tow's course: 180 head seas."""
    ramp_s: NonNegative = None
    """Time over which the wave is ramped in from calm."""
    phase_deg: Finite = None
    """The wave's phase phi at t = 0 at the origin of the earth frame (elevation a cos(w t - k x cos mu
    - k y sin mu + phi), towjax.physics.wave_kinematics): where in its cycle the wave meets the
    barge's starting disturbance. A sweep axis over it (with the starting yaw) makes an ensemble of
    starts (seed 003's slewing)."""


class TowedBargeConfig(ConfigModel):
    """The whole configuration (every section; ``system`` names the system)."""

    system: str = None
    barge: BargeSection = None
    tow: TowSection = None
    bridle: BridleSection = None
    waves: RegularWaveSection = None
    simulation: SimulationSection = None
    metrics: MetricsSection = None


#: barge.hull_form's default (entry.DEFAULT_CONFIG): the seeds' hull with raked ends (issue 25)
DEFAULT_HULL_FORM = "raked"


def database_name(barge: Mapping[str, Any]) -> str:
    """The hydrodynamic database of a [barge] table: its preset's box or raked hull
    (``hull_form``; a table without it is read as the default's, ``DEFAULT_HULL_FORM``)."""
    form = barge.get("hull_form") or DEFAULT_HULL_FORM
    return hulls()[barge["preset"]]["hull" if form == "box" else "hull_raked"]


@functools.cache
def _database_hull(name: str) -> tuple[tuple[float, float, float], tuple[float, float]]:
    """((L, B, d) [m], (omega_min, omega_max) [rad/s]) of database ``name`` at its own scale: read
    once (a check runs for every axis value of a sweep)."""
    from towjax.hydro import database

    db = database.load(name)
    dims = dict(db.dimensions)
    lo, hi = db.frequency_range
    return (dims["length_m"], dims["breadth_m"], dims["draft_m"]), (float(lo), float(hi))


def dimensions(barge: Mapping[str, Any]) -> tuple[float, float, float]:
    """(L, B, d) [m] of the case's hull at its scale."""
    lam = float(barge["scale"])
    length, breadth, draft = _database_hull(database_name(barge))[0]
    return length / lam, breadth / lam, draft / lam


def wave(cfg: Mapping[str, Any]) -> tuple[float, float, float]:
    """(omega [rad/s], k [rad/m], omega_e [rad/s]) of the case's regular wave (deep water)."""
    from towjax.physics.wave_kinematics import GRAVITY

    length = dimensions(cfg["barge"])[0]
    k = 2.0 * math.pi / (cfg["waves"]["wavelength_over_L"] * length)
    omega = math.sqrt(GRAVITY * k)
    mu = math.radians(cfg["waves"]["heading_deg"])
    return omega, k, abs(omega - k * cfg["tow"]["speed_mps"] * math.cos(mu))


def _both_legs_or_neither(cfg: Mapping[str, Any]) -> list[tuple[str, str]]:
    legs = (cfg["bridle"]["leg_length_port_m"], cfg["bridle"]["leg_length_starboard_m"])
    if (legs[0] == 0.0) != (legs[1] == 0.0):
        return [("bridle.leg_length_port_m", f"give both leg lengths or neither (0), got {legs}")]
    return []


def _legs_reach_an_apex(cfg: Mapping[str, Any]) -> list[tuple[str, str]]:
    """Given leg lengths of a bridle must meet at an apex ahead of the bow points."""
    from towjax.physics.bridle import apex_error

    br = cfg["bridle"]
    legs = (br["leg_length_port_m"], br["leg_length_starboard_m"])
    if br["legs"] != 2 or legs[0] == 0.0 or legs[1] == 0.0:
        return []  # no bridle, or no lengths given (or only one: ``_both_legs_or_neither``)
    longest = MAX_LEG_OVER_L * dimensions(cfg["barge"])[0]
    if not max(legs) <= longest:
        # the bound of the main line's own length (towline_length_over_L <= 100); the configuration
        # fuzzing's legs of 1e300 m were accepted and built a non-finite tow
        why = (f"legs {legs} m: each at most {MAX_LEG_OVER_L:g} barge lengths ({longest:.6g} m), the bound of the "
               "main line's length")
        return [("bridle.leg_length_port_m", why), ("bridle.leg_length_starboard_m", why)]
    why = apex_error(br["bow_spread_over_B"] * dimensions(cfg["barge"])[1], legs)
    # both legs make the apex: each is named (issue 25: the error named the port leg only)
    return [("bridle.leg_length_port_m", why), ("bridle.leg_length_starboard_m", why)] if why else []


def _damping_on_the_single_line(cfg: Mapping[str, Any]) -> list[tuple[str, str]]:
    """The main line's damping acts on the single line only (``bridle.legs = 0``); with a bridle
    the model's lines are springs without damping, so a damping given there would be ignored
    (issue 25: it was accepted and had no effect)."""
    damping = cfg["tow"]["towline_damping_Ns_per_m"]
    if cfg["bridle"]["legs"] == 2 and damping != 0.0:
        return [("tow.towline_damping_Ns_per_m", "acts on the single line only (bridle.legs = 0); the bridle's "
                 f"lines have no damping in this model, so it would be ignored, got {damping!r}")]  # fmt: skip
    return []


def _catenary_line(cfg: Mapping[str, Any]) -> list[tuple[str, str]]:
    """The catenary towline hangs a weighted, elastic main line: it needs a weight and a stiffness
    (its EA); a weight given to the massless spring would be ignored."""
    t = cfg["tow"]
    weight = t["towline_weight_N_per_m"]
    if t["towline"] == "spring":
        if weight != 0.0:
            return [("tow.towline_weight_N_per_m", "the spring towline has no weight (it would be ignored); set "
                     f'tow.towline = "catenary" to hang a weighted line, got {weight!r}')]  # fmt: skip
        return []
    out = []
    if not weight > 0.0:
        out.append(("tow.towline_weight_N_per_m", f'must be > 0 for tow.towline = "catenary" (a catenary needs a '
                    f'weight; "spring" is the weightless line), got {weight!r}'))  # fmt: skip
    if not t["towline_stiffness_N_per_m"] > 0.0:
        out.append(("tow.towline_stiffness_N_per_m", 'must be > 0 for tow.towline = "catenary" (its EA is '
                    f"stiffness x length), got {t['towline_stiffness_N_per_m']!r}"))  # fmt: skip
    return out


def _stf_needs_heave_and_pitch(cfg: Mapping[str, Any]) -> list[tuple[str, str]]:
    """STF's forward-speed terms couple heave and pitch: both must be free."""
    b = cfg["barge"]
    if b["forward_speed"] != "encounter" and not {2, 4} <= set(parse_dofs(b["dofs"])):
        return [("barge.forward_speed", f"{b['forward_speed']!r} couples heave and pitch, so both must be in "
                 f"barge.dofs, got dofs {b['dofs']!r}")]  # fmt: skip
    return []


def _heights_within_the_line(cfg: Mapping[str, Any]) -> list[tuple[str, str]]:
    """The tug's and the tow point's heights differ by less than the towline's length (the line
    cannot span more height than it is long; issue 30's fuzzing found 1e300 m overflowing)."""
    t = cfg["tow"]
    length = t["towline_length_over_L"] * dimensions(cfg["barge"])[0]
    rise = abs(t["tug_point_height_m"] - t["tow_point_height_m"])
    if not rise < length:
        return [("tow.tug_point_height_m", f"differs from tow.tow_point_height_m by {rise:.6g} m, not less than the "
                 f"towline's length {length:.6g} m, got {t['tug_point_height_m']!r}")]  # fmt: skip
    return []


def _apex_between_bow_and_tug(cfg: Mapping[str, Any]) -> list[tuple[str, str]]:
    """A bridle's apex lies between the bow and the tug: its distance ahead of the bow points is
    less than the main line's length (issue 30's fuzzing: 1e300 breadths built an infinite tow)."""
    if cfg["bridle"]["legs"] != 2:
        return []
    _, breadth, _ = dimensions(cfg["barge"])
    apex = cfg["bridle"]["apex_distance_over_B"] * breadth
    line = cfg["tow"]["towline_length_over_L"] * dimensions(cfg["barge"])[0]
    if not apex < line:
        return [("bridle.apex_distance_over_B", f"puts the apex {apex:.6g} m ahead of the bow, not less than the "
                 f"towline's length {line:.6g} m (the apex lies between the bow and the tug), got "
                 f"{cfg['bridle']['apex_distance_over_B']!r}")]  # fmt: skip
    return []


def _encounter_in_database(cfg: Mapping[str, Any]) -> list[tuple[str, str]]:
    """The encounter frequency must lie in the hydrodynamic database's range at the case's scale
    (Froude: frequencies x sqrt(lambda)), where its coefficients were computed."""
    lam = float(cfg["barge"]["scale"])
    lo, hi = (v * math.sqrt(lam) for v in _database_hull(database_name(cfg["barge"]))[1])
    omega, _, omega_e = wave(cfg)
    if not lo <= omega_e <= hi:
        return [("waves.wavelength_over_L", f"the encounter frequency {omega_e:.4g} rad/s (wave {omega:.4g} rad/s at "
                 f"{cfg['tow']['speed_mps']:g} m/s) lies outside the database's range [{lo:.4g}, {hi:.4g}] rad/s "
                 f"at scale 1:{lam:g}")]  # fmt: skip
    return []


RULES: tuple[Rule, ...] = (
    Rule(("bridle.leg_length_port_m", "bridle.leg_length_starboard_m"), _both_legs_or_neither),
    Rule(("barge.preset", "barge.scale", "bridle.legs", "bridle.bow_spread_over_B", "bridle.leg_length_port_m",
          "bridle.leg_length_starboard_m"), _legs_reach_an_apex),
    Rule(("tow.towline_damping_Ns_per_m", "bridle.legs"), _damping_on_the_single_line),
    Rule(("tow.towline", "tow.towline_weight_N_per_m", "tow.towline_stiffness_N_per_m"), _catenary_line),
    Rule(("barge.forward_speed", "barge.dofs"), _stf_needs_heave_and_pitch),
    Rule(("barge.preset", "barge.scale", "tow.towline_length_over_L", "tow.tug_point_height_m",
          "tow.tow_point_height_m"), _heights_within_the_line),
    Rule(("barge.preset", "barge.scale", "bridle.legs", "bridle.apex_distance_over_B", "tow.towline_length_over_L"),
         _apex_between_bow_and_tug),
    WINDOW_WITHIN_RUN,
    Rule(("barge.preset", "barge.scale", "waves.wavelength_over_L", "waves.heading_deg", "tow.speed_mps"),
         _encounter_in_database),
)  # fmt: skip


def check(cfg: Mapping[str, Any]) -> list[tuple[str, str]]:
    """Every problem of a configuration merged over the defaults, as (path, message): the
    sections' own checks and every rule whose inputs are valid, at once."""
    return check_all(TowedBargeConfig, dict(cfg), RULES)
