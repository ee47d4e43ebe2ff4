"""Configuration of the two-stage towfish: defaults, the check (every problem at once, paths
named), the parameter pytree, the static equilibrium and the case.

Sections and keys (units in the names; left out: the presets' values)::

    [tow]        speed_mps = 2.0, catenary_length_m, catenary_drag_area_m2, depressor_mass_kg,
                 depressor_volume_m3, depressor_drag_area_m2
    [pigtail]    length_m = 50, reference_tension_N, normal_load_N_per_m, axial_stiffness_N, damping_ratio,
                 model = "spring" | "elastic" (the paper's spring-damper / the elastic lumped-mass line),
                 diameter_m, normal_drag (both models: the spring's normal drag area C_dn d l / 2 lumped at
                 each end), and for the elastic line: elements, mass_per_length_kg_per_m,
                 submerged_weight_N_per_m, tangential_drag, normal_added_mass, line_damping_ratio
    [towfish]    mass_kg, buoyancy_fraction, r_cg_cm = [x, y, z], r_cg_scale = 1 (a factor on r_cg, a sweep axis),
                 working_roll_deg = 15, working_pitch_deg = 20 (the instrument's working range: status out_of_range)
    [fins]       chord_m, span_m, x_m, stall_angle_deg
    [actuator]   limit_deg, motor_rate_deg_per_s, gear_speedup, time_constant_s, encoder_resolution_deg
    [controller] feedback = true, mode = "digital" | "continuous", nonlinearity = "exact" | "smooth" | "ste",
                 sample_period_s, sensor_resolution_deg, dead_zone_deg, static_elevator_deg,
                 static_aileron_deg, pitch_Kc, pitch_Ti_s, pitch_Td_s, roll_Kc, roll_Ti_s, roll_Td_s
                 (gains left out: the Ziegler-Nichols gains of the presets at the nearest speed)
    [waves]      the sea-state layer's section (towjax.environment.config), default sea state 2, head seas
    [initial]    start = "equilibrium" | "level" (at the static trim / level at the passive equilibrium's positions)
    [simulation] t_end_s, save_dt_s, solver, adaptive, dt0_s, rtol, atol, max_steps
    [metrics]    window_start_s

With the elastic pigtail the fixed RK4 step is dt0_s / n, the largest such step not above the
line's stable step (``towline_elastic.stable_time_step`` for a line speed through the water of
``ELASTIC_RELATIVE_SPEED``), as the yoon_kim_2012 system chooses its step: a finer or stiffer line
gets a smaller step, and the step still divides the sample and save periods. It depends on the
line's elements, length and material, not on the speed or the sea: a sweep over those with the
elastic pigtail sets a ``simulation.dt0_s`` below every case's stable step so that all its cases
share one step (one compiled program).
"""

from __future__ import annotations

import copy
import dataclasses
import math
from typing import Any

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

import towjax.systems.towfish_two_stage.coefficients as coefficients
import towjax.systems.towfish_two_stage.schema as schema
from towjax import presets
from towjax.core import ConfigError, SimulationOptions
from towjax.core.registry import Case
from towjax.physics import towline_elastic
from towjax.physics.pigtail_spring_damper import irvine_stiffness, rest_length
from towjax.physics.rigid_body_6dof import body_to_inertial
from towjax.physics.wave_kinematics import WaveComponents
from towjax.systems.towfish_two_stage.model import (
    Actuator,
    Controller,
    Fins,
    Hull,
    PIDGains,
    Tow,
    TowfishSystem,
    WorkingRange,
)

PRESET_FILE = schema.PRESET_FILE
GRAVITY = 9.80665
ELASTIC_RELATIVE_SPEED = 5.0  # m/s, the largest pigtail speed through the water the drag's step limit allows for
ELASTIC_KEYS = ("elements", "diameter_m", "mass_per_length_kg_per_m", "submerged_weight_N_per_m", "normal_drag",
                "tangential_drag", "normal_added_mass", "line_damping_ratio")  # fmt: skip


def preset() -> dict[str, Any]:
    """The raw presets table (``towjax/systems/towfish_two_stage/two_stage_towfish_2005.toml``)."""
    return copy.deepcopy(presets.load(PRESET_FILE, __package__))


def _defaults() -> dict[str, Any]:
    p = preset()
    tow = p["tow"]
    return {
        "tow": {"speed_mps": 2.0, "catenary_length_m": tow["catenary_length_m"],
                "catenary_drag_area_m2": tow["catenary_drag_area_m2"], "depressor_mass_kg": tow["depressor_mass_kg"],
                "depressor_volume_m3": tow["depressor_volume_m3"],
                "depressor_drag_area_m2": tow["depressor_drag_area_m2"]},
        "pigtail": {**{k: p["pigtail"][k] for k in ("length_m", "reference_tension_N", "normal_load_N_per_m",
                                                     "axial_stiffness_N", "damping_ratio")},
                    "model": "spring", "law": "linear", **{k: p["pigtail"]["elastic"][k] for k in ELASTIC_KEYS}},
        "towfish": {**{k: p["towfish"][k] for k in ("mass_kg", "buoyancy_fraction", "r_cg_cm", "working_roll_deg",
                                                     "working_pitch_deg")}, "r_cg_scale": 1.0},
        "fins": {k: p["fins"][k] for k in ("chord_m", "span_m", "x_m", "stall_angle_deg")},
        "actuator": {k: p["actuator"][k] for k in ("limit_deg", "motor_rate_deg_per_s", "gear_speedup",
                                                    "time_constant_s", "encoder_resolution_deg")},
        "controller": {"feedback": True, "mode": "digital", "nonlinearity": "exact",
                       "sample_period_s": p["controller"]["sample_period_s"],
                       "sensor_resolution_deg": p["controller"]["sensor_resolution_deg"],
                       "dead_zone_deg": p["controller"]["dead_zone_deg"], "static_elevator_deg": 0.0,
                       "static_aileron_deg": 0.0, "pitch_Kc": None, "pitch_Ti_s": None, "pitch_Td_s": None,
                       "roll_Kc": None, "roll_Ti_s": None, "roll_Td_s": None},
        "waves": {"sea_state": 2, "heading_deg": 180.0, "components": 20},
        "initial": {"start": "equilibrium"},
        "simulation": {"t_end_s": 200.0, "save_dt_s": 0.2, "solver": "rk4", "adaptive": False, "dt0_s": 0.01,
                       "rtol": 1e-6, "atol": 1e-8, "max_steps": 200_000},
        "metrics": {"window_start_s": 50.0},
    }  # fmt: skip


DEFAULT_CONFIG: dict[str, Any] = _defaults()

def check(config: dict[str, Any]) -> list[tuple[str, str]]:
    """Every problem of a merged configuration as (dotted path, message naming the value), at
    once: the sections declared in ``schema`` and its cross-field rules."""
    return schema.check(config)


def merged(config: dict[str, Any] | None = None) -> dict[str, Any]:
    """The defaults with ``config``'s sections laid over them (one level deep)."""
    out = copy.deepcopy(DEFAULT_CONFIG)
    for section, table in (config or {}).items():
        if isinstance(table, dict) and isinstance(out.get(section), dict):
            out[section] = {**out[section], **table}
        else:
            out[section] = table
    return out


def zn_gains(speed: float) -> dict[str, float]:
    """The presets' Ziegler-Nichols gains at the tabulated speed nearest ``speed``."""
    c = preset()["controller"]
    i = int(np.argmin(np.abs(np.asarray(c["zn_speeds_mps"]) - speed)))
    out = {}
    for ch in ("pitch", "roll"):
        kcr, pcr = c[f"zn_{ch}_Kcr"][i], c[f"zn_{ch}_Pcr_s"][i]
        out.update({f"{ch}_Kc": 0.25 * kcr, f"{ch}_Ti_s": 0.5 * pcr, f"{ch}_Td_s": 0.12 * pcr})
    return out


def build_waves(config: dict[str, Any], seed: int) -> WaveComponents:
    """The sea of the ``[waves]`` section for the case's seed (the sea-state layer,
    ``environment.config.build_waves``)."""
    from towjax.environment.config import build_waves as build

    return build(config["waves"], seed, "waves")


def parameters(config: dict[str, Any], seed: int = 0) -> TowfishSystem:
    """The parameter pytree of a checked configuration (raises ``ConfigError`` if not valid)."""
    errors = check(config)
    if errors:
        raise ConfigError(errors)
    p = preset()
    rho = float(p["water"]["density_kg_per_m3"])
    tf, fi, ac, ct, tw, pg = (config[s] for s in ("towfish", "fins", "actuator", "controller", "tow", "pigtail"))
    geo = {**p["towfish"], **{k: tf[k] for k in ("mass_kg", "buoyancy_fraction")}}
    fin_geo = {**p["fins"], **{k: fi[k] for k in ("chord_m", "span_m", "x_m")}}
    est = coefficients.estimate(geo, fin_geo, rho)
    L, d = geo["hull_length_m"], est["diameter_m"]
    base_radius = 0.5 * d * geo["base_diameter_over_d"]
    pos, normal = coefficients.fin_layout(fin_geo, base_radius)
    added = coefficients.added_mass_matrix(L, d, rho, pos, normal, est["fin_added_mass_kg"])
    mass = float(tf["mass_kg"])
    a, b = L / 2, d / 2
    inertia = np.diag([0.4 * mass * b**2, 0.2 * mass * (a**2 + b**2), 0.2 * mass * (a**2 + b**2)])
    f = np.asarray
    hull = Hull(mass=f(mass), weight=f(mass * GRAVITY), buoyancy=f(mass * (1 + tf["buoyancy_fraction"]) * GRAVITY),
                r_cg=f(tf["r_cg_scale"] * np.asarray(tf["r_cg_cm"], dtype=float) / 100.0), inertia_cb=f(inertia),
                added_mass=f(added),
                area=f(est["frontal_area_m2"]), length=f(L), cd0=f(est["cd0"]), cd_alpha=f(est["cd_alpha_per_rad2"]),
                cl_alpha=f(est["cl_alpha_per_rad"]), cm_alpha=f(est["cm_alpha_per_rad"]),
                tow_point=f([geo["tow_point_x_m"], 0.0, 0.0]))  # fmt: skip
    fins = Fins(position=f(pos), normal=f(normal), area=f(fin_geo["chord_m"] * fin_geo["span_m"]),
                cl_alpha=f(est["fin_cl_alpha_per_rad"]), aspect_ratio=f(est["fin_aspect_ratio"]),
                span_efficiency=f(float(fin_geo["span_efficiency"])), cd0=f(float(fin_geo["cd0"])),
                stall_angle=f(math.radians(fi["stall_angle_deg"])))  # fmt: skip
    rad = math.radians
    actuator = Actuator(limit=f(rad(ac["limit_deg"])),
                        rate_limit=f(rad(ac["motor_rate_deg_per_s"] * ac["gear_speedup"])),
                        time_constant=f(float(ac["time_constant_s"])),
                        encoder_resolution=f(rad(ac["encoder_resolution_deg"])))  # fmt: skip
    gains = zn_gains(float(tw["speed_mps"]))
    g = {k: (float(ct[k]) if ct.get(k) is not None else gains[k]) for k in gains}

    def pid(ch: str) -> PIDGains:
        return PIDGains(gain=f(g[f"{ch}_Kc"]), integral_time=f(g[f"{ch}_Ti_s"]), derivative_time=f(g[f"{ch}_Td_s"]))

    controller = Controller(pitch=pid("pitch"), roll=pid("roll"), feedback=f(1.0 if ct["feedback"] else 0.0),
                            sensor_resolution=f(rad(ct["sensor_resolution_deg"])),
                            dead_zone=f(rad(ct["dead_zone_deg"])),
                            static_elevator=f(rad(ct["static_elevator_deg"])),
                            static_aileron=f(rad(ct["static_aileron_deg"])))  # fmt: skip
    k = float(irvine_stiffness(pg["length_m"], pg["reference_tension_N"], pg["normal_load_N_per_m"],
                               pg["axial_stiffness_N"]))  # fmt: skip
    m_surge = mass + added[0, 0]
    dep_mass = tw["depressor_mass_kg"] + p["tow"]["depressor_added_mass_coefficient"] * rho * tw["depressor_volume_m3"]
    tow = Tow(speed=f(float(tw["speed_mps"])), link_length=f(float(tw["catenary_length_m"])),
              link_drag_area=f(float(tw["catenary_drag_area_m2"])), depressor_mass=f(dep_mass),
              depressor_wet_weight=f((tw["depressor_mass_kg"] - rho * tw["depressor_volume_m3"]) * GRAVITY),
              depressor_drag_area=f(float(tw["depressor_drag_area_m2"])), stiffness=f(k),
              damping=f(2 * pg["damping_ratio"] * math.sqrt(k) * math.sqrt(m_surge)),  # sqrt(k m) without overflow
              rest_length=f(float(rest_length(pg["length_m"], pg["reference_tension_N"], pg["normal_load_N_per_m"],
                                              k))),
              pigtail_drag_area=f(0.5 * pg["normal_drag"] * pg["diameter_m"] * pg["length_m"]),
              baumgarte=f(np.asarray(p["tow"]["baumgarte_per_s"], dtype=float)),
              pigtail_length=f(float(pg["length_m"])), pigtail_axial_stiffness=f(float(pg["axial_stiffness_N"])),
              damping_ratio=f(float(pg["damping_ratio"])), surge_mass=f(float(m_surge)))  # fmt: skip
    waves = build_waves(config, seed)
    period = float(ct["sample_period_s"]) if ct["mode"] == "digital" else None
    line = elastic_pigtail(pg, rho) if pg["model"] == "elastic" else None
    working = WorkingRange(roll=f(rad(tf["working_roll_deg"])), pitch=f(rad(tf["working_pitch_deg"])))
    return TowfishSystem(hull=hull, fins=fins, actuator=actuator, controller=controller, tow=tow,
                         waves=jax.tree.map(np.asarray, waves), density=f(rho), gravity=f(GRAVITY),
                         working_range=working, pigtail_line=line,
                         period=period, mode=ct["mode"], nonlinearity=ct["nonlinearity"],
                         pigtail_model=pg["model"], pigtail_law=pg["law"])  # fmt: skip


def elastic_pigtail(pg: dict[str, Any], density: float) -> towline_elastic.ElasticLine:
    """The elastic pigtail (``towline_elastic.ElasticLine``) of a checked ``[pigtail]`` table: the
    volume-equivalent diameter d_b = sqrt(4 (w - w_s / g) / (pi rho)) gives the table's submerged
    weight w_s [N/m] (0: the paper's neutrally buoyant, float-buoyed pigtail); axial stiffness
    ``axial_stiffness_N`` (the same EA as the spring model's elastic part); no breaking."""
    w = float(pg["mass_per_length_kg_per_m"])
    displaced = w - float(pg["submerged_weight_N_per_m"]) / GRAVITY  # kg/m of water displaced
    f = np.asarray
    line = towline_elastic.ElasticLine(
        int(pg["elements"]), unstretched_length=f(float(pg["length_m"])),
        axial_stiffness=f(float(pg["axial_stiffness_N"])),
        diameter=f(float(pg["diameter_m"])), mass_per_length=f(w),
        volume_diameter=f(math.sqrt(4.0 * displaced / (math.pi * density))),
        damping_ratio=f(float(pg["line_damping_ratio"])), normal_drag=f(float(pg["normal_drag"])),
        tangential_drag=f(float(pg["tangential_drag"])), normal_added_mass=f(float(pg["normal_added_mass"])),
        tangential_added_mass=f(0.0), water_density=f(density), gravity=f(GRAVITY), breaking_load=f(1e12),
    )  # fmt: skip
    return jax.tree.map(np.asarray, line)


def elastic_time_step(system: TowfishSystem, dt0: float) -> float:
    """The fixed RK4 step [s] with the elastic pigtail: dt0 / n, the largest not above the line's
    stable step (module docstring); ``dt0`` with the spring pigtail."""
    if system.pigtail_model != "elastic":
        return dt0
    stable = float(towline_elastic.stable_time_step(system.pigtail_line, relative_speed=ELASTIC_RELATIVE_SPEED))
    return dt0 / max(1, math.ceil(dt0 / stable - 1e-12))


# -- the static equilibrium ------------------------------------------------------------------


def calm(system: TowfishSystem) -> TowfishSystem:
    """The same system in calm water (zero wave amplitudes)."""
    return eqx.tree_at(lambda s: s.waves.amplitude, system, jnp.zeros_like(system.waves.amplitude))


def _state(system: TowfishSystem, z: jax.Array, free: str) -> Any:
    """A steady state of the tow from the unknowns ``z`` (9,): ``free = "attitude"``: (roll, pitch,
    yaw, fish position - pivot (3), depressor - pivot (3)) with the planes at the static commands;
    ``"planes"``: (elevator, aileron, yaw, ...) at level attitude."""
    c = system.controller
    if free == "attitude":
        euler = z[:3]
        de, da = c.static_elevator, c.static_aileron
    else:
        euler = jnp.stack([0.0 * z[0], 0.0 * z[0], z[2]])
        de, da = z[0], z[1]
    planes = jnp.stack([de + da, de - da])

    R = body_to_inertial(euler)
    U = system.tow.speed
    v_inertial = jnp.stack([U, 0.0 * U, 0.0 * U])
    zero2 = jnp.zeros(2)
    y = {
        "fish": {"position": z[3:6], "euler": euler, "velocity": R.T @ v_inertial, "omega": jnp.zeros(3)},
        "depressor": {"position": z[6:9], "velocity": v_inertial},
        "planes": planes,
        "pid": {"command": planes, "integral": zero2, "previous": zero2},
    }
    if system.pigtail_model == "elastic":  # the interior nodes z[9:], moving with the tow
        nodes = z[9:].reshape(-1, 3)
        y["pigtail"] = {"position": nodes, "velocity": jnp.broadcast_to(v_inertial, nodes.shape)}
    return y


def _residual(z: jax.Array, system: TowfishSystem, free: str) -> jax.Array:
    y = _state(system, z, free)
    dy = system.vector_field(jnp.zeros(()), y)
    r = [dy["fish"]["velocity"], dy["fish"]["omega"], dy["depressor"]["velocity"]]
    if system.pigtail_model == "elastic":
        r.append(dy["pigtail"]["velocity"].reshape(-1))
    return jnp.concatenate(r)


LINE_SEARCH_HALVINGS = 8  # the line search's trial steps: the limited Newton step times 1, 1/2, ..., 2^-8


@eqx.filter_jit
def _newton(system: TowfishSystem, z0: jax.Array, free: str, line_search: bool = False) -> tuple[jax.Array, jax.Array]:
    """60 Newton steps on ``_residual`` from ``z0``, each limited to 0.1 rad in the attitude and
    5 m in a position; with ``line_search`` each step is the trial of the limited step times
    1, 1/2, ..., 2^-``LINE_SEARCH_HALVINGS`` with the smallest residual norm (a globalised Newton:
    from a start near a slack pigtail segment, where the Jacobian is nearly singular, the full
    step can throw the iteration far from the trim)."""
    system = calm(eqx.tree_at(lambda s: s.controller.feedback, system, jnp.zeros(())))
    limits = jnp.concatenate([jnp.array([0.1, 0.1, 0.1]), jnp.full(z0.size - 3, 5.0)])
    trials = 0.5 ** jnp.arange(LINE_SEARCH_HALVINGS + 1.0)

    def step(z: jax.Array, _: Any) -> tuple[jax.Array, None]:
        r = _residual(z, system, free)
        J = jax.jacfwd(_residual)(z, system, free)
        dz = -jnp.linalg.solve(J + 1e-9 * jnp.eye(z0.size), r)
        scale = jnp.minimum(1.0, jnp.min(limits / (jnp.abs(dz) + 1e-300)))
        if not line_search:
            return z + scale * dz, None
        norms = jax.vmap(lambda a: jnp.sum(_residual(z + a * scale * dz, system, free) ** 2))(trials)
        norms = jnp.where(jnp.isfinite(norms), norms, jnp.inf)
        return z + trials[jnp.argmin(norms)] * scale * dz, None

    z, _ = jax.lax.scan(step, z0, None, length=60)
    return z, jnp.max(jnp.abs(_residual(z, system, free)))


GUESS_CHORD_ELEVATION_DEG = 20.0  # the pigtail's chord above the horizontal in the static solve's start
COARSE_ELEMENTS = 5  # the elastic pigtail's static solve starts from its trim on fewer elements, down to this


def _newton_rounds(system: TowfishSystem, z0: jax.Array, free: str, rounds: int = 5) -> tuple[jax.Array, jax.Array]:
    """Up to ``rounds`` rounds of ``_newton`` (60 step-limited steps each: the elastic pigtail's
    start may need more than one), stopping once the residual is below 1e-8; where they fail,
    the same rounds again from ``z0`` with the line search (15 elements at 1 m/s: the plain
    rounds end at a residual of 8e5 from the 7-element trim, and from a 14-element one; with the
    line search they converge)."""
    for line_search in (False, True):
        z, res = _newton(system, z0, free, line_search)
        for _ in range(rounds - 1):
            if float(res) < 1e-8:
                break
            z, res = _newton(system, z, free, line_search)
        if float(res) < 1e-8:
            break
    return z, res


def _guess(system: TowfishSystem) -> np.ndarray:
    """The static solve's start: the catenary 35 deg back from the vertical, the towfish behind
    and above the depressor on a chord ``GUESS_CHORD_ELEVATION_DEG`` up (the cable streaming
    behind the depressor under its normal drag, as the elastic pigtail's trim has it, 4-15 deg
    at 1-3 m/s) of the reference tension's length (the linear law; 0.8 l with the cable law).
    A steep start (60 deg, the drag-free spring's direction, used before issue 24's cable law)
    led the linear law of a 75 m pigtail to a trim with the spring in compression, the towfish
    0.33 m from the depressor; ``initial_state`` refuses such a trim."""
    l = float(system.tow.link_length)
    dep = l * np.array([-np.sin(np.radians(35.0)), 0.0, np.cos(np.radians(35.0))])
    tw = system.tow
    if system.pigtail_law == "cable":
        chord = 0.8 * float(tw.pigtail_length)
    else:
        chord = float(tw.rest_length) + 115.0 / float(tw.stiffness)  # the reference tension's chord
    up = np.radians(GUESS_CHORD_ELEVATION_DEG)
    fish = dep + chord * np.array([-np.cos(up), 0.0, -np.sin(up)])
    return np.concatenate([np.zeros(3), fish, dep])


def _refined_start(system: TowfishSystem, yc: Any, free: str) -> np.ndarray:
    """The static solve's unknowns for ``system``'s elastic pigtail from a trim ``yc`` on fewer
    elements: its attitude and ends, and its pigtail profile (depressor, nodes, the towfish's
    nose) interpolated along the arc to the line's nodes."""
    nose = yc["fish"]["position"] + body_to_inertial(yc["fish"]["euler"]) @ system.hull.tow_point
    poly = np.concatenate([np.asarray(yc["depressor"]["position"])[None], np.asarray(yc["pigtail"]["position"]),
                           np.asarray(nose)[None]])  # fmt: skip
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(poly, axis=0), axis=1))])
    n = system.pigtail_line.n_elements
    at = arc[-1] * np.arange(1, n) / n
    nodes = np.stack([np.interp(at, arc, poly[:, i]) for i in range(3)], axis=1)
    return np.concatenate([np.asarray(_unknowns(yc, free)), nodes.reshape(-1)])


def static_equilibrium(system: TowfishSystem, free: str = "attitude") -> tuple[Any, float]:
    """(steady state at t = 0 in calm water, largest residual acceleration) of the tow at its speed:
    ``free = "attitude"`` the passive trim (planes at the static commands, feedback off; the
    attitude solved for), ``"planes"`` the trimmed tow (level roll and pitch; the elevator and
    aileron solved for). Newton's method on the 9 steady-state equations (towfish forces and
    moments, depressor forces; with the elastic pigtail also its interior nodes' forces, 3 (N - 1)
    more) with the Jacobian by forward-mode autodiff. The elastic pigtail starts from the tow with
    a straight elastic spring (k = EA / l, rest length l) in its place, its nodes along that chord,
    and runs up to five rounds of 60 step-limited Newton steps."""
    if system.pigtail_model == "elastic" and system.pigtail_line.n_elements > COARSE_ELEMENTS:
        # coarse to fine: the trim with half the elements (down to COARSE_ELEMENTS), its profile
        # interpolated along the arc to the line's nodes (from the straight start Newton failed
        # at 1 m/s from 10 elements on, silently before the residual check of issue 24); where
        # that fails, from the COARSE_ELEMENTS trim directly (Newton's basin depends on the start:
        # at 2 m/s 7 and 14 elements have no converged trim from their chains, and 15 elements
        # converge from the 5- and 16-element trims, not from the 7-, 10- or 14-element ones)
        n = system.pigtail_line.n_elements
        for n_coarse in dict.fromkeys((max(COARSE_ELEMENTS, n // 2), COARSE_ELEMENTS)):  # 40 -> 20 -> 10 -> 5
            coarse = dataclasses.replace(system, pigtail_line=dataclasses.replace(system.pigtail_line,
                                                                                  n_elements=n_coarse))
            yc, res_c = static_equilibrium(coarse, free)
            if not res_c <= STATIC_TOLERANCE and n_coarse != COARSE_ELEMENTS:
                continue
            z, res = _newton_rounds(system, jnp.asarray(_refined_start(system, yc, free)), free)
            if float(res) < 1e-8:
                break
    elif system.pigtail_model == "elastic":
        line = system.pigtail_line
        L = float(line.unstretched_length)
        spring = (np.asarray(float(line.axial_stiffness) / L), np.asarray(0.0), np.asarray(L))
        straight = eqx.tree_at(lambda s: (s.tow.stiffness, s.tow.damping, s.tow.rest_length), system, spring)
        straight = dataclasses.replace(straight, pigtail_model="spring", pigtail_line=None)
        z, _ = _newton(straight, jnp.asarray(_guess(straight)), free)
        y = _state(straight, z, free)
        nose = y["fish"]["position"] + body_to_inertial(y["fish"]["euler"]) @ system.hull.tow_point
        dep = y["depressor"]["position"]
        n = line.n_elements
        nodes = dep + (jnp.arange(1, n) / n)[:, None] * (nose - dep)
        z, res = _newton_rounds(system, jnp.concatenate([z, nodes.reshape(-1)]), free)
    else:
        z, res = _newton(system, jnp.asarray(_guess(system)), free)
    return _state(system, z, free), float(res)


def _unknowns(y: Any, free: str) -> jax.Array:
    """The 9 unknowns of ``_state`` from a steady state ``y`` (its inverse on them)."""
    e = y["fish"]["euler"]
    head = e if free == "attitude" else jnp.stack([y["planes"][0] + y["planes"][1], y["planes"][0] - y["planes"][1],
                                                   e[2]]) / jnp.array([2.0, 2.0, 1.0])  # fmt: skip
    return jnp.concatenate([head, y["fish"]["position"], y["depressor"]["position"]])


STATIC_TOLERANCE = 1e-6  # m/s^2, rad/s^2: the static solve's largest residual (converged: 1e-13 to 1e-9)


def _no_trim_message(system: TowfishSystem, res: float) -> str:
    """Why a case has no static trim, for the error naming the pigtail's length."""
    text = (f"the tow has no static trim at this length: the static solve's largest residual acceleration is "
            f"{res:.3g}, above {STATIC_TOLERANCE:g}")  # fmt: skip
    if system.pigtail_model == "spring" and system.pigtail_law == "linear":
        text += (f" (the linear spring law, linearised at reference_tension_N, has rest length "
                 f"{float(system.tow.rest_length):.4g} m and stiffness {float(system.tow.stiffness):.4g} N/m here: "
                 f"beyond its range; pigtail.law = \"cable\" follows the cable's chord-tension relation)")  # fmt: skip
    return text + f", got {float(system.tow.pigtail_length)!r}"


def initial_state(system: TowfishSystem, start: str = "equilibrium") -> Any:
    """The case's start: with feedback, the trimmed tow with the PID integrators holding the trim
    commands; without, the passive equilibrium; ``start = "level"``: the passive equilibrium's
    positions with level roll and pitch (a transient, for the static-trim check)."""
    c = system.controller
    feedback = float(c.feedback) > 0
    y, res = static_equilibrium(system, "planes" if feedback and start == "equilibrium" else "attitude")
    if not res <= STATIC_TOLERANCE:
        raise ConfigError([("pigtail.length_m", _no_trim_message(system, res))])
    y = jax.tree.map(np.asarray, y)
    if start == "level":
        e = np.asarray(y["fish"]["euler"]).copy()
        e[:2] = 0.0
        y["fish"]["euler"] = e
        R = np.asarray(__import__("towjax.physics.rigid_body_6dof", fromlist=["x"]).body_to_inertial(e))
        y["fish"]["velocity"] = R.T @ np.array([float(system.tow.speed), 0.0, 0.0])
    # the integrators holding the planes (the trim) for the gains: the system's own rule, which the
    # tuner applies to each trial of the gains (TowfishSystem.consistent_initial_state)
    return jax.tree.map(np.asarray, system.consistent_initial_state(y))


def build_case(config: dict[str, Any], seed: int = 0) -> Case:
    """The case of a merged configuration (``check`` first; nothing is compiled before it passes)."""
    errors = check(config)
    if errors:
        raise ConfigError(errors)
    system = parameters(config, seed)
    y0 = initial_state(system, config["initial"]["start"])
    s = config["simulation"]
    solver, adaptive = s["solver"], bool(s["adaptive"])
    if s.get("integrator") == "implicit":  # the elastic pigtail's implicit step (issue 31; checked by the schema)
        from towjax.physics.towline_elastic import line_derivatives
        from towjax.systems.towfish_two_stage.model import IMPLICIT_DT

        dt, solver, adaptive = float(s.get("implicit_dt_s") or IMPLICIT_DT), "rk4", False
        system = dataclasses.replace(system, integrator="implicit")
        nose, nose_vel = system.nose(y0)
        dep, pig = y0["depressor"], y0["pigtail"]
        # generalised-alpha starts from the true acceleration of the pigtail's initial state
        a0 = line_derivatives(system.pigtail_line, pig["position"], pig["velocity"], dep["position"], dep["velocity"],
                              nose, nose_vel, 0.0).node_velocity_dot  # fmt: skip
        y0 = {**y0, "pigtail": {**pig, "acceleration": np.asarray(a0)}}
    else:
        dt = elastic_time_step(system, float(s["dt0_s"]))
    options = SimulationOptions(t_end=float(s["t_end_s"]), save_dt=float(s["save_dt_s"]), solver=solver,
                                adaptive=adaptive, dt0=dt, rtol=float(s["rtol"]),
                                atol=float(s["atol"]), max_steps=int(s["max_steps"]))  # fmt: skip
    return Case(system, y0, options, float(config["metrics"]["window_start_s"]), config)
