"""Linear course stability (section 3 and 6 of Fitriadhy & Yasukawa 2011): towjax.systems.tug_towline_barge.linear.

Reference numbers are copied here from the paper's Table 2 (the tests never read ../shared):
2B: Y'v = -0.4027, N'v = -0.1160 (N'v/Y'v = 0.2881); 2Bs: Y'v = -0.4373, N'v = -0.0491
(N'v/Y'v = 0.1123); tug: Y'v = -0.3579, N'v = -0.0698 (N'v/Y'v = 0.1950), Y'delta = -0.05,
N'delta = 0.025. Section 6's statements about Figs. 11 and 12 are tested on 40 x 40 diagrams over
the default planes of ``stability.PLANES`` (l' 0.5..4, l'T -0.5..0.5, l'B 0..2); the statements
that do not hold there are marked xfail(strict=True) with the reason.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from conftest import case

from towjax.systems import tug_towline_barge as ttb
from towjax.systems.tug_towline_barge import linear as st

NV_OVER_YV = {"2B": 0.1160 / 0.4027, "2Bs": 0.0491 / 0.4373}  # 0.2881, 0.1123 (Table 2)
TUG_NV_OVER_YV = 0.0698 / 0.3579  # 0.1950 (Table 2)
LIGHT_LINE = st.LIGHT_LINE  # the paper's light line (towjax.systems.tug_towline_barge.linear)
N_GRID = 40

_autodiff_modes = eqx.filter_jit(st.autodiff_modes)
straight_towing_speed = jax.jit(ttb.straight_towing_speed)


@eqx.filter_jit
def _eq50_variants(s):
    U = ttb.straight_towing_speed(s)
    return {
        "instant": st.eq50_margin(s, U),
        "steering": st.eq50_margin(s, U, steering=True),
        "printed": st.eq50_margin(s, U, steering=True, printed=True),
    }


def eq50_margin(s, *, steering=False, printed=False):
    """(margin, eigenvalues) of ``st.eq50_margin``; the three variants in one compilation per N."""
    return _eq50_variants(s)["printed" if printed else "steering" if steering else "instant"]


def autodiff_modes(s, speed=None):
    """``st.autodiff_modes``, jitted, always called with the speed (one compilation per N)."""
    return _autodiff_modes(s, straight_towing_speed(s) if speed is None else jnp.asarray(speed, dtype=float))


def system(*overrides: str):
    return case(*overrides).system


def nearest(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """For each element of a, the distance to the nearest element of b."""
    return np.min(np.abs(a[:, None] - b[None, :]), axis=1)


# ---------------------------------------------------------------------------------------------
# 3.1 The towed ship alone
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("barge", ["2B", "2Bs"])
def test_D4_positive_exactly_when_tow_point_ahead_of_Nv_over_Yv(barge):
    hull = system(f"barge.preset={barge}").barge
    ratio = float(hull.Nv / hull.Yv)
    assert ratio == pytest.approx({"2B": 0.288, "2Bs": 0.112}[barge], abs=5e-4)  # the paper's rounded values
    assert ratio == pytest.approx(NV_OVER_YV[barge], rel=1e-12)
    lp, lB = np.meshgrid(np.linspace(0.2, 5.0, 50), np.linspace(-0.5, 2.0, 51))
    lB = lB[np.abs(lB - ratio) > 1e-9]  # nothing exactly on the boundary
    lp = lp.ravel()[: lB.size]
    D = st.towed_ship_coefficients(hull, lp, lB)
    np.testing.assert_array_equal(np.asarray(D["D4"]) > 0, lB > ratio)
    assert np.any(lB > ratio) and np.any(lB < ratio)


@pytest.mark.parametrize("barge", ["2B", "2Bs"])
def test_general_coefficients_reduce_to_39_40_42(barge):
    hull = system(f"barge.preset={barge}").barge
    lp, lB = (x.ravel() for x in np.meshgrid(np.linspace(0.3, 4.0, 12), np.linspace(-0.2, 1.5, 13)))
    D = st.towed_ship_coefficients(hull, lp, lB, 0.0)
    S = st.towed_ship_simplified(hull, lp, lB)
    for k in ("D2", "D3", "D4"):
        np.testing.assert_allclose(D[k], S[k], rtol=1e-13, atol=1e-15)
    p = st.towed_ship_primes(hull)
    np.testing.assert_allclose(D["D0"], lp * p["My"] * p["Iz"], rtol=1e-14)
    # the surge acceleration term is really kept: it changes D2, D3, D4 but not D0, D1
    Da = st.towed_ship_coefficients(hull, lp, lB, 0.05)
    np.testing.assert_allclose(Da["D0"], D["D0"], rtol=1e-14)
    np.testing.assert_allclose(Da["D1"], D["D1"], rtol=1e-14)
    for k in ("D2", "D3", "D4"):
        assert np.all(np.abs(np.asarray(Da[k]) - np.asarray(D[k])) > 1e-6)


@pytest.mark.parametrize("X0_ddot_prime", [0.0, 0.07, -0.04])
def test_quartic_is_the_determinant_of_equations_28_29(X0_ddot_prime):
    """D0..D4 are the coefficients of det P(lambda) of the 2 x 2 system (28)-(29)."""
    hull = system().barge
    C = np.asarray(st.towed_ship_matrix(hull, 1.7, 0.35, X0_ddot_prime))
    D = st.towed_ship_coefficients(hull, 1.7, 0.35, X0_ddot_prime)
    poly = [float(D[k]) for k in ("D0", "D1", "D2", "D3", "D4")]
    for lam in (0.3 + 0.2j, -1.1 + 0.0j, 0.05 - 2.0j, 2.5 + 0.7j):
        P = np.polynomial.polynomial.polyval(lam, C.transpose(2, 0, 1))
        assert np.linalg.det(P) == pytest.approx(np.polyval(poly, lam), rel=1e-12)
    D_ = poly
    assert float(D["D_hurwitz"]) == pytest.approx(D_[1] * D_[2] * D_[3] - D_[1] ** 2 * D_[4] - D_[0] * D_[3] ** 2)


@pytest.mark.parametrize("barge", ["2B", "2Bs"])
def test_sign_features_of_section_3_1(barge):
    """D0 > 0 always, D1 > 0 (Y'v, N'r < 0); the first term of (39) negative for 2B, positive for
    2Bs, with the sign of the course-stability index C (Table 2: -0.251 and 0.023)."""
    hull = system(f"barge.preset={barge}").barge
    lp, lB = (x.ravel() for x in np.meshgrid(np.linspace(0.1, 5.0, 20), np.linspace(-0.5, 2.0, 20)))
    D = st.towed_ship_coefficients(hull, lp, lB)
    assert np.all(np.asarray(D["D0"]) > 0) and np.all(np.asarray(D["D1"]) > 0)
    first = np.asarray(st.towed_ship_simplified(hull, lp, lB)["D2_first"]) / lp
    # by hand from Table 2 with m' = 3292.4 / (0.5 * 60.96^2 * 2.74) = 0.6467 (to 1e-4: rounding of m')
    expected = {"2B": -0.0634, "2Bs": 0.0054}[barge]
    np.testing.assert_allclose(first, expected, atol=1e-4)
    C = float(hull.course_stability_index())
    assert C == pytest.approx({"2B": -0.251, "2Bs": 0.023}[barge], abs=1e-3)
    assert np.sign(first[0]) == np.sign(C)


def _giant_tug(base, X0_ddot: float):
    """The tug's mass x 1e6 (its sway and yaw stop responding: the tow point moves straight), and
    a surge force surplus that accelerates the whole tow at X0_ddot [m/s^2] at the present speed."""
    U = float(straight_towing_speed(base))
    big = eqx.tree_at(lambda s: s.tug.volume, base, base.tug.volume * 1e6)
    Mx = float(big.tug.virtual_masses(big.rho)[0] + big.barge.virtual_masses(big.rho)[0])
    q1 = float(0.5 * big.rho * big.tug.length * big.tug.draft)
    return eqx.tree_at(lambda s: s.tug.Xuu, big, big.tug.Xuu + Mx * X0_ddot / (q1 * U * U)), U


@pytest.mark.slow  # one of the default run's slowest (issue 29's --durations pass); CI runs it
@pytest.mark.parametrize("X0_ddot", [0.0, 0.01])
def test_towed_alone_quartic_against_autodiff_of_the_nonlinear_model(X0_ddot):
    """Section 3.1's quartic, surge acceleration included, against jax.jacfwd of the nonlinear model
    with a tug so heavy that its tow point moves straight (light straight line, N = 2): the four
    roots times U / L2 are eigenvalues of the Jacobian. Tolerance 1e-3 relative: the tug is heavy,
    not rigid (observed <= 1e-4)."""
    s, U = _giant_tug(system("towline.nodes=2", *LIGHT_LINE), X0_ddot)
    L2 = float(s.barge.length)
    m = autodiff_modes(s, U)
    lam = np.asarray(m["eigenvalues"])
    n = ttb.n_coordinates(s)
    y0 = ttb.initial_state(s, U, 0.0)
    assert float(eqx.filter_jit(ttb.vector_field)(0.0, y0, s).q_dot[0]) == pytest.approx(X0_ddot, abs=1e-12)
    D = st.towed_ship_coefficients(s.barge, s.towline.length / L2, s.tow_point_barge / L2, X0_ddot * L2 / U**2)
    roots = np.roots([float(D[k]) for k in ("D0", "D1", "D2", "D3", "D4")]) * U / L2
    assert n == 7
    assert np.all(nearest(roots, lam) <= 1e-3 * np.abs(roots))


# ---------------------------------------------------------------------------------------------
# 3.2 Eq. (50)
# ---------------------------------------------------------------------------------------------


def test_eq50_is_equations_43_44_48_49_solved_for_the_accelerations():
    """A built independently: mass matrix M and stiffness K of (43), (44), (48), (49) as printed,
    rows [v1', r1', theta1'', r2'] = M^-1 K x; E's of ``eq50_coefficients`` to 1e-12."""
    s = system("tow_points.barge_over_L2=0.37", "towline.length_over_L2=1.6")
    p = st.linear_tow(s)
    U, l, lT, lB, XU = p.U, p.l, p.lT, p.lB, p.Xuu2 * p.U**2
    # columns: v1, r1, th1', r2, psi1, th1, psi2
    M = np.array(
        [[p.My1, 0, 0, 0], [0, p.Iz1, 0, 0], [p.My2, p.My2 * lT, -p.My2 * l, -p.My2 * lB], [0, 0, 0, p.Iz2]], float
    )
    K = np.array(
        [
            [p.Yv1, p.Yr1 - p.Mx1 * U - p.Ydelta1 * p.G2, 0, 0, -(p.Ydelta1 * p.G1 + XU), XU, 0],  # (48)
            [p.Nv1, p.Nr1 - p.Ndelta1 * p.G2, 0, 0, -(p.Ndelta1 * p.G1 + XU * lT), XU * lT, 0],  # (49)
            [p.Yv2, p.Yv2 * lT - p.My2 * U, -p.Yv2 * l, -(p.Yv2 * lB - p.Yr2 - U * (p.My2 - p.Mx2)),
             p.Yv2 * U, -XU, XU - p.Yv2 * U],  # (43)
            [p.Nv2, p.Nv2 * lT, -p.Nv2 * l, -(p.Nv2 * lB - p.Nr2), p.Nv2 * U, -XU * lB, XU * lB - p.Nv2 * U],  # (44)
        ],
        float,
    )  # fmt: skip
    A = np.asarray(st.eq50_matrix(s))
    np.testing.assert_allclose(A[:4], np.linalg.solve(M, K), rtol=1e-11, atol=1e-14)
    np.testing.assert_array_equal(A[4:], np.eye(7)[[1, 2, 3]])


def test_printed_coefficients_where_legible():
    """E9, E10, E11, E13, E14 in the printed (common-denominator) form equal the derived ones; the
    printed E12 and E15 do not (their signs contradict (43)-(44); see the autodiff test below)."""
    s = system("tow_points.barge_over_L2=0.37", "towline.length_over_L2=1.6")
    p = st.linear_tow(s)
    E = st.eq50_coefficients(p)
    U, l, lT, lB, XU = p.U, p.l, p.lT, p.lB, p.Xuu2 * p.U**2
    Iz1, Iz2, My1, My2, Mx1 = p.Iz1, p.Iz2, p.My1, p.My2, p.Mx1
    den4 = l * Iz1 * Iz2 * My1 * My2
    printed = {
        "E9": ((-lB * p.Nv2 * Iz1 + lT * p.Nv1 * Iz2) * My1 * My2 + Iz1 * Iz2 * (p.Yv1 * My2 - p.Yv2 * My1)) / den4,
        "E10": (My1 * My2 * lT * (-Iz1 * lB * p.Nv2 + Iz2 * (p.Nr1 - p.Ndelta1 * p.G2))
                + Iz1 * Iz2 * (My2 * (p.Yr1 - Mx1 * U - p.Ydelta1 * p.G2) - My1 * (p.Yv2 * lT - My2 * U))) / den4,
        "E11": (My2 * lB * p.Nv2 + Iz2 * p.Yv2) / (Iz2 * My2),
        "E13": (-Iz1 * My1 * My2 * lB * p.Nv2 * U + Iz2 * My1 * My2 * lT * (-p.Ndelta1 * p.G1 - XU * lT)
                - Iz1 * Iz2 * (My2 * (XU + p.Ydelta1 * p.G1) + My1 * p.Yv2 * U)) / den4,
        "E14": (My1 * My2 * XU * (Iz1 * lB**2 + Iz2 * lT**2) + Iz1 * Iz2 * XU * (My1 + My2)) / den4,
    }  # fmt: skip
    for k, v in printed.items():
        assert float(E[k]) == pytest.approx(float(v), rel=1e-12), k
    Ep = st.eq50_coefficients(p, printed=True)
    for k in ("E12", "E15"):
        assert abs(float(Ep[k]) - float(E[k])) > 0.1 * abs(float(E[k])), k


def test_rudder_derivatives_of_the_model():
    """jax.jacfwd of the rudder model against its closed form at straight running:
    dY_R/d delta = -(1 + aH) n_R (1/2) rho A_R u_R^2 f_alpha, N_R / Y_R = (x_R + aH x_H) / (1 + aH)."""
    from towjax.physics.rudder import rudder_inflow

    s = system()
    U = ttb.straight_towing_speed(s)
    d = st.rudder_linear_derivatives(s, U)
    r = s.rudder
    u_R, v_R = rudder_inflow(r, s.propeller, s.tug.length, U, 0.0, 0.0)
    assert float(v_R) == 0.0
    Yd = -(1 + r.aH) * r.count * 0.5 * s.rho * r.area * u_R**2 * r.f_alpha
    assert float(d["Ydelta"]) == pytest.approx(float(Yd), rel=1e-12)
    assert float(d["Ndelta"] / d["Ydelta"]) == pytest.approx(
        float((r.xR_prime + r.aH * r.xH_prime) * s.tug.length / (1 + r.aH)), rel=1e-12
    )  # noqa: E501
    # 5-10 x Table 2's Y'delta = -0.05, N'delta = 0.025 (why "model" is the default: module docstring)
    assert -0.6 < float(d["Ydelta_prime"]) < -0.15 and 0.07 < float(d["Ndelta_prime"]) < 0.3
    p = st.linear_tow(s, U, "table2")
    q1 = 0.5 * s.rho * s.tug.length * s.tug.draft * U**2
    assert float(p.Ydelta1 / q1) == pytest.approx(-0.05)
    assert float(p.Ndelta1 / (q1 * s.tug.length)) == pytest.approx(0.025)


def test_neutral_heading_mode_without_autopilot():
    """Without heading feedback a rotated straight tow is again one: eq. (50) has an exact zero
    eigenvalue, which the margin leaves out; with G1 > 0 there is none."""
    for engaged in ("false", "true"):
        s = system("barge.preset=2Bs", "tow_points.barge_over_L2=0.9", f"autopilot.engaged={engaged}")
        margin, lam = eq50_margin(s)
        lam = np.asarray(lam)
        smallest = np.min(np.abs(lam))
        if engaged == "false":
            assert smallest < 1e-12
            rest = np.delete(lam, np.argmin(np.abs(lam)))
            assert float(margin) == pytest.approx(np.max(rest.real), abs=1e-12)
            assert float(margin) < 0  # 2Bs at l'B = 0.9 is stable without autopilot
        else:
            assert smallest > 1e-4
            assert float(margin) == pytest.approx(np.max(lam.real), abs=1e-15)


# ---------------------------------------------------------------------------------------------
# Autodiff linearisation against eq. (50)
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("engaged", ["true", "false"])
def test_autodiff_eigenvalues_match_eq50_for_a_light_straight_line(engaged):
    """The paper's limit: a light line (1e-3 kg/m, no drag, no added mass; N = 2 nodes) about
    straight towing. Every eigenvalue of eq. (50) with the steering machine (8 x 8) is an
    eigenvalue of the Jacobian to 1e-6 relative (observed ~1e-9; the rest of the line's mass).
    The remaining ones are the surge mode and the line's 2 N fast modes (weight on its bending
    near 1); the printed E12, E15 give eigenvalues the nonlinear model does not have."""
    s = system("towline.nodes=2", *LIGHT_LINE, f"autopilot.engaged={engaged}")
    m = autodiff_modes(s)
    lam, w = np.asarray(m["eigenvalues"]), np.asarray(m["line_weight"])
    margin50, lam50 = eq50_margin(s, steering=True)
    lam50 = np.asarray(lam50)
    assert np.all(nearest(lam50, lam) <= 1e-6 * np.maximum(np.abs(lam50), 1e-3))
    assert float(m["margin"]) == pytest.approx(float(margin50), rel=1e-6)
    assert float(m["margin_ships"]) == pytest.approx(float(margin50), rel=1e-6)
    extra = lam[nearest(lam, lam50) > 1e-6]
    line = extra[np.abs(extra.imag) > 10.0]  # the line's modes: > 10 rad/s for this light line
    assert line.size == 4 and np.all(w[np.isin(lam, line)] > 0.99)
    surge = extra[np.abs(extra.imag) <= 10.0]
    assert surge.size == 1 and surge[0].real < 0 and abs(surge[0].imag) < 1e-12
    # surge mode = d(surplus surge force)/du / (Mx1 + Mx2) of the whole tow moving as one body
    U = float(m["speed"])
    Mx = float(s.tug.virtual_masses(s.rho)[0] + s.barge.virtual_masses(s.rho)[0])

    def surplus(u):
        w = jnp.zeros(10).at[jnp.array([0, 3, 6, 7])].set(u)  # u1, u2, the nodes' axial speeds
        F = ttb.generalised_forces_w(s, w, jnp.zeros(()))
        return F[0] + F[3] + F[6] + F[7]

    assert surge[0].real == pytest.approx(float(jax.grad(surplus)(U)) / Mx, rel=1e-6)
    # with the printed E12, E15 the eigenvalues are not the nonlinear model's
    _, lam_printed = eq50_margin(s, steering=True, printed=True)
    assert np.max(nearest(np.asarray(lam_printed), lam)) > 1e-2


def test_short_steering_lag_approaches_the_instantaneous_autopilot_of_eq50():
    """Eq. (50) assumes delta = -G1 psi1 - G2 r1 at once; with a steering time constant of 0.01 s
    the Jacobian's ship eigenvalues approach the 7 x 7 ones, to 2 % of |lambda| (an O(T_delta)
    effect; the 1 s lag of the model moves the tug's fast yaw pair much more, by about 85 % of
    |lambda| at today's 3.6 m/s: docs/stability.md's generated table)."""
    s = system("towline.nodes=2", *LIGHT_LINE)
    fast = eqx.tree_at(lambda t: t.rudder.time_constant, s, jnp.asarray(0.01, dtype=float))
    m = autodiff_modes(fast)
    _, lam7 = eq50_margin(fast)
    lam7 = np.asarray(lam7)
    assert np.all(nearest(lam7, np.asarray(m["eigenvalues"])) <= 0.02 * np.abs(lam7))
    _, lam7_1s = eq50_margin(s, steering=True)
    assert np.max(nearest(lam7, np.asarray(lam7_1s)) / np.abs(lam7)) > 0.05


@pytest.mark.slow  # one of the default run's slowest (issue 29's --durations pass); CI runs it
def test_line_modes_of_the_real_towline_are_identified():
    """N = 30 nodes, 225 kg/m, CD = 1, kF = 1 (section 4.4): 2 N eigenvalues are the line's own
    modes (bending weight > 0.9, lightly damped, none unstable), the other 9 are the surge mode, the
    ship modes of eq. (50) within 5 % of |lambda| (the 27 t line and its drag shift the tug's yaw
    modes most) and the steering machine."""
    s = system()
    m = autodiff_modes(s)
    lam, w = np.asarray(m["eigenvalues"]), np.asarray(m["line_weight"])
    N = s.towline.n_nodes
    line = lam[w > 0.9]
    ships = lam[w <= 0.9]
    assert line.size == 2 * N and ships.size == 9
    assert np.all(line.real < 0) and np.all(np.abs(line.imag) > 0.1)
    _, lam50 = eq50_margin(s, steering=True)
    lam50 = np.asarray(lam50)
    assert np.all(nearest(lam50, ships) <= 0.05 * np.abs(lam50))
    assert float(m["margin_ships"]) == pytest.approx(np.max(ships.real))
    assert float(m["margin_ships"]) == pytest.approx(float(m["margin"]), abs=1e-12)  # the line modes are stable


# ---------------------------------------------------------------------------------------------
# Linear meets nonlinear
# ---------------------------------------------------------------------------------------------


# the barge's hull models: the large-drift one (issue 28) has Table 2's linear derivatives, so
# the same linear rate must hold for it (its check behind the slow marker: one more compilation)
HULL_MODELS = ["mmg", pytest.param("crossflow", marks=pytest.mark.slow)]


# behind slow (50 s, an 1,800 s run compiled): the default run keeps the eigenvalue checks
@pytest.mark.slow
@pytest.mark.parametrize("hull_model", HULL_MODELS)
@pytest.mark.parametrize("lB_prime", [1.2, 1.8])
def test_small_perturbation_grows_or_decays_at_the_linear_rate(lB_prime, hull_model):
    """2B with autopilot, l' = 2: l'B = 1.2 is unstable (margin +0.0071 1/s), 1.8 stable (-0.0040
    1/s), on either side of the boundary. A 1e-4 rad perturbation of straight towing in the
    nonlinear simulation (light line, N = 2) over 600 s: the log of the psi2 envelope rises at the
    margin of eq. (50) (with the steering machine) to 1e-4 1/s (2.5 % of the smaller margin;
    observed ~1e-5, docs/stability.md's generated table: peak sampling and the amplitude's
    nonlinear terms), with Table 2's polynomial and with the large-drift hull model alike."""
    s = system("towline.nodes=2", "towline.mass_per_length=1.0", "towline.kF=0", "towline.CD=0",
               "towline.CF=0", f"tow_points.barge_over_L2={lB_prime}", f'barge.hull_model="{hull_model}"')  # fmt: skip
    margin, _ = eq50_margin(s, steering=True)
    margin = float(margin)
    assert (margin > 0) == (lB_prime < 1.5) and abs(margin) > 2e-3
    run = st.nonlinear_growth_rate(s)
    assert run["status"] == 0
    assert run["peaks"] >= 6
    assert run["rate"] == pytest.approx(margin, abs=1e-4)
    assert run["max_abs_psi2"] < 0.01  # stayed small: a linear test


@pytest.mark.slow
@pytest.mark.parametrize("lB_prime", [1.2, 1.8])
def test_small_perturbation_with_the_real_towline_decays_at_the_jacobian_rate(lB_prime):
    """As above with the section 4.4 line (N = 30, 225 kg/m, CD = 1, kF = 1): the rate matches the
    ship-mode margin of that line's Jacobian to 1e-4 1/s (observed ~5e-6), not eq. (50)'s
    (at l'B = 1.8 the heavy line halves the decay rate)."""
    s = system(f"tow_points.barge_over_L2={lB_prime}")
    margin = float(autodiff_modes(s)["margin_ships"])
    run = st.nonlinear_growth_rate(s)
    assert run["status"] == 0
    assert run["peaks"] >= 6
    assert run["rate"] == pytest.approx(margin, abs=1e-4)


# ---------------------------------------------------------------------------------------------
# stability_metrics: vmap, and the diagrams of Figs. 11 and 12 (section 6)
# ---------------------------------------------------------------------------------------------


@pytest.mark.slow  # 31 s; the batched-equals-single property stays in the sweep tests' default run
def test_stability_metrics_vmap_equals_loop():
    """The vmapped batch of a 40 x 40 plane (as the diagrams) equals the case-by-case functions."""
    batch, co = st.plane_grid(system(), "lprime-lB", N_GRID)
    out = st.stability_batch(batch)
    assert set(out) >= {"speed", "margin_eq50", "stable_eq50", "D0", "D4", "D_hurwitz", "stable_towed_alone"}
    assert set(out) <= set(st.METRIC_UNITS)
    for i in (0, 777, N_GRID * N_GRID - 1):
        one = jax.tree.map(lambda x, i=i: x[i], batch)
        L2 = one.barge.length
        expected = {
            "speed": straight_towing_speed(one),
            "margin_eq50": eq50_margin(one)[0],
            "margin_eq50_steering": eq50_margin(one, steering=True)[0],
            **st.towed_ship_coefficients(one.barge, one.towline.length / L2, one.tow_point_barge / L2),
        }
        for k, v in expected.items():
            np.testing.assert_allclose(np.asarray(out[k])[i], np.asarray(v), rtol=1e-10, atol=1e-14, err_msg=k)
        assert bool(out["stable_eq50"][i]) == bool(expected["margin_eq50"] < 0)
    assert float(batch.towline.length[777]) == pytest.approx(co["towline_length_over_L2"][777] * 60.96)


@pytest.fixture(scope="module")
def diagrams():
    """Margins of eq. (50) on 40 x 40 grids: (rudder derivatives, plane, barge, autopilot) ->
    (margin (ny, nx) [1/s], x (nx,), y (ny,))."""
    out = {}
    for rd in ("model", "table2"):
        for plane in ("lprime-lB", "lT-lB"):
            for barge in ("2B", "2Bs"):
                for ap in (False, True):
                    s = system(f"barge.preset={barge}", f"autopilot.engaged={str(ap).lower()}")
                    batch, co = st.plane_grid(s, plane, N_GRID)
                    m = np.asarray(st.stability_batch(batch, rudder_derivatives=rd)["margin_eq50"])
                    out[rd, plane, barge, ap] = (m.reshape(N_GRID, N_GRID), co["x"], co["y"])
    return out


RD = pytest.mark.parametrize("rd", ["model", "table2"])


@RD
def test_fig11a_2B_without_autopilot_not_recovered_by_l_and_lB(diagrams, rd):
    """2B without autopilot: no tow point on the hull (l'B <= 0.5) is stable at any l', and raising
    l' never makes an unstable case stable (the boundary in l'B rises with l')."""
    m, x, y = diagrams[rd, "lprime-lB", "2B", False]
    S = m < 0
    assert not S[y <= 0.5].any()
    assert np.all(S[:, 1:] <= S[:, :-1])


FIG11C = pytest.mark.xfail(
    strict=True,
    reason="section 6 / Fig. 11c does not hold in eq. (50): for 2B the autopilot (G1 = 5, G2 = 10 s) barely moves "
    "the stability boundary (l'B ~ 1.2..1.8, beyond the bow), so raising l' and l'B does not remove the unstable "
    "region on the hull, and at large l'B 2B is stable without autopilot too (docs/stability.md)",
)


@RD
@FIG11C
def test_fig11c_autopilot_removes_2B_instability_on_the_hull(diagrams, rd):
    m, x, y = diagrams[rd, "lprime-lB", "2B", True]
    assert (m[y <= 0.5] < 0).any()


@RD
@FIG11C
def test_fig11a_vs_11c_large_l_and_lB_stable_only_with_autopilot(diagrams, rd):
    off, *_ = diagrams[rd, "lprime-lB", "2B", False]
    on, *_ = diagrams[rd, "lprime-lB", "2B", True]
    assert on[-1, -1] < 0 and off[-1, -1] >= 0


@RD
def test_autopilot_enlarges_2B_stable_region_somewhat(diagrams, rd):
    for plane in ("lprime-lB", "lT-lB"):
        off, *_ = diagrams[rd, plane, "2B", False]
        on, *_ = diagrams[rd, plane, "2B", True]
        assert np.mean(on < 0) > np.mean(off < 0)


@RD
@pytest.mark.parametrize("plane", ["lprime-lB", "lT-lB"])
@pytest.mark.parametrize("ap", [False, True])
def test_2Bs_stable_over_more_of_the_plane_than_2B(diagrams, rd, plane, ap):
    m2B, *_ = diagrams[rd, plane, "2B", ap]
    m2Bs, *_ = diagrams[rd, plane, "2Bs", ap]
    assert np.mean(m2Bs < 0) > np.mean(m2B < 0) + 0.25


@RD
def test_fig11b_2Bs_more_stable_with_longer_line_and_forward_tow_point(diagrams, rd):
    """2Bs without autopilot: raising l'B or l' never destabilises; short line with the tow point
    at the CG unstable, long line with the tow point far forward stable."""
    m, x, y = diagrams[rd, "lprime-lB", "2Bs", False]
    S = m < 0
    assert np.all(S[1:] >= S[:-1]) and np.all(S[:, 1:] >= S[:, :-1])
    assert not S[0, 0] and S[-1, -1]


@pytest.mark.parametrize(
    "rd",
    # with Table 2's Y'delta, N'delta this failed at the first propulsion reading's 2.7 m/s (77.8 %
    # -> 77.7 % on 40 x 40); at the tow_7kn reading's 3.6 m/s it holds with both (issue 15)
    ["model", "table2"],
)
def test_fig11d_autopilot_enlarges_2Bs_stable_region(diagrams, rd):
    off, *_ = diagrams[rd, "lprime-lB", "2Bs", False]
    on, *_ = diagrams[rd, "lprime-lB", "2Bs", True]
    assert np.mean(on < 0) > np.mean(off < 0)


@RD
@pytest.mark.parametrize("barge", ["2B", "2Bs"])
def test_fig12a_shifting_lT_does_not_remove_instability_without_autopilot(diagrams, rd, barge):
    """Without autopilot every l'T has unstable tow points l'B (for 2B: every l'B on the hull)."""
    m, x, y = diagrams[rd, "lT-lB", barge, False]
    assert np.all((m >= 0).any(axis=0))
    if barge == "2B":
        assert np.all(m[y <= 0.5] >= 0)


@RD
@pytest.mark.parametrize("barge", ["2B", "2Bs"])
def test_fig12b_lT_aft_stabilised_by_raising_lB(diagrams, rd, barge):
    """l'T from -0.5 to 0: unstable at l'B = 0, stable once l'B is large enough, and stable for
    every larger l'B of the plane."""
    m, x, y = diagrams[rd, "lT-lB", barge, False]
    for j in np.where(x <= 0)[0]:
        col = m[:, j] < 0
        assert not col[0] and col[-1]
        first = np.argmax(col)
        assert col[first:].all()


@RD
@pytest.mark.parametrize("barge", ["2B", "2Bs"])
def test_fig12b_lT_ahead_of_tug_neutral_point_not_stabilised_on_the_hull(diagrams, rd, barge):
    """l'T > N'v1 / Y'v1 (0.195, the tug's hull): no l'B on the hull stabilises the tow without
    autopilot; l'T aft of the tug's CG does better."""
    m, x, y = diagrams[rd, "lT-lB", barge, False]
    assert np.all(m[np.ix_(y <= 0.5, x > TUG_NV_OVER_YV + 0.01)] >= 0)
    S = m < 0
    assert S[:, x < 0].mean() > S[:, x > TUG_NV_OVER_YV].mean()


@RD
@pytest.mark.xfail(
    strict=True,
    reason="section 6 says the whole of 0 < l'T <= 0.5 cannot be stabilised by l'B; in eq. (50) (2Bs, no autopilot) "
    "small positive l'T (up to ~0.15) is stabilised on the hull, and the unstable band starts near "
    "l'T = N'v1/Y'v1 = 0.195",
)
def test_fig12b_every_positive_lT_not_stabilised_on_the_hull(diagrams, rd):
    m, x, y = diagrams[rd, "lT-lB", "2Bs", False]
    assert np.all(m[np.ix_(y <= 0.5, x > 0)] >= 0)


@RD
@pytest.mark.parametrize("barge", ["2B", "2Bs"])
def test_fig12cd_autopilot_reduces_the_unstable_area(diagrams, rd, barge):
    off, *_ = diagrams[rd, "lT-lB", barge, False]
    on, *_ = diagrams[rd, "lT-lB", barge, True]
    assert np.mean(on >= 0) < np.mean(off >= 0) - 0.05


@RD
def test_fig12d_2Bs_with_autopilot_stable_ahead_of_tug_neutral_point_unlike_2B(diagrams, rd):
    """With autopilot, 2Bs is stable for l'T > N'v1/Y'v1 wherever its own D4 > 0 on the hull
    (N'v2/Y'v2 < l'B <= 0.5); 2B is not stable there."""
    m2Bs, x, y = diagrams[rd, "lT-lB", "2Bs", True]
    m2B, *_ = diagrams[rd, "lT-lB", "2B", True]
    region = np.ix_((y > NV_OVER_YV["2Bs"]) & (y <= 0.5), x > TUG_NV_OVER_YV)
    assert np.all(m2Bs[region] < 0)
    assert np.all(m2B[region] >= 0)


# ---------------------------------------------------------------------------------------------
# CLI and figure
# ---------------------------------------------------------------------------------------------


@pytest.mark.slow  # one of the default run's slowest (issue 29's --durations pass); CI runs it
def test_cli_stability_writes_parquet_and_png(tmp_path, capsys):
    import json

    import pyarrow.parquet as pq

    from towjax.cli import main

    out, png = tmp_path / "s.parquet", tmp_path / "s.png"
    args = ["--barge", "2Bs", "--plane", "lT-lB", "--n", str(N_GRID), "-o", str(out), "--plot", str(png)]
    rc = main(["stability", *args])
    assert rc == 0
    t = pq.read_table(out)
    df = t.to_pandas()
    assert len(df) == 2 * N_GRID * N_GRID
    for col in ("tow_point_tug_over_L1", "tow_point_barge_over_L2", "margin_eq50_per_s", "stable_eq50", "D4"):
        assert col in df.columns
    np.testing.assert_array_equal(df["stable_eq50"], df["margin_eq50_per_s"] < 0)
    meta = json.loads(t.schema.metadata[b"towjax"])
    assert meta["plane"] == "lT-lB" and meta["units"]["margin_eq50_per_s"] == "1/s"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "% stable" in capsys.readouterr().out
    # invalid arguments: exit 2, nothing written
    bad = tmp_path / "bad.parquet"
    assert main(["stability", "--n", "1", "-o", str(bad)]) == 2
    assert main(["stability", "--y-range", "1", "0", "-o", str(bad)]) == 2
    assert not bad.exists()


def test_figure_marks_the_boundary():
    from towjax.plots_stability import close, figure_stability_maps

    x, y = np.linspace(0, 1, 30), np.linspace(0, 2, 20)
    m = (y[:, None] - 1.0) * -0.01 + 0 * x[None, :]  # stable above y = 1
    fig = figure_stability_maps(x, y, {"a": m, "b": -np.abs(m) - 1e-3}, x_label="x", y_label="y", hlines=[(0.5, "bow")])
    ax = fig.axes[0]
    assert len(fig.axes) == 3  # two panels and the colour bar
    assert any(len(c.get_paths()) for c in ax.collections)  # boundary contour drawn
    assert "stable (hatched): 50 %" in ax.get_title()  # y > 1 is half of 0..2
    assert "100 %" in fig.axes[1].get_title()
    close(fig)
