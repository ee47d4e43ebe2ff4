"""Configuration, case building and the registry entry of ``towed_barge_waves`` (sections: ``schema``).

Scenario keys (units in the names; defaults: seed 002 at model scale, symmetrical bridle)::

    [barge]
    preset = "1B"                  # "1B" (seed 002, hull barge_1B) or "2B" (seed 003, hull barge_2B)
    hull_form = "raked"            # "raked" (raked ends, the seed's volume, Cb 0.92) or "box" (L x B x d, Cb 1)
    scale = 50.0                   # Froude scale ratio lambda of the case: 50 model, 1 full scale
    dofs = "surge,heave,pitch"     # the free DOFs (comma-separated names of surge..yaw, or "all")
    kyy_over_L = 0.3266            # pitch radius of gyration / L (seed 002 Table 1)
    kzz_over_L = 0.3266            # yaw radius of gyration / L (assumed = kyy)
    kxx_over_B = 0.35              # roll radius of gyration / B (assumed)
    derivatives = "barge_2B"       # MMG derivatives of seed 000's Table 2 (towjax/presets/fitriadhy_yasukawa_2011.toml)
    resistance = "constant"        # surge resistance: "constant" (-X'uu of derivatives, ~u^2) or "ittc1957"
                                   # ((1 + k) C_F(Re) at the case's Reynolds number; physics.ship_resistance)
    forward_speed = "encounter"    # "encounter" (zero-speed coefficients at w_e), "stf" (+ the heave-pitch
                                   # forward-speed terms of Salvesen, Tuck & Faltinsen 1970 in the radiation
                                   # and the diffraction) or "stf_radiation" (the radiation's alone)
    initial_trim_deg = 5.0         # bow up at t = 0 (seed 002)
    initial_yaw_deg = 0.0          # bow to starboard at t = 0: the disturbance that starts slewing
    [tow]
    speed_mps = 0.509              # the tug's constant speed
    towline_length_over_L = 1.0    # unstretched main line / L (tug to apex, or to the tow point)
    towline_stiffness_N_per_m = 7.347
    towline_damping_Ns_per_m = 0.0 # single line only
    towline = "spring"             # "spring" (the seeds' massless spring) or "catenary" (weighted, sagging)
    towline_weight_N_per_m = 0.0   # submerged weight per length, for "catenary"
    tow_point_x_over_L = 0.5       # l'_b: bow points / tow point ahead of midship
    tow_point_height_m = 0.0       # above the waterline (barge side), and the tug's:
    tug_point_height_m = 0.0
    [bridle]
    legs = 2                       # 2: a bridle; 0: a single line to the tow point on the centreline
    tow_angle_deg = 0.0            # apex direction from the centreline, + to starboard; 0 symmetrical
    apex_distance_over_B = 1.0     # apex distance from the middle of the bow points / B
    bow_spread_over_B = 1.0        # distance between the bow points / B
    leg_length_port_m = 0.0        # the legs' unstretched lengths, given both or neither (0): given, they
    leg_length_starboard_m = 0.0   # replace tow angle and apex distance (and must reach an apex)
    leg_stiffness_over_towline = 1000.0   # each leg's stiffness / the main line's (large: rigid)
    [waves]                        # one regular wave
    wavelength_over_L = 1.0
    height_m = 0.03
    heading_deg = 180.0            # travel-to direction relative to the tow's course: 180 head seas
    ramp_s = 5.0
    phase_deg = 0.0                # the wave's phase at t = 0 at the earth frame's origin
    [simulation]                   t_end_s, save_dt_s, solver, adaptive, dt0_s, rtol, atol, max_steps
    [metrics]                      window_start_s
"""

from __future__ import annotations

import copy
import math
from collections.abc import Mapping
from typing import Any

import jax.numpy as jnp
import numpy as np

import towjax.systems.towed_barge_waves.schema as schema
from towjax.core.registry import Case, ConfigError, Configuration, Outputs, SimulationOptions, SystemEntry
from towjax.systems.towed_barge_waves.model import TowedBargeWaves
from towjax.systems.towed_barge_waves.schema import parse_dofs as parse_dofs

NAME = "towed_barge_waves"

DEFAULT_CONFIG: dict[str, Any] = {
    "barge": {"preset": "1B", "hull_form": schema.DEFAULT_HULL_FORM, "scale": 50.0, "dofs": "surge,heave,pitch",
              "kyy_over_L": 0.3266, "kzz_over_L": 0.3266, "kxx_over_B": 0.35, "derivatives": "barge_2B",
              "resistance": "constant", "forward_speed": "encounter", "initial_trim_deg": 5.0, "initial_yaw_deg": 0.0},
    "tow": {"speed_mps": 0.509, "towline_length_over_L": 1.0, "towline_stiffness_N_per_m": 7.347,
            "towline_damping_Ns_per_m": 0.0, "towline": "spring", "towline_weight_N_per_m": 0.0,
            "tow_point_x_over_L": 0.5, "tow_point_height_m": 0.0, "tug_point_height_m": 0.0},
    "bridle": {"legs": 2, "tow_angle_deg": 0.0, "apex_distance_over_B": 1.0, "bow_spread_over_B": 1.0,
               "leg_length_port_m": 0.0, "leg_length_starboard_m": 0.0, "leg_stiffness_over_towline": 1000.0},
    "waves": {"wavelength_over_L": 1.0, "height_m": 0.03, "heading_deg": 180.0, "ramp_s": 5.0, "phase_deg": 0.0},
    "simulation": {"t_end_s": 40.0, "save_dt_s": 0.02, "solver": "rk4", "adaptive": False, "dt0_s": 0.01,
                   "rtol": 1e-6, "atol": 1e-8, "max_steps": 100_000},
    "metrics": {"window_start_s": 20.0},
}  # fmt: skip

def merged(config: Mapping[str, Any]) -> dict[str, Any]:
    """The defaults overlaid with ``config``'s sections (unknown sections and keys kept, for ``check``)."""
    out = copy.deepcopy(DEFAULT_CONFIG)
    for section, table in config.items():
        if section == "system":
            continue
        if isinstance(table, Mapping) and isinstance(out.get(section), dict):
            out[section].update(copy.deepcopy(dict(table)))
        else:
            out[section] = copy.deepcopy(table)
    return out


def check(config: dict[str, Any]) -> list[tuple[str, str]]:
    """Every problem of a configuration (merged over the defaults), as (path, message), at once:
    the sections' declared checks and the cross-field rules (``schema``)."""
    return schema.check(merged(config))


def build_system(cfg: dict[str, Any]) -> TowedBargeWaves:
    """The parameters of a checked, merged configuration (module docstring)."""
    from towjax import presets
    from towjax.hydro import database
    from towjax.physics.bridle import Bridle, legs_for_tow_angle
    from towjax.physics.hull_mmg import Hull
    from towjax.physics.towline_spring import SpringLine
    from towjax.physics.wave_kinematics import GRAVITY, WaveComponents
    from towjax.systems.towed_barge_waves.hydro import fitted, scale_database

    b, t, br, w = cfg["barge"], cfg["tow"], cfg["bridle"], cfg["waves"]
    hull_name = schema.database_name(b)
    lam = float(b["scale"])
    free = parse_dofs(b["dofs"])
    db = scale_database(database.load(hull_name), lam, froude_krylov=b["forward_speed"] == "stf")
    length, breadth, draft = schema.dimensions(b)
    rho = float(db.water_density)
    mass = rho * float(db.displaced_volume)
    inertia = np.diag([mass, mass, mass, mass * (b["kxx_over_B"] * breadth) ** 2,
                       mass * (b["kyy_over_L"] * length) ** 2, mass * (b["kzz_over_L"] * length) ** 2])  # fmt: skip
    derivs = presets.load()["hull_derivatives"][b["derivatives"]]
    f = jnp.asarray
    hull = Hull(length=f(length), breadth=f(breadth), draft=f(draft), volume=f(float(db.displaced_volume)),
                kzz_over_L=f(float(b["kzz_over_L"])), **{k: f(float(v)) for k, v in derivs.items()})  # fmt: skip
    omega, k, _ = schema.wave(cfg)
    mu = math.radians(w["heading_deg"])
    phase = math.radians(w["phase_deg"])
    waves = WaveComponents(amplitude=f([0.5 * w["height_m"]]), frequency=f([omega]), wavenumber=f([k]),
                           phase=f([phase]), direction=f([mu]), depth=f(np.inf), gravity=f(GRAVITY))  # fmt: skip
    x_tp = t["tow_point_x_over_L"] * length
    z_tp = -t["tow_point_height_m"]
    main = SpringLine(stiffness=f(float(t["towline_stiffness_N_per_m"])),
                      length=f(t["towline_length_over_L"] * length), damping=f(float(t["towline_damping_Ns_per_m"])))
    bridle = None
    attach_x = x_tp  # body-frame x of the point the main line pulls on (the rigid apex for a bridle)
    attach_y = 0.0
    if br["legs"] == 2:
        spread = br["bow_spread_over_B"] * breadth
        if br["leg_length_port_m"] > 0.0:
            legs = (float(br["leg_length_port_m"]), float(br["leg_length_starboard_m"]))
        else:
            legs = legs_for_tow_angle(spread, math.radians(br["tow_angle_deg"]), br["apex_distance_over_B"] * breadth)
        bow = np.array([[x_tp, -0.5 * spread, z_tp], [x_tp, 0.5 * spread, z_tp]])
        k_leg = br["leg_stiffness_over_towline"] * max(float(t["towline_stiffness_N_per_m"]), 1e-9)
        bridle = Bridle(bow_points=f(bow), leg_lengths=f(np.asarray(legs)), leg_stiffness=f(np.full(2, k_leg)))
        from towjax.physics.bridle import rigid_apex

        apex = np.asarray(rigid_apex(bridle))
        attach_x, attach_y = float(apex[0]), float(apex[1])
    curve = resistance_curve(cfg, length, breadth, draft)
    # the steady tow: the line stretched by the calm-water resistance, the model's own (hull_loads):
    # R = -X'uu (1/2) rho L d U^2, or the ITTC-1957 curve's R_V(U)
    if curve is None:
        resistance = -float(derivs["Xuu"]) * 0.5 * rho * length * draft * t["speed_mps"] ** 2
    else:
        from towjax.physics.ship_resistance import viscous_resistance

        resistance = float(viscous_resistance(curve, jnp.asarray(rho), jnp.asarray(float(t["speed_mps"]))))
    stiffness = float(t["towline_stiffness_N_per_m"])
    stretch = resistance / stiffness if stiffness > 0 else 0.0
    tug0 = np.array([0.0, attach_y, -t["tug_point_height_m"]])
    origin_x = -(math.sqrt(max((main.length + stretch) ** 2 - (z_tp + t["tug_point_height_m"]) ** 2, 0.0))
                 + attach_x)  # fmt: skip
    if stiffness == 0.0:
        origin_x = -(float(main.length) + attach_x)
    line_weight = None
    if t["towline"] == "catenary":  # the steady tow's span: the catenary carrying H = R
        from towjax.physics.towline_spring import catenary_span

        line_weight = f(float(t["towline_weight_N_per_m"]))
        pull = max(resistance, 1e-6 * float(line_weight) * float(main.length))  # at U = 0 the line hangs
        span = float(catenary_span(main, line_weight, pull, t["tow_point_height_m"] - t["tug_point_height_m"]))
        origin_x = -(span + attach_x)
    radiation = fitted(hull_name, free, lam)
    speed_memory = None
    if b["forward_speed"] != "encounter":  # C_r A_r^-1: the memory's part of the fluid momentum (model docstring)
        a_r, c_r = np.asarray(radiation.a), np.asarray(radiation.c)
        speed_memory = f(np.linalg.solve(a_r.T, c_r.T).T)
    return TowedBargeWaves(
        db=db, radiation=radiation, waves=waves, hull=hull, mass=f(inertia),
        speed=f(float(t["speed_mps"])), main=main, tow_point=f(np.array([x_tp, 0.0, z_tp])), tug_point0=f(tug0),
        origin_x=f(origin_x), ramp=f(float(w["ramp_s"])), bridle=bridle, free=free, resistance=curve,
        line_weight=line_weight, speed_memory=speed_memory, speed_diffraction=b["forward_speed"] == "stf",
    )  # fmt: skip


def resistance_curve(cfg: Mapping[str, Any], length: float, breadth: float, draft: float) -> Any:
    """The ITTC-1957 viscous resistance of the case's hull (``physics.ship_resistance``), or None
    for ``barge.resistance = "constant"`` (seed 000's X'uu in the MMG hull). Reynolds length L
    and the hull's wetted surface at the case's scale (the box's, or with ``hull_form = "raked"``
    the raked hull's, ``ship_resistance.raked_wetted_surface``), sea water at 15 deg C (nu = 1.18831e-6 m^2/s,
    the model's rho = 1025 kg/m^3 is sea water's); the form factor 1 + k1 of Holtrop & Mennen
    (1982) from the preset's (seed's) dimensions, its Cb = V / (L B d) (0.93 for 1B, 0.92 for
    2B) as the prismatic coefficient (midship coefficient 1: a barge's box section, assumed),
    lcb = 0 (the model's centre of gravity amidships) and a normal stern (C_stern = 0): 1.65 for
    1B, 2.06 for 2B, an extrapolation (the regression's ships end near C_P = 0.85; 2B's L/B =
    2.86 and B/T = 7.8 lie outside it too)."""
    if cfg["barge"]["resistance"] == "constant":
        return None
    from towjax.physics import ship_resistance as sr

    hull = schema.hulls()[cfg["barge"]["preset"]]
    cb = hull["volume_m3"] / (hull["L_m"] * hull["B_m"] * hull["d_m"])
    form = sr.holtrop_mennen_form_factor(hull["L_m"], hull["B_m"], hull["d_m"], hull["volume_m3"], cb)
    if cfg["barge"]["hull_form"] == "raked":
        surface = sr.raked_wetted_surface(length, breadth, draft, length * (1.0 - cb))
    else:
        surface = sr.box_wetted_surface(length, breadth, draft)
    f = jnp.asarray
    return sr.ViscousResistance(length=f(length), wetted_surface=f(surface),
                                form_factor=f(form), kinematic_viscosity=f(sr.SEA_WATER_VISCOSITY_15C))  # fmt: skip


def options(cfg: Mapping[str, Any]) -> SimulationOptions:
    s = cfg["simulation"]
    return SimulationOptions(t_end=float(s["t_end_s"]), save_dt=float(s["save_dt_s"]), solver=s["solver"],
                             adaptive=bool(s["adaptive"]), dt0=float(s["dt0_s"]), rtol=float(s["rtol"]),
                             atol=float(s["atol"]), max_steps=int(s["max_steps"]))  # fmt: skip


def build_case(config: dict[str, Any], seed: int = 0) -> Case:
    """Check, then build parameters, the initial state (at rest in the moving frame, the initial trim)
    and the run options. ``seed`` is not used (regular waves, no randomness)."""
    errors = check(config)
    if errors:
        raise ConfigError(errors)
    cfg = merged(config)
    system = build_system(cfg)
    b = cfg["barge"]
    y0 = system.initial_state(math.radians(b["initial_trim_deg"]), math.radians(b["initial_yaw_deg"]))
    return Case(system, y0, options(cfg), float(cfg["metrics"]["window_start_s"]), cfg)


def parameters(config: dict[str, Any]) -> TowedBargeWaves:
    errors = check(config)
    if errors:
        raise ConfigError(errors)
    return build_system(merged(config))


def presets_listing() -> dict[str, list[str]]:
    return {"barge": sorted(schema.hulls())}


def summary(config: dict[str, Any]) -> str:
    cfg = merged(config)
    legs = "bridle" if cfg["bridle"]["legs"] == 2 else "single line"
    return (f"barge {cfg['barge']['preset']} 1:{cfg['barge']['scale']:g}, {legs} "
            f"{cfg['bridle']['tow_angle_deg']:g} deg, U = {cfg['tow']['speed_mps']:g} m/s, "
            f"l' = {cfg['tow']['towline_length_over_L']:g}, lambda/L = {cfg['waves']['wavelength_over_L']:g}")


def make_entry() -> SystemEntry:
    return SystemEntry(
        name=NAME,
        description="barge towed in regular waves on a spring towline or bridle, 6-DOF Cummins + MMG (seeds 002/003)",
        system_type=TowedBargeWaves,
        configuration=Configuration(
            defaults=DEFAULT_CONFIG,
            check=check,
            build_case=build_case,
            parameters=parameters,
            static_paths=("barge.preset", "barge.hull_form", "barge.dofs", "barge.resistance", "barge.forward_speed",
                          "bridle.legs", "tow.towline"),
            integer_paths=frozenset({"bridle.legs", "simulation.max_steps"}),
            presets=presets_listing,
            summary=summary,
            schema=schema.TowedBargeConfig,
        ),
        outputs=Outputs(
            conventions={
                "wave_direction": "waves.heading_deg: the direction waves travel TO relative to the tow's course "
                                  "(north); 180 = head seas",
                "heave": "heave positive down (database axes); pitch positive bow up",
                "scale": "barge.scale = lambda of Froude scaling (50 model, 1 full scale); SI at that scale",
            },
        ),
        module="towjax.systems.towed_barge_waves",
    )  # fmt: skip
