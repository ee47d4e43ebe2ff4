"""Numerical experiments behind the diagnosis of issue 26 (docs/yoon_kim_2012.md, "Why the turn is
tight and the barge slews"): measurements of the model as built, nothing here changes a default.
Every run carries the paper's Kijima barge (``barge.hull_model = "kijima"``, ``DIAGNOSIS_BARGE``)
unless its [barge] table names another: the model the diagnosis was made on, where the system's
default barge is the captive-test "captive_2Bs" since issue 26.

- ``free_tug_turn``: the tug alone (no line, no barge) in the manoeuvring plane (surge, sway, yaw:
  the same Kijima hull, propeller and rudders as the coupled model, ``model.tug_forces`` without
  the line and the waves) turning with a fixed rudder from straight running; its ITTC turning
  metrics (``metrics._turning``), steady speed, drift angle and r' = r L / U.
- ``rudder_budget``: the rudders' inflow speed, normal force and yaw moment at a rudder angle in
  straight running, against the line's steady pull and its moment at the tow point.
- ``yaw_moment_curve``: a hull's Kijima yaw moment N'(r') at zero drift, its linear and quadratic
  parts, against the cross-flow estimate N'_rr = -C_D / 32 of a box of constant draught.
- ``coupled``: one run of the coupled model with parameters replaced (``eqx.tree_at``) and its
  metrics, for the sensitivity tables.
- ``barge_yaw_moment``: the barge's yaw moment N'(r') of the model the system carries
  (``barge.hull_model``), at a drift angle, from ``model.barge_hull_forces``.
- ``roll_sources``: the tug's roll in the 45 deg port course change with one roll moment removed at
  a time (the rudder's, the hull's, the line's lever, the sway-roll added mass A_42): the first
  roll peak, the outward and inward extremes in the first 60 s and their times, the correlation of
  roll and rudder over the first 60 s and 300 s (the roll is linear in its moments and hardly
  feeds back on the plane motion, so the differences are each moment's share).
- ``barge_hull_models``: the 45 deg port course change (800 s) and the default straight run with
  ``barge.hull_model = "kijima"``, ``"crossflow"`` (UFC 4-159-03's C_D, and C_D = 1 beside it),
  ``"captive_2Bs"`` and ``"captive_2B"`` (seed 000's captive-test derivatives): barge overshoot,
  heading at the end, swing over the last 200 s, onset and steady distance, course-stability index.
- ``barge_linear_derivatives``: the barge's Y'v, Y'r, N'v, N'r of the model the system carries and
  its bare hull's course-stability index C.

``python benchmarks/studies/seed001_diagnosis.py`` (about 2 min on a 2-core CPU) prints every table of
the docs' section from these functions (the printing lives there: nothing below ``sweep/`` and the
CLI prints). Frames and units as ``model``: ship x forward, y starboard;
angles in the printout in degrees, rates in deg/s.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from towjax.physics.hull_kijima import KijimaHull, hull_forces
from towjax.physics.propeller import propeller_surge_force
from towjax.physics.rudder import rudder_forces, rudder_inflow

__all__ = ["barge_hull_models", "barge_linear_derivatives", "barge_yaw_moment", "coupled", "free_tug_turn",
           "roll_sources", "rudder_budget", "yaw_moment_curve"]  # fmt: skip


# the barge every diagnosis run carries unless a [barge] table says otherwise: the paper's Kijima
# formulae, the model the diagnosis measured (docs/yoon_kim_2012.md); the system's default is since
# issue 26 the captive-test 2Bs barge (``entry.DEFAULT_BARGE_HULL_MODEL``), one of the variants of
# ``barge_hull_models``. The Kijima-term sensitivities (``_zero_nonlinear_barge_yaw``, N'_r x 2)
# act on Kijima's derivatives, which a captive barge does not use.
DIAGNOSIS_BARGE: dict[str, Any] = {"hull_model": "kijima"}


def _case(**sections: dict[str, Any]) -> Any:
    """The ``Case`` of the defaults with the paper's Kijima barge (``DIAGNOSIS_BARGE``) and
    ``sections`` merged in (the registry's configuration)."""
    from towjax.core import registry

    conf = registry.get("yoon_kim_2012").configuration
    cfg = {k: dict(v) if isinstance(v, dict) else v for k, v in conf.defaults.items()}
    cfg["barge"] = {**cfg["barge"], **DIAGNOSIS_BARGE}
    for name, table in sections.items():
        cfg[name] = {**cfg.get(name, {}), **table}
    return conf.build_case(cfg, 0)


def free_tug_turn(
    system: Any, rudder_deg: float = 35.0, t_turn: float = 600.0, dt: float = 0.05, hull: KijimaHull | None = None
) -> dict[str, float]:
    """The free tug's turn to starboard with the rudder ordered to ``rudder_deg`` [deg] at t = 0
    from straight running at its free speed (found by running 300 s straight first), for
    ``t_turn`` [s], RK4 step ``dt`` [s]; ``hull`` replaces the tug's hull (None: the system's).
    Returns the steady speed U [m/s], rate r [deg/s], radius U / r [m], drift angle beta [deg]
    (atan(-v / u)), r' = r L / U, the advance, transfer, tactical diameter and steady turning
    diameter [m] (ITTC, ``metrics._turning``) and those over L."""
    from towjax.systems.yoon_kim_2012.metrics import _turning
    from towjax.systems.yoon_kim_2012.model import steering_rate

    tug, rho = system.tug, system.rho
    h = tug.hull if hull is None else hull
    prop = system.precomputed().propeller
    L = tug.hull.length
    Mx, My = tug.mass + tug.added_mass_surge, tug.mass + tug.added_mass_sway
    Iz = tug.inertia_z + tug.added_inertia_yaw

    def rhs(y: jax.Array, order: jax.Array) -> jax.Array:
        u, v, r, X, Y, psi, delta = (y[i] for i in range(7))
        XH, YH, NH = hull_forces(h, rho, u, v, r)
        XP = propeller_surge_force(prop, rho, u)
        XR, YR, NR = rudder_forces(system.rudder, prop, rho, L, u, v, r, delta)
        return jnp.stack(
            [
                (XH + XP + XR + My * v * r) / Mx,
                (YH + YR - Mx * u * r) / My,
                (NH + NR) / Iz,
                u * jnp.cos(psi) - v * jnp.sin(psi),
                u * jnp.sin(psi) + v * jnp.cos(psi),
                r,
                steering_rate(system.rudder, delta, order),
            ]
        )

    def run(y0: jax.Array, order: float, seconds: float) -> jax.Array:
        def step(y: jax.Array, _: None) -> tuple[jax.Array, jax.Array]:
            k1 = rhs(y, order)
            k2 = rhs(y + 0.5 * dt * k1, order)
            k3 = rhs(y + 0.5 * dt * k2, order)
            k4 = rhs(y + dt * k3, order)
            y = y + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
            return y, y

        _, ys = jax.lax.scan(step, y0, None, length=round(seconds / dt))
        return ys

    y0 = jnp.zeros(7).at[0].set(2.0)
    straight = jax.jit(lambda y: run(y, 0.0, 300.0))(y0)[-1]
    straight = straight.at[3:6].set(0.0)
    ys = np.asarray(jax.jit(lambda y: run(y, math.radians(rudder_deg), t_turn))(straight))
    ys = np.concatenate([np.asarray(straight)[None], ys])
    ts = dt * np.arange(ys.shape[0])
    every = round(0.5 / dt)
    ts, ys = ts[::every], ys[::every]
    u, v, r = ys[:, 0], ys[:, 1], ys[:, 2]
    res = _turning(
        jnp.asarray(ts), *(jnp.asarray(ys[:, i]) for i in (3, 4, 5, 2, 0, 1)), jnp.asarray(0.0), jnp.asarray(1.0)
    )
    tail = ts >= 0.8 * ts[-1]
    U = float(np.mean(np.hypot(u, v)[tail]))
    rate = float(np.mean(r[tail]))
    Lf = float(L)
    out = {
        "free_speed": float(straight[0]),
        "U": U,
        "rate_degps": math.degrees(rate),
        "radius": U / rate,
        "beta_deg": math.degrees(float(np.mean(np.arctan2(-v, u)[tail]))),
        "r_prime": rate * Lf / U,
        **{k: float(res[k]) for k in ("advance", "transfer", "tactical_diameter", "steady_diameter")},
    }
    for k in ("advance", "tactical_diameter", "steady_diameter"):
        out[k + "_over_L"] = out[k] / Lf
    return out


def rudder_budget(system: Any, rudder_deg: float = 35.0, line_pull: float | None = None) -> dict[str, float]:
    """The rudders at ``rudder_deg`` [deg] in straight running at 2.0 m/s (the tow's speed): inflow
    u_R [m/s] (propeller race, eq. (24) of ``physics.rudder``) and the hull's wake alone, the
    normal force of both rudders F_N [N], the yaw moment N_R [N m] and the sway force Y_R [N];
    against the line's pull ``line_pull`` [N] (None: the barge's resistance at 2 m/s, the steady
    pull) and its largest moment about the tug's origin, x_T T [N m] (the line athwartships)."""
    rho, L, U = system.rho, system.tug.hull.length, 2.0
    prop = system.precomputed().propeller
    rud = system.rudder
    delta = jnp.asarray(math.radians(rudder_deg))
    uR, _ = rudder_inflow(rud, prop, L, jnp.asarray(U), jnp.asarray(0.0), jnp.asarray(0.0), rho)
    XR, YR, NR = rudder_forces(rud, prop, rho, L, jnp.asarray(U), jnp.asarray(0.0), jnp.asarray(0.0), delta)
    FN = rud.count * 0.5 * rho * rud.area * uR * uR * rud.f_alpha * jnp.sin(delta)
    if line_pull is None:
        line_pull = -float(hull_forces(system.barge.hull, rho, U, 0.0, 0.0)[0])
    wake = float(rud.epsilon * U * (1.0 - prop.wake_fraction))
    return {
        "u_R_race": float(uR),
        "u_R_wake": wake,
        "F_N": float(FN),
        "Y_R": float(YR),
        "N_R": float(NR),
        "area_total": rud.count * float(rud.area),
        "area_over_Ld": rud.count * float(rud.area) / float(L * system.tug.hull.draft),
        "line_pull": line_pull,
        "line_moment": float(system.tug.tow_point_x) * line_pull,
    }


def yaw_moment_curve(hull: KijimaHull, r_primes: tuple[float, ...] = (0.1, 0.2, 0.3, 0.5, 0.8)) -> dict[str, Any]:
    """Kijima's N'_r, N'_rr and N'(r') = N'_r r' + N'_rr r' |r'| at zero drift for ``r_primes``, the
    r' at which N' changes sign (no yaw damping beyond it; inf if never), and the cross-flow
    N'_rr = -C_D / 32 of a box of constant draught (C_D 1.0: N = -(1/2) rho d C_D int x^3 |x| dx r |r|
    over the length, primed by (1/2) rho L^2 d U^2 with r' = r L / U)."""
    nr, nrr = float(hull.Nr), float(hull.Nrr)
    zero = -nr / nrr if nrr > 0 else math.inf
    return {
        "Nr": nr,
        "Nrr": nrr,
        "Nrr_crossflow_CD1": -1.0 / 32.0,
        "zero_damping_r_prime": zero,
        "N_of_r": {rp: nr * rp + nrr * rp * abs(rp) for rp in r_primes},
    }


def coupled(case: Any, change: Callable[[Any], Any] | None = None) -> tuple[Any, dict[str, float]]:
    """(trajectory, metrics as floats) of ``case`` with ``change(system) -> system`` applied."""
    from towjax.analysis.run import simulate_and_measure

    system = case.system if change is None else change(case.system)
    traj, m = simulate_and_measure(system, case.initial_state, 0.0, case.options)
    return traj, {k: float(v) for k, v in m.items()}


def barge_yaw_moment(system: Any, r_primes: tuple[float, ...] = (0.2, 0.5, 0.69, 1.0), beta_deg: float = 0.0,
                     speed: float = 2.0) -> dict[float, float]:  # fmt: skip
    """N' = N / ((1/2) rho L^2 d U^2) of ``system``'s barge hull (``model.barge_hull_forces``: Kijima's
    or the cross-flow model, as ``barge.hull_model`` built it) at r' = r L / U in ``r_primes``, the
    drift angle ``beta_deg`` [deg] (v = -U sin beta) and the speed ``speed`` U [m/s]. A damping
    moment has the sign opposite to r'."""
    from towjax.systems.yoon_kim_2012.model import barge_hull_forces

    b, rho = system.barge, float(system.rho)
    L, d = float(b.hull.length), float(b.hull.draft)
    beta = math.radians(beta_deg)
    u, v = speed * math.cos(beta), -speed * math.sin(beta)
    q = 0.5 * rho * L * L * d * speed * speed
    return {rp: float(barge_hull_forces(b, rho, u, v, rp * speed / L)[2]) / q for rp in r_primes}


def _zeroed(path: Callable[[Any], Any]) -> Callable[[Any], Any]:
    """``system -> system`` with the leaf at ``path`` set to 0."""
    return lambda s: eqx.tree_at(path, s, np.asarray(0.0))


ROLL_VARIANTS: tuple[tuple[str, Callable[[Any], Any] | None], ...] = (
    ("as built", None),
    ("sway-roll added mass off (A_42 = 0)", _zeroed(lambda t: t.tug.sway_roll_added_mass)),
    ("rudder's roll moment off (z_R = 0)", _zeroed(lambda t: t.tug.rudder_depth)),
    ("hull's roll moment off (z_H = 0)", _zeroed(lambda t: t.tug.hull_force_depth)),
    ("line at the waterline (z_T = 0)", _zeroed(lambda t: t.tug.tow_point_z)),
)


def roll_sources(t_end: float = 800.0, start: float = 300.0,
                 variants: tuple[tuple[str, Callable[[Any], Any] | None], ...] = ROLL_VARIANTS
                 ) -> dict[str, dict[str, float]]:  # fmt: skip
    """For each ``(name, change)`` of ``variants``: the 45 deg port course change (the defaults, the
    change at ``start`` [s], to ``t_end`` [s]) with ``change(system)`` applied. Returns per variant
    the first roll peak ``first_peak_deg`` (the metric ``roll_first_peak``: > 0 inward), the steady
    heel ``steady_deg`` (``roll_steady``), the largest inward (port) and outward (starboard) roll in
    the first 60 s ``inward_60_deg``, ``outward_60_deg`` (> 0 each) and their times after the start
    ``t_inward_60_s``, ``t_outward_60_s``, the largest outward roll after the start
    ``outward_max_deg``, the correlation of roll and rudder over the first 60 s and 300 s
    ``corr_60``, ``corr_300``, and the largest |rudder| ``rudder_max_deg``."""
    cc = _case(manoeuvre={"type": "course_change", "start_s": start, "direction": "port"},
               simulation={"t_end_s": t_end})  # fmt: skip
    out = {}
    for name, change in variants:
        traj, m = coupled(cc, change)
        ts = np.asarray(traj.ts)
        phi = np.degrees(np.asarray(traj.channels["phi1"]))
        dl = np.degrees(np.asarray(traj.channels["delta1"]))
        after = ts >= start
        w60 = after & (ts <= start + 60.0)
        w300 = after & (ts <= start + 300.0)
        i_in, i_out = np.argmin(np.where(w60, phi, np.inf)), np.argmax(np.where(w60, phi, -np.inf))
        out[name] = {
            "first_peak_deg": math.degrees(m["roll_first_peak"]),
            "steady_deg": math.degrees(m["roll_steady"]),
            "inward_60_deg": float(-phi[i_in]), "t_inward_60_s": float(ts[i_in] - start),
            "outward_60_deg": float(phi[i_out]), "t_outward_60_s": float(ts[i_out] - start),
            "outward_max_deg": float(phi[after].max()),
            "corr_60": float(np.corrcoef(phi[w60], dl[w60])[0, 1]),
            "corr_300": float(np.corrcoef(phi[w300], dl[w300])[0, 1]),
            "rudder_max_deg": float(np.abs(dl[after]).max()),
        }  # fmt: skip
    return out


BARGE_HULL_VARIANTS: tuple[tuple[str, dict[str, Any]], ...] = (
    ("kijima", {"hull_model": "kijima"}),
    ("crossflow (UFC C_D)", {"hull_model": "crossflow"}),
    ("crossflow, C_D = 1", {"hull_model": "crossflow", "crossflow_cd": 1.0}),
    ("captive_2Bs", {"hull_model": "captive_2Bs"}),
    ("captive_2B", {"hull_model": "captive_2B"}),
)


def barge_linear_derivatives(system: Any) -> dict[str, float]:
    """The barge's linear hull derivatives in the v-form (Y'v, Y'r, N'v, N'r; v' = v / U, r' = r L / U,
    primed by (1/2) rho L d U^2 and (1/2) rho L^2 d U^2) of the model ``system`` carries
    (``model.barge_hull_forces``, by forward-mode derivatives at straight running, 2 m/s), its m' =
    2 V / (L^2 d) and m'_x (the database's surge added mass, primed), and the course-stability index
    C = N'r / (Y'r - m' - m'_x) - N'v / Y'v of the bare hull (> 0 stable on course; Fitriadhy &
    Yasukawa 2011, Table 2's form, ``hull_mmg.Hull.course_stability_index``)."""
    from towjax.systems.yoon_kim_2012.model import barge_hull_forces

    b, rho, U = system.barge, float(system.rho), 2.0
    L, d = float(b.hull.length), float(b.hull.draft)
    jac = np.asarray(jax.jacfwd(lambda vr: jnp.stack(barge_hull_forces(b, rho, U, vr[0], vr[1])))(jnp.zeros(2)))
    q = 0.5 * rho * L * d * U
    Yv, Yr = jac[1, 0] / q, jac[1, 1] / (q * L)
    Nv, Nr = jac[2, 0] / (q * L), jac[2, 1] / (q * L * L)
    m_prime = float(b.mass) / (0.5 * rho * L * L * d)
    mx_prime = float(b.added_mass_surge) / (0.5 * rho * L * L * d)
    c = Nr / (Yr - m_prime - mx_prime) - Nv / Yv
    return {"Yv": float(Yv), "Yr": float(Yr), "Nv": float(Nv), "Nr": float(Nr), "m_prime": m_prime,
            "mx_prime": mx_prime, "C": float(c)}  # fmt: skip


def barge_hull_models(t_end: float = 800.0, start: float = 300.0, elements: int | None = None,
                      variants: tuple[tuple[str, dict[str, Any]], ...] = BARGE_HULL_VARIANTS
                      ) -> dict[str, dict[str, float]]:  # fmt: skip
    """For each ``(name, [barge] table)`` of ``variants``: the 45 deg port course change from
    ``start`` [s] to ``t_end`` [s] (Table 3's, the defaults' 11-element line unless ``elements``)
    and the default straight run (600 s). Returns per variant the barge's overshoot of the new
    course ``barge_overshoot_deg``, its heading at ``t_end`` ``barge_heading_end_deg`` (to port
    positive), its swing over the last 200 s ``barge_swing_deg`` (peak to peak), the tug's heading at
    ``t_end`` ``tug_heading_end_deg``, the barge's largest |r'| and drift after the start, the
    straight run's ``tension_onset_s`` and ``distance_steady_m``, the C_D used (nan: none) and the
    bare hull's course-stability index ``course_stability`` (``barge_linear_derivatives``)."""
    line = {} if elements is None else {"towline": {"elements": elements}}
    out = {}
    for name, barge in variants:
        cc = _case(manoeuvre={"type": "course_change", "start_s": start, "direction": "port"},
                   simulation={"t_end_s": t_end}, barge=barge, **line)  # fmt: skip
        traj, m = coupled(cc)
        ts = np.asarray(traj.ts)
        ch = {k: np.asarray(traj.channels[k]) for k in ("psi1", "psi2", "u2", "v2", "r2")}
        psi2 = -np.degrees(ch["psi2"])
        late = ts >= t_end - 200.0
        after = ts >= start
        U2 = np.maximum(np.hypot(ch["u2"], ch["v2"]), 1e-6)
        L2 = float(cc.system.barge.hull.length)
        _, ms = coupled(_case(barge=barge, **line))
        cf = cc.system.barge.crossflow
        out[name] = {
            "barge_overshoot_deg": math.degrees(m["barge_overshoot1"]),
            "barge_heading_end_deg": float(psi2[-1]),
            "barge_swing_deg": float(np.ptp(psi2[late])),
            "tug_heading_end_deg": float(-np.degrees(ch["psi1"][-1])),
            "barge_r_prime_max": float(np.abs(ch["r2"] * L2 / U2)[after].max()),
            "barge_drift_max_deg": float(np.degrees(np.abs(np.arctan2(-ch["v2"], ch["u2"]))[after]).max()),
            "tension_onset_s": ms["tension_onset_time"],
            "distance_steady_m": ms["distance_steady"],
            "cd": math.nan if cf is None else float(cf.cd),
            "course_stability": barge_linear_derivatives(cc.system)["C"],
        }
    return out


def _zero_nonlinear_barge_yaw(system: Any) -> Any:
    """``system`` with the barge's N'_bb, N'_rr, N'_bbr, N'_brr set to zero."""
    h = system.barge.hull
    return eqx.tree_at(
        lambda t: (t.barge.hull.Nbb, t.barge.hull.Nrr, t.barge.hull.Nbbr, t.barge.hull.Nbrr),
        system,
        tuple(np.zeros_like(np.asarray(h.Nr)) for _ in range(4)),
    )


def _set(path: Callable[[Any], Any], value: float) -> Callable[[Any], Any]:
    return lambda s: eqx.tree_at(path, s, np.asarray(value))


def _scale(path: Callable[[Any], Any], factor: float) -> Callable[[Any], Any]:
    return lambda s: eqx.tree_at(path, s, np.asarray(path(s)) * factor)
