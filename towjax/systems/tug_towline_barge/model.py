"""Tug + lumped-mass towline + towed barge of Fitriadhy & Yasukawa (2011), coupled.

Generalised coordinates (n = N + 5; shape (n,) each):

    q = [X1, Y1, psi1, theta_1, ..., theta_{N+1}, psi2]

(X1, Y1) the tug's CG [m], psi1, psi2 the headings [rad], theta_j the angles of the N + 1 rigid
towline segments to the X axis [rad] (eq. (1); theta_{N+2} = psi2, l_{N+2} = l_B). The barge's
CG follows from the chain: X2 = X_{N+1} - l_B cos(psi2), Y2 = Y_{N+1} - l_B sin(psi2).

Equations of motion. Simulations run ``accelerations``: the Newton-Euler form, O(N), each ship
on its MMG equations (6)-(8) with the line's force at its tow point (eqs. (9)-(11)), each node on
Newton's law with the segments' tensions as the constraint forces of the rigid chain, solved as
one tridiagonal system. Its reference, ``accelerations_lagrange`` (dense, O(N^3), tested equal),
is Lagrange's equations in q, the derivation the paper uses for eqs. (2)-(4) and (12)-(13),
written once for the whole system instead of being split by hand:

    M(q) q_ddot = J(q)^T F(w) + dT/dq - (d/dq (dT/dq_dot)) q_dot

with w = J(q) q_dot the "quasi-velocities" [u1, v1, r1, u2, v2, r2, U_C1..U_CN, V_C1..V_CN]
(ship-frame velocities of both ships, segment-frame velocities of the nodes), the kinetic energy
T = (1/2) sum_k D_k w_k^2 with D = [M_x1, M_y1, I_z1, M_x2, M_y2, I_z2, m_i, (1 + k_F) m_i],
M = J^T diag(D) J, and F the forces conjugate to w: MMG hull, propeller and rudder forces on the
tug (eqs. (14)-(24)), hull forces on the barge, line drag (eq. (5)). J, dT/dq and the velocity
terms come from ``jax`` autodiff; there the line tension is a constraint force that never appears
as an unknown (``accelerations`` returns it).

With anisotropic added mass, Lagrange's equations of a rigid body contain the Munk moment
-(M_y - M_x) u v; the MMG equations (6)-(8) do not (it is inside N'v), so the forces F include
the cancelling moment of ``hull_mmg.munk_correction``. The resulting ship equations are exactly
eqs. (6)-(8) with the towline force and moment of eqs. (9)-(11) (tested in tests/).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jax import Array

import towjax.systems.tug_towline_barge.model_elastic as model_elastic
import towjax.systems.tug_towline_barge.tables as tables
from towjax.core.system import System
from towjax.physics.bridle import (
    ChainBridle,
    chain_angle_inverse,
    chain_angle_map,
    chain_attachment,
    chain_leg_tensions,
)
from towjax.physics.controllers import autopilot_command, steering_rate
from towjax.physics.hull_crossflow import CrossflowDrag
from towjax.physics.hull_mmg import munk_correction
from towjax.physics.numerics import prefix_sum, sincos, sincos_stored, solve_symmetric_tridiagonal
from towjax.physics.propeller import (
    precompute_open_water,
    propeller_power,
)
from towjax.physics.towline_lumped_mass import (
    node_drag,
    node_inertias,
    node_mass,
    node_positions,
    segment_length,
)
from towjax.systems.tug_towline_barge.metrics import METRIC_UNITS, towing_metrics
from towjax.systems.tug_towline_barge.model_elastic import ElasticLink, ElasticTowState
from towjax.systems.tug_towline_barge.params import Autopilot, Hull, Propeller, Rudder, Towline
from towjax.systems.tug_towline_barge.ship_forces import barge_hydrodynamic_forces as barge_hydrodynamic_forces
from towjax.systems.tug_towline_barge.ship_forces import tug_hydrodynamic_forces as tug_hydrodynamic_forces


class TowState(eqx.Module):
    """State of the coupled system.

    ``q`` (N + 5,) generalised coordinates (see module docstring) [m, rad];
    ``q_dot`` (N + 5,) their rates [m/s, rad/s]; ``rudder_angle`` () the tug's delta1 [rad],
    positive to turn to starboard.
    """

    q: Array
    q_dot: Array
    rudder_angle: Array

    def tug_surge_speed(self) -> Array:
        """u1 [m/s] at the start (leading batch axes kept): every initial state of this system
        starts on course (psi1 = 0), where dX1/dt is u1; the elastic line's state answers the
        same call (``model_elastic.ElasticTowState``)."""
        return self.q_dot[..., 0]


class TowingOutputs:
    """What the rigid and the elastic line's systems save and measure alike: the channel and metric
    tables (``tables``), the divergence rule, the Table 5 metrics and their display columns, and
    the derived input columns, whichever line model runs (``TowingSystem.elastic``)."""

    channels = tables.CHANNELS
    metric_columns = tables.METRIC_COLUMNS
    derived_columns = tables.DERIVED_COLUMNS
    metric_units = METRIC_UNITS

    def precomputed(self) -> TowingOutputs:
        """The system with its propeller's open-water tables collapsed once for a run
        (``core.System.precomputed``, ``physics.propeller.precompute_open_water``)."""
        return eqx.tree_at(lambda s: s.propeller, self, precompute_open_water(self.propeller))

    def diverged(self, channels: Mapping[str, Array]) -> Array:
        """A speed u1, v1, u2 or v2 above ``tables.DIVERGENCE_SPEED`` (50 m/s) anywhere in the run,
        or a bridled line pulling from abaft the beam (|bridle_angle| > 90 deg: outside the chain
        bridle's model, ``physics.bridle``)."""
        out = speeds_diverged(channels)
        if out is None:
            return super().diverged(channels)  # type: ignore[misc]
        if "bridle_angle" in channels:
            out = out | (jnp.max(jnp.abs(channels["bridle_angle"]), axis=0) > 0.5 * jnp.pi)
        return out

    def metrics(self, ts: Array, channels: Mapping[str, Array], window_start: Array | float) -> dict[str, Array]:
        """The Table 5 metrics (``metrics.towing_metrics``), SI."""
        return towing_metrics(ts, dict(channels), window_start)

    def metric_table(self, raw: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
        """Display columns of ``tables.METRIC_CONVERSIONS`` (Y1/L1 and Y2/L2 per case)."""
        return metric_table(self.tug.length, self.barge.length, raw)  # type: ignore[attr-defined]

    def derived_inputs(self, y0: object | None) -> dict[str, np.ndarray]:
        """``tables.DERIVED_COLUMNS`` of a batch (numpy leaves with a leading case axis); ``y0``
        None (an analysis of the parameters alone) gives NaN initial speeds."""
        s: TowingSystem = self  # type: ignore[assignment]
        speed0 = np.full(np.shape(s.tow_point_tug), np.nan) if y0 is None else self._initial_speed(y0)
        return {
            "L1_m": np.asarray(s.tug.length, dtype=float),
            "L2_m": np.asarray(s.barge.length, dtype=float),
            "towline_length_m": np.asarray(s.towline.length, dtype=float),
            "tow_point_tug_m": np.asarray(s.tow_point_tug, dtype=float),
            "tow_point_barge_m": np.asarray(s.tow_point_barge, dtype=float),
            "tow_point_effective_m": np.asarray(self._effective_tow_point(), dtype=float),
            "pitch_factor_used": np.asarray(s.propeller.pitch_factor, dtype=float),
            "speed0_mps": speed0,
        }

    def _initial_speed(self, y0: object) -> np.ndarray:
        raise NotImplementedError

    def _effective_tow_point(self) -> Array:
        raise NotImplementedError


class TowingSystem(TowingOutputs, System):
    """Tug + towline + towed ship of Fitriadhy & Yasukawa (2011).

    ``tow_point_tug`` = l_T [m] (x1 of the tow point, negative aft of the tug's CG),
    ``tow_point_barge`` = l_B [m] (x2 of the tow point, positive forward of the barge's CG).
    ``bridle``: None (the line ends at the tow point) or a ``physics.bridle.ChainBridle`` whose
    bow points sit at x2 = l_B: the line then ends at the apex while both legs are taut (the
    effective tow point l_B + apex_dx, off the centreline by apex_y), and runs on through the taut
    leg to its bow point while the other is slack (the chain's last link longer by that leg).
    ``tug_crossflow``, ``barge_crossflow``: None (the hull forces of Table 2's polynomial,
    ``physics.hull_mmg``) or a ``physics.hull_crossflow.CrossflowDrag`` (Table 2's linear
    derivatives with the sections' cross-flow drag, valid at large drift; the linear analysis is
    the same for both). ``elastic``: None (the chain of rigid segments, this module) or a
    ``model_elastic.ElasticLink`` (the same ships on ``physics.towline_elastic``'s lumped-mass
    line, its state a ``model_elastic.ElasticTowState``; ``line_model`` builds it, no bridle).
    ``hydrodynamics=False`` leaves an ideal fluid: the added masses stay (with Kirchhoff's Munk
    moment, which the MMG derivatives otherwise carry), every hull, propeller, rudder and drag
    force is off. A static flag, used for the energy invariant.
    """

    rho: Array
    tug: Hull
    barge: Hull
    propeller: Propeller
    rudder: Rudder
    autopilot: Autopilot
    towline: Towline
    tow_point_tug: Array
    tow_point_barge: Array
    bridle: ChainBridle | None = None
    tug_crossflow: CrossflowDrag | None = None
    barge_crossflow: CrossflowDrag | None = None
    elastic: ElasticLink | None = None
    hydrodynamics: bool = eqx.field(static=True, default=True)

    @property
    def broadcasts(self) -> bool:  # type: ignore[override]
        """The chain's ``accelerations`` runs on (n, B) states (``analysis.fixed_step``); the
        elastic line's equations run one case at a time (vmapped)."""
        return self.elastic is None

    def vector_field(self, t: Array, y: TowState | ElasticTowState) -> TowState | ElasticTowState:
        """dy/dt of the coupled system: the chain's (``vector_field`` below) or, with ``elastic``,
        the elastic line's (``model_elastic.vector_field``); autonomous."""
        if self.elastic is not None:
            return model_elastic.vector_field(t, y, self)
        return vector_field(t, y, self)

    @property
    def fixed_step_method(self) -> Any:
        """None (the engine's RK4 of ``vector_field``) but for the elastic line with
        ``integrator = "implicit"``: ``model_elastic.implicit_step`` (issue 31)."""
        if self.elastic is None or self.elastic.integrator != "implicit":
            return None
        return lambda t, y, dt: model_elastic.implicit_step(self, t, y, dt)

    def outputs(self, t: Array, y: TowState | ElasticTowState) -> dict[str, Array]:
        """The channels of ``tables.CHANNELS`` (``outputs`` below, or ``model_elastic.outputs``)."""
        if self.elastic is not None:
            return model_elastic.outputs(self, y)
        return outputs(self, y)

    def _initial_speed(self, y0: TowState | ElasticTowState) -> np.ndarray:
        return np.asarray(y0.tug_surge_speed(), float)

    def _effective_tow_point(self) -> Array:
        return effective_tow_point_barge(self)

    def equilibrium(self) -> TowState:
        """Straight towing at ``straight_towing_speed``: line straight behind the tug, rudder amidships."""
        return initial_state(self, straight_towing_speed(self), 0.0)


def effective_tow_point_barge(system: TowingSystem) -> Array:
    """x2 [m] of the point the line pulls on in straight towing: l_B, or with a bridle its apex
    l_B + apex_dx (both legs taut: seed 000 section 6's effective tow point)."""
    if system.bridle is None:
        return system.tow_point_barge
    return system.tow_point_barge + system.bridle.apex_dx


def speeds_diverged(channels: Mapping[str, Array]) -> Array | None:
    """A speed u1, v1, u2 or v2 above ``tables.DIVERGENCE_SPEED`` anywhere in a run (bool per case),
    or None where the saved channels have none of them (custom outputs)."""
    keys = [k for k in ("u1", "v1", "u2", "v2") if k in channels]
    if not keys:
        return None
    speed = jnp.stack([jnp.max(jnp.abs(channels[k]), axis=0) for k in keys])
    return jnp.max(speed, axis=0) > tables.DIVERGENCE_SPEED


def metric_table(tug_length: Array, barge_length: Array, raw: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Display columns of ``tables.METRIC_CONVERSIONS`` of a batch of metrics (numpy), the lateral
    amplitudes over the tug's and the towed ship's lengths [m] (per case)."""
    lengths = {"L1": np.asarray(tug_length, dtype=float), "L2": np.asarray(barge_length, dtype=float)}
    out = {}
    for col, (_, key, factor, per) in tables.METRIC_CONVERSIONS.items():
        v = np.asarray(raw[key], dtype=float) * factor
        out[col] = v / lengths[per] if per is not None else v
    return out


def n_coordinates(system: TowingSystem) -> int:
    """Number of generalised coordinates, N + 5."""
    return system.towline.n_nodes + 5


def _split(system: TowingSystem, q: Array) -> tuple[Array, Array, Array, Array, Array]:
    N = system.towline.n_nodes
    return q[0], q[1], q[2], q[3 : 4 + N], q[4 + N]


def segment_angles(system: TowingSystem, q: Array, q_dot: Array | None = None) -> tuple[Array, Array | None, Array]:
    """(q, q_dot, slope) with the last coordinate the segment angle theta_{N+1} [rad] and its rate.

    Without a bridle q[N + 3] is theta_{N+1} itself (slope 1). With one it is psi2 + chi, the
    coordinate of ``physics.bridle.chain_angle_map`` (theta_{N+1} - psi2 = gamma(chi), equal to
    chi while both legs are taut), which keeps every massive point's velocity continuous where a
    leg goes slack or taut; theta_dot_{N+1} = r2 + slope (q_dot[N + 3] - r2). Broadcasts.
    """
    if system.bridle is None:
        return q, q_dot, jnp.ones(())
    N = system.towline.n_nodes
    q = jnp.asarray(q)
    psi2, last = q[4 + N], q[3 + N]
    chi = last - psi2  # not wrapped: beyond a leg's angle chi runs (l_s + l_i) / l_s times faster than gamma
    gamma, slope = chain_angle_map(system.bridle, segment_length(system.towline), chi)
    q_t = q.at[3 + N].set(last + (gamma - chi))
    if q_dot is None:
        return q_t, None, slope
    q_dot = jnp.asarray(q_dot)
    return q_t, q_dot.at[3 + N].set(q_dot[4 + N] + slope * (q_dot[3 + N] - q_dot[4 + N])), slope


def positions(system: TowingSystem, q: Array) -> dict[str, Array]:
    """Earth-frame positions [m]: tug CG, tow points, line nodes (N+1,), barge CG."""
    q = segment_angles(system, q)[0]
    X1, Y1, psi1, theta, psi2 = _split(system, q)
    X0 = X1 + system.tow_point_tug * jnp.cos(psi1)
    Y0 = Y1 + system.tow_point_tug * jnp.sin(psi1)
    Xn, Yn = node_positions(system.towline, X0, Y0, theta)
    N = system.towline.n_nodes
    if system.bridle is not None:  # the apex ends the line's last segment; the chain may run on through a leg
        c2, s2 = jnp.cos(psi2), jnp.sin(psi2)
        ct, st = jnp.cos(theta[N]), jnp.sin(theta[N])
        xp, yp, extra = _attachment(system, ct, st, c2, s2)
        X_end, Y_end = Xn[N] - extra * ct, Yn[N] - extra * st
        X2, Y2 = X_end - (xp * c2 - yp * s2), Y_end - (xp * s2 + yp * c2)
        return {"X1": X1, "Y1": Y1, "X0": X0, "Y0": Y0, "X_nodes": Xn, "Y_nodes": Yn, "X2": X2, "Y2": Y2,
                "X_apex": Xn[N], "Y_apex": Yn[N], "X_end": X_end, "Y_end": Y_end}  # fmt: skip
    X2 = Xn[N] - system.tow_point_barge * jnp.cos(psi2)
    Y2 = Yn[N] - system.tow_point_barge * jnp.sin(psi2)
    return {"X1": X1, "Y1": Y1, "X0": X0, "Y0": Y0, "X_nodes": Xn, "Y_nodes": Yn, "X2": X2, "Y2": Y2}


def _attachment(system: TowingSystem, ct: Array, st: Array, c2: Array, s2: Array) -> tuple[Array, Array, Array]:
    """(x_p, y_p, extra) of the bridle (``physics.bridle.chain_attachment``) from (cos, sin) of the
    last segment's angle theta_{N+1} and of psi2: gamma = theta_{N+1} - psi2."""
    cg, sg = ct * c2 + st * s2, st * c2 - ct * s2
    return chain_attachment(system.bridle, system.tow_point_barge, cg, sg)


def _velocities(system: TowingSystem, q_dot: Array, trig: tuple[tuple[Array, Array], ...]) -> tuple[Array, ...]:
    """(u1, v1, u2, v2, U_C (N,), V_C (N,)) [m/s] from the rates and ``trig`` = ((sin, cos) of
    theta (N + 1,), of psi1, of psi2): eq. (1) differentiated, in the ships' and segments' frames."""
    N = system.towline.n_nodes
    (st, ct), (s1, c1), (s2, c2) = trig
    Xd1, Yd1, r1, theta_dot, r2 = _split(system, q_dot)
    u1, v1 = Xd1 * c1 + Yd1 * s1, -Xd1 * s1 + Yd1 * c1
    lT, lB, ls = system.tow_point_tug, system.tow_point_barge, segment_length(system.towline)
    sum_s, sum_c = prefix_sum((st * theta_dot, ct * theta_dot))
    Xd = Xd1 - lT * s1 * r1 + ls * sum_s  # nodes 1..N+1
    Yd = Yd1 + lT * c1 * r1 - ls * sum_c
    ce, se = ct[:N], st[:N]  # node i's own segment
    U_C, V_C = Xd[:N] * ce + Yd[:N] * se, -Xd[:N] * se + Yd[:N] * ce
    if system.bridle is not None:  # the chain's end (the apex, or a bow point through a taut leg)
        xp, yp, extra = _attachment(system, ct[N], st[N], c2, s2)
        Xd_end, Yd_end = Xd[N] + extra * st[N] * theta_dot[N], Yd[N] - extra * ct[N] * theta_dot[N]
        Xd2, Yd2 = Xd_end + r2 * (xp * s2 + yp * c2), Yd_end - r2 * (xp * c2 - yp * s2)
        return u1, v1, Xd2 * c2 + Yd2 * s2, -Xd2 * s2 + Yd2 * c2, U_C, V_C
    Xd2, Yd2 = Xd[N] + lB * s2 * r2, Yd[N] - lB * c2 * r2
    return u1, v1, Xd2 * c2 + Yd2 * s2, -Xd2 * s2 + Yd2 * c2, U_C, V_C


def quasi_velocities(system: TowingSystem, q: Array, q_dot: Array) -> Array:
    """w = J(q) q_dot, shape (6 + 2N,): [u1, v1, r1, u2, v2, r2, U_C (N,), V_C (N,)] [m/s, rad/s].

    Ship-frame surge and sway velocities of each CG and yaw rates; axial and normal velocities of
    the towline nodes in their segments' frames. Linear in ``q_dot``.
    """
    q, q_dot, _ = segment_angles(system, q, q_dot)
    _, _, psi1, theta, psi2 = _split(system, q)
    u1, v1, u2, v2, U_C, V_C = _velocities(system, q_dot, (sincos(theta), sincos(psi1), sincos(psi2)))
    r1, r2 = q_dot[2], q_dot[-1]
    return jnp.concatenate([jnp.stack([u1, v1, r1, u2, v2, r2]), U_C, V_C])


def inertias(system: TowingSystem) -> Array:
    """D, shape (6 + 2N,): the diagonal inertia conjugate to ``quasi_velocities`` [kg, kg m^2]."""
    N = system.towline.n_nodes
    Mx1, My1, Iz1 = system.tug.virtual_masses(system.rho)
    Mx2, My2, Iz2 = system.barge.virtual_masses(system.rho)
    m_axial, m_normal = node_inertias(system.towline)
    ones = jnp.ones((N,))
    return jnp.concatenate([jnp.stack([Mx1, My1, Iz1, Mx2, My2, Iz2]), m_axial * ones, m_normal * ones])


def kinetic_energy(system: TowingSystem, q: Array, q_dot: Array) -> Array:
    """T = (1/2) sum D_k w_k^2 [J], ships with added masses, nodes with normal added mass."""
    w = quasi_velocities(system, q, q_dot)
    return 0.5 * jnp.sum(inertias(system) * w * w)


def generalised_forces_w(system: TowingSystem, w: Array, rudder_angle: Array) -> Array:
    """F conjugate to w, shape (6 + 2N,): MMG forces (+ Munk correction) and line drag."""
    N = system.towline.n_nodes
    if not system.hydrodynamics:
        return jnp.zeros_like(w)
    f1 = tug_hydrodynamic_forces(system, w, rudder_angle)
    f2 = barge_hydrodynamic_forces(system, w)
    f1 = f1.at[2].add(munk_correction(system.tug, system.rho, w[0], w[1]))
    f2 = f2.at[2].add(munk_correction(system.barge, system.rho, w[3], w[4]))
    F_C, R_C = node_drag(system.towline, system.rho, w[6 : 6 + N], w[6 + N :])
    return jnp.concatenate([f1, f2, F_C, R_C])


def accelerations_lagrange(system: TowingSystem, state: TowState) -> tuple[Array, Array, Array]:
    """(q_ddot, w, F): generalised accelerations from Lagrange's equations (module docstring).

    Dense: builds the (N+5) x (N+5) mass matrix by autodiff and solves it by Cholesky, O(N^3).
    The reference formulation; ``accelerations`` (O(N)) is the one the simulations use.
    """
    q, qd = state.q, state.q_dot
    D = inertias(system)

    def vel(qd_: Array) -> Array:
        return quasi_velocities(system, q, qd_)

    w = vel(qd)
    J = jax.jacfwd(vel)(qd)  # (6 + 2N, N + 5), exact since w is linear in q_dot
    M = J.T @ (D[:, None] * J)

    def momentum(q_: Array) -> Array:  # dT/dq_dot at fixed q_dot
        J_ = jax.jacfwd(lambda v: quasi_velocities(system, q_, v))(qd)
        return J_.T @ (D * (J_ @ qd))

    _, dp_dq_qd = jax.jvp(momentum, (q,), (qd,))
    dT_dq = jax.grad(kinetic_energy, argnums=1)(system, q, qd)
    F = generalised_forces_w(system, w, state.rudder_angle)
    rhs = J.T @ F + dT_dq - dp_dq_qd
    qdd = jax.scipy.linalg.cho_solve(jax.scipy.linalg.cho_factor(M), rhs)
    return qdd, w, F


def _ship_free_acceleration(
    masses: tuple[Array, Array, Array], forces: Array, u: Array, v: Array, r: Array, arm: Array,
    cos_psi: Array, sin_psi: Array,
) -> tuple[Array, Array]:  # fmt: skip
    """Earth-frame acceleration (a_X, a_Y) of the point ``arm`` [m] ahead of a ship's CG for zero
    line force: MMG eqs. (6)-(8) with the ship's own ``forces`` (X, Y, N) only."""
    Mx, My, Iz = masses
    ax = (forces[0] + My * v * r) / Mx - r * v - arm * r * r  # x-frame: u_dot - r v - arm r^2
    ay = (forces[1] - Mx * u * r) / My + r * u + arm * forces[2] / Iz  # v_dot + r u + arm r_dot
    return cos_psi * ax - sin_psi * ay, sin_psi * ax + cos_psi * ay


def _ship_free_acceleration_at(
    masses: tuple[Array, Array, Array], forces: Array, u: Array, v: Array, r: Array, px: Array, py: Array,
    cos_psi: Array, sin_psi: Array,
) -> tuple[Array, Array]:  # fmt: skip
    """``_ship_free_acceleration`` of the body point (px, py) [m] (py to starboard):
    a_p = a_G + r_dot k x p - r^2 p in the ship's frame, then earth axes."""
    Mx, My, Iz = masses
    rd = forces[2] / Iz
    ax = (forces[0] + My * v * r) / Mx - r * v - px * r * r - py * rd
    ay = (forces[1] - Mx * u * r) / My + r * u - py * r * r + px * rd
    return cos_psi * ax - sin_psi * ay, sin_psi * ax + cos_psi * ay


def accelerations(system: TowingSystem, state: TowState) -> tuple[Array, Array]:
    """(q_ddot, tensions): accelerations by the towline's constraint forces, O(N).

    Newton-Euler form of the same model: each ship obeys its MMG equations (6)-(8) with the line
    force at its tow point (eqs. (9)-(11)); node i obeys M_i a_i = T_i e_i - T_{i+1} e_{i+1} + F_i
    with M_i = m_i (I + k_F n_i n_i^T), e_j = (cos theta_j, sin theta_j) (pointing towards the
    tug), n_j its normal, F_i the drag of eq. (5). The rigid segments impose
    e_j . (a_{j-1} - a_j) = -l_s theta_dot_j^2 (j = 1..N+1; a_0, a_{N+1} the tow points), which
    is a symmetric tridiagonal system for the N + 1 tensions T_j [N] (positive = taut); the
    normal components then give theta_ddot_j = n_j . (a_{j-1} - a_j) / l_s.

    The added mass k_F m_i normal to segment i turns with the segment; the terms this brings into
    the paper's eq. (4) (the Munk-like k_F m_i U_C V_C and k_F m_i theta_dot terms) enter as the
    forces described in the code. The result equals the Lagrangian form (``accelerations_lagrange``)
    to rounding, with and without k_F (tested). Returns q_ddot (N + 5,) and T (N + 1,).

    Written for broadcasting: ``state.q`` may be (N + 5, B) with every parameter leaf (B,) (a
    batch with the case axis last, the layout of ``analysis.fixed_step``); then q_ddot is
    (N + 5, B) and T (N + 1, B). Each trigonometric function of an angle is evaluated once and
    every division by a per-case constant is a multiplication by its reciprocal.
    """
    line = system.towline
    N = line.n_nodes
    q, qd = state.q, state.q_dot
    if system.bridle is not None:
        q, qd, slope = segment_angles(system, q, qd)
    psi1, theta, psi2 = q[2], q[3 : 4 + N], q[4 + N]
    r1, theta_dot, r2 = qd[2], qd[3 : 4 + N], qd[4 + N]
    lT, lB = system.tow_point_tug, system.tow_point_barge
    ls = segment_length(line)
    inv_ls = 1.0 / ls
    m = node_mass(line)
    inv_m = 1.0 / m
    c = line.kF / (1.0 + line.kF)  # M_i^-1 = (I - c n n^T) / m

    # kinematics: e_j = (ct, st), n_j = (-st, ct); each sine and cosine is evaluated once and
    # stored (XLA would otherwise recompute them inside every fused loop that reads them)
    trig = sincos_stored(theta, psi1, psi2)
    (st, ct), (s1, c1), (s2, c2) = trig
    u1, v1, u2, v2, U_C, V_C = _velocities(system, qd, trig)
    ce, se = ct[:N], st[:N]  # node i's own segment

    if system.hydrodynamics:
        f1 = tug_hydrodynamic_forces(system, jnp.stack([u1, v1, r1]), state.rudder_angle)
        f2 = barge_hydrodynamic_forces(system, jnp.stack([u1, v1, r1, u2, v2, r2]))
        F_C, R_C = node_drag(line, system.rho, U_C, V_C)
    else:  # ideal fluid: only the added masses act, i.e. Kirchhoff's Munk moment, which the MMG
        # derivatives otherwise carry inside N'v (see hull_mmg.munk_correction)
        zero = jnp.zeros_like(u1)
        f1 = jnp.stack([zero, zero, -munk_correction(system.tug, system.rho, u1, v1)])
        f2 = jnp.stack([zero, zero, -munk_correction(system.barge, system.rho, u2, v2)])
        F_C = R_C = jnp.zeros_like(U_C)
    m1 = system.tug.virtual_masses(system.rho)
    m2 = system.barge.virtual_masses(system.rho)

    # node forces, earth frame (N,): drag F_C e + R_C n, plus the k_F terms. The added mass
    # whose direction turns with segment i: node i's momentum is M(theta_i) P_dot_i, so it feels
    # -dM/dt P_dot_i = m k_F theta_dot_i (V_C e + U_C n), and dT/dtheta_i = -m k_F U_C V_C acts on
    # theta_i alone: a force pair across segment i, +g_i n_i on node i and -g_i n_i on node i - 1
    # (the tug's tow point for i = 1), g_i = m k_F U_C V_C / l_s.
    mk = m * line.kF
    g = mk * U_C * V_C * inv_ls
    wt = mk * theta_dot[:N]
    Fx = F_C * ce - R_C * se + wt * (V_C * ce - U_C * se) - g * se
    Fy = F_C * se + R_C * ce + wt * (V_C * se + U_C * ce) + g * ce
    gx, gy = -g * se, g * ce
    Fx = Fx - jnp.concatenate([gx[1:], jnp.zeros_like(gx[:1])])
    Fy = Fy - jnp.concatenate([gy[1:], jnp.zeros_like(gy[:1])])
    g0x, g0y = -gx[0], -gy[0]  # on the tug, at its tow point, in its frame:
    g0_x1, g0_y1 = g0x * c1 + g0y * s1, -g0x * s1 + g0y * c1
    f1 = f1 + jnp.stack([g0_x1, g0_y1, lT * g0_y1])

    # tow points: a = A + T B (line force -T_1 e_1 on the tug, +T_{N+1} e_{N+1} on the barge)
    A0x, A0y = _ship_free_acceleration(m1, f1, u1, v1, r1, lT, c1, s1)
    if system.bridle is None:  # (the order of the operations kept from before the bridle: the same program)
        ABx, ABy = _ship_free_acceleration(m2, f2, u2, v2, r2, lB, c2, s2)
    e1x1, e1y1 = ct[0] * c1 + st[0] * s1, -ct[0] * s1 + st[0] * c1  # e_1 in the tug frame
    k1x, k1y = e1x1 / m1[0], e1y1 * (1.0 / m1[1] + lT * lT / m1[2])
    B0x, B0y = -(k1x * c1 - k1y * s1), -(k1x * s1 + k1y * c1)
    eNx2, eNy2 = ct[N] * c2 + st[N] * s2, -ct[N] * s2 + st[N] * c2  # e_{N+1} in the barge frame
    if system.bridle is None:
        k2x, k2y = eNx2 / m2[0], eNy2 * (1.0 / m2[1] + lB * lB / m2[2])
        last_length = ls
    else:  # the line ends at the body point (xp, yp); its last link is longer by ``extra``
        xp, yp, extra = chain_attachment(system.bridle, lB, eNx2, eNy2)
        ABx, ABy = _ship_free_acceleration_at(m2, f2, u2, v2, r2, xp, yp, c2, s2)
        arm = (xp * eNy2 - yp * eNx2) / m2[2]  # the yaw acceleration per unit tension
        k2x, k2y = eNx2 / m2[0] - yp * arm, eNy2 / m2[1] + xp * arm
        last_length = ls + extra
    BBx, BBy = k2x * c2 - k2y * s2, k2x * s2 + k2y * c2

    # tridiagonal system, row j = 1..N+1 (index k = j - 1)
    ee = ct[1:] * ce + st[1:] * se  # e_j . e_{j-1}, j = 2..N+1  (N,)
    ne = -se * ct[1:] + ce * st[1:]  # n_{j-1} . e_j
    off = ee * inv_m
    diag_tail = -(1.0 - c * ne * ne) * inv_m  # rows 2..N+1: node j-1's side
    diag_tail = diag_tail - jnp.concatenate([jnp.broadcast_to(inv_m, ne[1:].shape), (ct[N] * BBx + st[N] * BBy)[None]])
    diag = jnp.concatenate([(ct[0] * B0x + st[0] * B0y - inv_m)[None], diag_tail])
    nF = -se * Fx + ce * Fy
    MFx, MFy = (Fx + c * nF * se) * inv_m, (Fy - c * nF * ce) * inv_m  # M_i^-1 F_i
    const_prev = jnp.concatenate([(ct[0] * A0x + st[0] * A0y)[None], ct[1:] * MFx + st[1:] * MFy])
    const_next = jnp.concatenate([-(ce * Fx + se * Fy) * inv_m, -(ct[N] * ABx + st[N] * ABy)[None]])
    if system.bridle is None:
        rhs = -(ls * theta_dot * theta_dot + const_prev + const_next)
    else:
        lengths = jnp.concatenate([jnp.broadcast_to(ls, theta_dot[:N].shape), last_length[None]])
        rhs = -(lengths * theta_dot * theta_dot + const_prev + const_next)
    T = solve_symmetric_tridiagonal(off, diag, rhs)

    # accelerations of every point of the chain, then the angles
    fnx = T[:N] * ce - T[1:] * ct[1:] + Fx
    fny = T[:N] * se - T[1:] * st[1:] + Fy
    nf = -se * fnx + ce * fny
    anx = (fnx + c * nf * se) * inv_m
    any_ = (fny - c * nf * ce) * inv_m
    ax_all = jnp.concatenate([(A0x + T[0] * B0x)[None], anx, (ABx + T[N] * BBx)[None]])  # (N+2,)
    ay_all = jnp.concatenate([(A0y + T[0] * B0y)[None], any_, (ABy + T[N] * BBy)[None]])
    theta_ddot = (-st * (ax_all[:-1] - ax_all[1:]) + ct * (ay_all[:-1] - ay_all[1:])) * inv_ls
    if system.bridle is not None:
        theta_ddot = theta_ddot.at[N].multiply(ls / last_length)

    # ships: CG accelerations and yaw accelerations with the line force (-T_1 e_1 on the tug)
    fl_x1, fl_y1 = -T[0] * e1x1, -T[0] * e1y1
    r1_dot = (f1[2] + lT * fl_y1) / m1[2]
    ax1 = (f1[0] + m1[1] * v1 * r1 + fl_x1) / m1[0] - r1 * v1
    ay1 = (f1[1] - m1[0] * u1 * r1 + fl_y1) / m1[1] + r1 * u1
    if system.bridle is None:
        r2_dot = (f2[2] + lB * T[N] * eNy2) / m2[2]
    else:
        r2_dot = (f2[2] + T[N] * (xp * eNy2 - yp * eNx2)) / m2[2]
        theta_ddot = theta_ddot.at[N].set(r2_dot + (theta_ddot[N] - r2_dot) / slope)  # chi's (segment_angles)
    qdd = jnp.concatenate([
        jnp.stack([c1 * ax1 - s1 * ay1, s1 * ax1 + c1 * ay1, r1_dot]), theta_ddot, r2_dot[None],
    ])  # fmt: skip
    return qdd, T


def rudder_command(system: TowingSystem, state: TowState) -> Array:
    """Autopilot command delta_cmd [rad], eq. (25), from the tug heading and yaw rate."""
    return autopilot_command(system.autopilot, state.q[2], state.q_dot[2])


def vector_field(t: Array, state: TowState, system: TowingSystem) -> TowState:
    """diffrax vector field dy/dt = f(t, y, args) of the coupled system (args = system)."""
    del t
    qdd, _ = accelerations(system, state)
    delta_rate = steering_rate(system.rudder, state.rudder_angle, rudder_command(system, state))
    return TowState(q=state.q_dot, q_dot=qdd, rudder_angle=delta_rate)


def vector_field_lagrange(t: Array, state: TowState, system: TowingSystem) -> TowState:
    """``vector_field`` with the dense Lagrangian accelerations (reference; O(N^3))."""
    del t
    qdd, _, _ = accelerations_lagrange(system, state)
    delta_rate = steering_rate(system.rudder, state.rudder_angle, rudder_command(system, state))
    return TowState(q=state.q_dot, q_dot=qdd, rudder_angle=delta_rate)


def ship_frame_line_forces(system: TowingSystem, state: TowState) -> tuple[Array, Array]:
    """Towline force and moment on each ship in its own frame, from eqs. (6)-(8) solved for them.

    Uses the Lagrangian accelerations (``accelerations_lagrange``): the force is what the ship's
    MMG equations need to move as the Lagrangian chain moves it (a check of eqs. (9)-(11)).

    Returns (tug, barge), each shape (3,): (F_Tx [N], F_Ty [N], M_Tz [N m]). For the tug these
    are eqs. (9)-(11); M_Tz = l_T F_Ty holds by construction of the chain (tested).
    """
    qdd, w, F = accelerations_lagrange(system, state)
    _, w_dot = jax.jvp(lambda q_, v_: quasi_velocities(system, q_, v_), (state.q, state.q_dot), (state.q_dot, qdd))
    out = []
    for k, hull in ((0, system.tug), (3, system.barge)):
        Mx, My, Iz = hull.virtual_masses(system.rho)
        u, v, r = w[k], w[k + 1], w[k + 2]
        ud, vd, rd = w_dot[k], w_dot[k + 1], w_dot[k + 2]
        fx, fy = F[k], F[k + 1]
        fn = F[k + 2] - (munk_correction(hull, system.rho, u, v) if system.hydrodynamics else 0.0)
        out.append(jnp.stack([Mx * ud - My * v * r - fx, My * vd + Mx * u * r - fy, Iz * rd - fn]))
    return out[0], out[1]


def outputs(system: TowingSystem, state: TowState) -> dict[str, Array]:
    """Derived channels saved along a run (SI units, radians), one scalar each.

    X1, Y1, psi1, u1, v1, r1, delta1 (tug); X2, Y2, psi2, u2, v2, r2 (barge);
    tension_tug, tension_barge [N]: tension of the first and last segment (positive = taut; the
    rigid-segment model can also carry compression, which shows as a negative value);
    propeller_power [W]: power absorbed by both propellers (``physics.propeller.propeller_power``);
    leg_tension_port, leg_tension_starboard [N], bridle_leg_slack (1 while one leg is slack) and
    bridle_angle gamma [rad] (the last segment's angle to the towed ship's centreline) of the
    bridle (``physics.bridle.chain_leg_tensions``), all 0 without one.
    """
    pos = positions(system, state.q)
    w = quasi_velocities(system, state.q, state.q_dot)
    _, tension = accelerations(system, state)
    N = system.towline.n_nodes
    if system.bridle is None:
        leg_port = leg_starboard = slack = gamma = jnp.zeros_like(tension[-1])
    else:
        psi2, theta = state.q[-1], segment_angles(system, state.q)[0][3 + N]
        c2, s2, ct, st = jnp.cos(psi2), jnp.sin(psi2), jnp.cos(theta), jnp.sin(theta)
        cg, sg = ct * c2 + st * s2, st * c2 - ct * s2
        leg_port, leg_starboard = chain_leg_tensions(system.bridle, tension[-1], cg, sg)
        slack = jnp.where(_attachment(system, ct, st, c2, s2)[2] > 0.0, 1.0, 0.0)
        gamma = jnp.arctan2(sg, cg)
    return {
        "X1": pos["X1"], "Y1": pos["Y1"], "psi1": state.q[2],
        "u1": w[0], "v1": w[1], "r1": w[2], "delta1": state.rudder_angle,
        "X2": pos["X2"], "Y2": pos["Y2"], "psi2": state.q[-1],
        "u2": w[3], "v2": w[4], "r2": w[5],
        "tension_tug": tension[0],
        "tension_barge": tension[-1],
        "propeller_power": propeller_power(system.propeller, system.rho, w[0]),
        "leg_tension_port": leg_port, "leg_tension_starboard": leg_starboard, "bridle_leg_slack": slack,
        "bridle_angle": gamma,
    }  # fmt: skip


def straight_towing_surplus(system: TowingSystem, speed: Array) -> Array:
    """Net surge force [N] on the whole tow in steady straight towing at ``speed`` U [m/s]:
    X_P + X_H,tug + X_R(0) + X_H,barge + sum_i F_Ci, rudder amidships, line straight behind.

    Closed form in the node count: every node then moves along its own segment at U, so its
    axial drag is eq. (5) with U_C = U, V_C = 0 and the N nodes' drags sum to
    -(1/2) rho (diameter l) C_F |U| U (S_i = diameter l / N), the same as ``generalised_forces_w``
    summed over the nodes up to round-off. Nothing here depends on ``towline.n_nodes``, so the
    callers compile one program for every node count (``canonical_for_straight_towing``).
    """
    U = jnp.asarray(speed, dtype=float)
    zero = jnp.zeros_like(U)
    w = jnp.stack([U, zero, zero, U, zero, zero])
    line = system.towline
    line_drag = -0.5 * system.rho * line.diameter * line.length * line.CF * jnp.abs(U) * U
    return tug_hydrodynamic_forces(system, w, zero)[0] + barge_hydrodynamic_forces(system, w)[0] + line_drag


def canonical_for_straight_towing(system: TowingSystem) -> TowingSystem:
    """``system`` with the towline's node count (static) set to 1: straight-towing balances do
    not depend on it (``straight_towing_surplus``), and one compiled program then serves every
    node count."""
    return eqx.tree_at(lambda s: s.towline, system, dataclasses.replace(system.towline, n_nodes=1))


def straight_towing_speed(system: TowingSystem, iterations: int = 40) -> Array:
    """Speed U [m/s] of steady straight towing, rudder amidships, line straight behind the tug.

    Solves X_P(U) + X_H,tug(U) + X_H,barge(U) + sum F_C(U) = 0 (``straight_towing_surplus``) by
    Newton's method (fixed iteration count, differentiable); the propeller's thrust falls with U
    and the resistances rise, so the root is unique.
    """

    def newton(_: int, U: Array) -> Array:
        f, df = jax.value_and_grad(lambda u: straight_towing_surplus(system, u))(U)
        return jnp.clip(U - f / df, 0.05, 30.0)

    return jax.lax.fori_loop(0, iterations, newton, jnp.asarray(3.0, dtype=float))


def initial_state(
    system: TowingSystem,
    speed: Array | float,
    line_angle: Array | float = 0.0,
    psi1: Array | float = 0.0,
    psi2: Array | float = 0.0,
) -> TowState:
    """Tug CG at the origin, every segment at ``line_angle`` to X [rad], rigid-body translation.

    All bodies move with ``speed`` [m/s] along X (theta_dot = 0, r = 0), headings ``psi1``,
    ``psi2`` [rad], rudder amidships. With ``line_angle`` = 10 deg this is section 4.4's start.
    """
    n = n_coordinates(system)
    N = system.towline.n_nodes
    theta = jnp.full((N + 1,), jnp.asarray(line_angle, dtype=float))
    if system.bridle is not None:  # the last coordinate is psi2 + chi (segment_angles)
        psi2_ = jnp.asarray(psi2, dtype=float)
        gamma = theta[N] - psi2_
        chi = chain_angle_inverse(system.bridle, segment_length(system.towline), gamma)
        theta = theta.at[N].set(theta[N] + (chi - gamma))
    q = jnp.concatenate([jnp.zeros((2,)), jnp.reshape(jnp.asarray(psi1, dtype=float), (1,)), theta,
                         jnp.reshape(jnp.asarray(psi2, dtype=float), (1,))])  # fmt: skip
    q_dot = jnp.zeros((n,)).at[0].set(jnp.asarray(speed, dtype=float))
    return TowState(q=q, q_dot=q_dot, rudder_angle=jnp.zeros(()))
