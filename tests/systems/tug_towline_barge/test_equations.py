"""The Lagrangian equations of motion agree with the paper's Newton-Euler form.

towjax writes Lagrange's equations of the whole chain once (tug, N + 1 rigid segments, barge)
instead of the hand-split eqs. (2)-(4), (6)-(13) of Fitriadhy & Yasukawa (2011). These tests
check, at random states, that the accelerations it produces satisfy the paper's equations:
the tug obeys eqs. (6)-(8) with a towline force acting at the tow point along the first segment
and the moment of eq. (11), M_Tz = l_T F_Ty; the barge likewise at l_B; and every lumped mass
obeys Newton's law with the line drag of eq. (5) and tensions along its two segments that
match, one segment to the next, from the tug's end to the barge's.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from conftest import case

from towjax.physics.towline_lumped_mass import node_drag, node_mass, node_velocities
from towjax.systems import tug_towline_barge as ttb

N = 6


def random_state(system, seed):
    rng = np.random.default_rng(seed)
    n = ttb.n_coordinates(system)
    q = np.zeros(n)
    q[0:2] = rng.normal(0, 20, 2)
    q[2] = rng.normal(0, 0.3)
    q[3 : 4 + N] = 0.2 + np.cumsum(rng.normal(0, 0.15, N + 1))  # a bent line
    q[-1] = rng.normal(0, 0.5)
    qd = rng.normal(0, 0.3, n)
    qd[0] = 2.5 + rng.normal(0, 0.3)
    qd[2] *= 0.05
    qd[-1] *= 0.05
    return ttb.TowState(q=jnp.asarray(q), q_dot=jnp.asarray(qd), rudder_angle=jnp.asarray(rng.normal(0, 0.2)))


@pytest.fixture(scope="module", params=["2B", "2Bs"])
def system_kf0(request):
    return case(f"towline.nodes={N}", "towline.kF=0", f'barge.preset="{request.param}"').system


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_ship_equations_6_to_11(system_kf0, seed):
    s = system_kf0
    y = random_state(s, seed)
    f_tug, f_barge = ttb.ship_frame_line_forces(s, y)
    f_tug, f_barge = np.asarray(f_tug), np.asarray(f_barge)
    # eq. (11): the towline moment about the tug's CG is that of a force at (l_T, 0)
    assert f_tug[2] == pytest.approx(float(s.tow_point_tug) * f_tug[1], rel=1e-9, abs=1e-6)
    assert f_barge[2] == pytest.approx(float(s.tow_point_barge) * f_barge[1], rel=1e-9, abs=1e-6)
    # the force acts along the first segment (tug end) and the last segment (barge end)
    theta = np.asarray(y.q[3 : 4 + N])
    psi1, psi2 = float(y.q[2]), float(y.q[-1])
    for f, psi, th in ((f_tug, psi1, theta[0]), (f_barge, psi2, theta[-1])):
        fe = np.array([f[0] * np.cos(psi) - f[1] * np.sin(psi), f[0] * np.sin(psi) + f[1] * np.cos(psi)])
        e = np.array([np.cos(th), np.sin(th)])
        assert abs(fe[0] * e[1] - fe[1] * e[0]) < 1e-9 * np.linalg.norm(fe) + 1e-6


@pytest.mark.parametrize("seed", [0, 1])
def test_lumped_masses_obey_newton_with_matching_tensions(system_kf0, seed):
    s = system_kf0
    y = random_state(s, seed)
    qdd, _, _ = ttb.accelerations_lagrange(s, y)
    theta = y.q[3 : 4 + N]
    lT, psi1, r1 = s.tow_point_tug, y.q[2], y.q_dot[2]

    def node_vel(q, qd):
        Xd0 = qd[0] - lT * jnp.sin(q[2]) * qd[2]
        Yd0 = qd[1] + lT * jnp.cos(q[2]) * qd[2]
        return jnp.stack(node_velocities(s.towline, Xd0, Yd0, q[3 : 4 + N], qd[3 : 4 + N]))

    vel, acc = jax.jvp(node_vel, (y.q, y.q_dot), (y.q_dot, qdd))
    vel, acc, th = np.asarray(vel)[:, :N], np.asarray(acc)[:, :N], np.asarray(theta)
    c, sn = np.cos(th[:N]), np.sin(th[:N])
    U_C, V_C = vel[0] * c + vel[1] * sn, -vel[0] * sn + vel[1] * c
    F_C, R_C = (np.asarray(x) for x in node_drag(s.towline, s.rho, U_C, V_C))
    drag = np.stack([F_C * c - R_C * sn, F_C * sn + R_C * c])
    residual = float(node_mass(s.towline)) * acc - drag  # = T_i e_i - T_{i+1} e_{i+1}
    e = np.stack([np.cos(th), np.sin(th)])  # (2, N+1), e_j points from the barge towards the tug
    f_tug, f_barge = (np.asarray(f) for f in ttb.ship_frame_line_forces(s, y))
    # tension of segment 1 from the tug's equations: the line pulls the tug along -e_1
    fe = np.array(
        [f_tug[0] * np.cos(psi1) - f_tug[1] * np.sin(psi1), f_tug[0] * np.sin(psi1) + f_tug[1] * np.cos(psi1)]
    )
    T = -fe @ e[:, 0]
    scale = np.abs(T) + 1.0
    for i in range(N):
        rest = residual[:, i] - T * e[:, i]  # must be -T_{i+1} e_{i+1}
        T_next = -rest @ e[:, i + 1]
        assert np.linalg.norm(rest + T_next * e[:, i + 1]) < 1e-7 * scale
        T = T_next
    # ... and the last tension is what the barge's equations (2)-(3) feel
    psi2 = float(y.q[-1])
    fb = np.array(
        [
            f_barge[0] * np.cos(psi2) - f_barge[1] * np.sin(psi2),
            f_barge[0] * np.sin(psi2) + f_barge[1] * np.cos(psi2),
        ]
    )
    assert fb @ e[:, N] == pytest.approx(T, rel=1e-7, abs=1e-3)
    del r1


def test_munk_correction_is_needed_for_eq_11(monkeypatch):
    """Without the cancelling moment the tug's yaw equation would carry Kirchhoff's Munk term."""
    import towjax.systems.tug_towline_barge.model as mod

    s = case(f"towline.nodes={N}").system
    y = random_state(s, 3)
    monkeypatch.setattr(mod, "munk_correction", lambda hull, rho, u, v: 0.0 * u)
    f_tug, _ = ttb.ship_frame_line_forces(s, y)
    assert abs(float(f_tug[2]) - float(s.tow_point_tug) * float(f_tug[1])) > 1e3


def test_straight_towing_speed_is_an_equilibrium(default_case):
    s = default_case.system
    U = ttb.straight_towing_speed(s)
    y = ttb.initial_state(s, U, 0.0)
    qdd, _ = ttb.accelerations(s, y)
    assert np.max(np.abs(np.asarray(qdd))) < 1e-10
    # tension at the tow points = the barge's resistance at that speed (X'uu of Table 2) + line drag
    _, f_barge = ttb.ship_frame_line_forces(s, y)
    resistance = -float(s.barge.Xuu) * 0.5 * float(s.rho) * 60.96 * 2.74 * float(U) ** 2
    assert float(f_barge[0]) == pytest.approx(resistance, rel=1e-9)


@pytest.mark.parametrize("kF", [0.0, 1.0])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_tension_form_equals_lagrangian_form(kF, seed):
    """The O(N) constraint-force solver used by simulations gives the accelerations of the
    dense Lagrangian form (autodiff mass matrix, Cholesky) to rounding (1e-10 relative)."""
    s = case(f"towline.nodes={N}", f"towline.kF={kF}").system
    y = random_state(s, seed)
    a_lagrange, _, _ = ttb.accelerations_lagrange(s, y)
    a_tension, T = ttb.accelerations(s, y)
    scale = float(np.max(np.abs(np.asarray(a_lagrange))))
    assert float(np.max(np.abs(np.asarray(a_tension - a_lagrange)))) < 1e-10 * scale
    # with k_F = 0 the end tensions are the whole line force on each ship
    if kF == 0.0:
        f_tug, f_barge = ttb.ship_frame_line_forces(s, y)
        assert float(T[0]) == pytest.approx(float(np.hypot(f_tug[0], f_tug[1])), rel=1e-9)
        assert float(T[-1]) == pytest.approx(float(np.hypot(f_barge[0], f_barge[1])), rel=1e-9)
