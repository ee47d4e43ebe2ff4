"""The large-drift hull model (``physics.hull_crossflow``): its integrals, its limits, its match
to Table 2's linear derivatives at straight running, and its selection in seed 000's system."""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from conftest import case

from towjax.core.registry import ConfigError
from towjax.physics import hull_crossflow as hc
from towjax.physics.hull_mmg import hull_forces as mmg_forces
from towjax.systems.tug_towline_barge import linear as st
from towjax.systems.tug_towline_barge.model import straight_towing_speed

RHO = 1025.0


def exact_integrals(L: float, v: float, r: float) -> tuple[float, float]:
    """int s|s| dx and int x s|s| dx over [-L/2, L/2], s = v + x r, in closed form (r != 0)."""
    a, b = v - 0.5 * r * L, v + 0.5 * r * L
    F2 = lambda s: s * s * abs(s) / 3.0  # noqa: E731  antiderivative of s|s|
    F3 = lambda s: s**3 * abs(s) / 4.0  # noqa: E731  antiderivative of s^2|s|
    i0 = (F2(b) - F2(a)) / r
    i1 = ((F3(b) - F3(a)) - v * (F2(b) - F2(a))) / r**2
    return i0, i1


# both hulls on the cross-flow model, 2 line nodes: one structure for every test of the module
# (each structure compiles the propeller calibration and the linearisation once)
CROSSFLOW = ("towline.nodes=2", 'barge.hull_model="crossflow"', 'tug.hull_model="crossflow"')


@pytest.fixture(scope="module")
def barge():
    return case(*CROSSFLOW).system


@pytest.mark.parametrize(("v", "r"), [(0.7, 0.02), (-0.3, 0.05), (0.05, -0.03), (1.2, 1e-3)])
def test_midpoint_integrals_against_closed_form(v, r):
    """Simpson's rule is exact but on the strip where s changes sign: 32 strips within 2e-5 of
    the closed form (the kink's strip; measured up to 8.7e-6), 128 within 1e-6; exact where s
    keeps its sign along the hull (the last case)."""
    L = 60.96
    i0, i1 = exact_integrals(L, v, r)
    for n, tol in ((hc.N_STRIPS, 2e-5), (4 * hc.N_STRIPS, 1e-6)):
        j0, j1 = (float(x) for x in hc.crossflow_integrals(jnp.asarray(L), jnp.asarray(v), jnp.asarray(r), n))
        assert j0 == pytest.approx(i0, rel=tol, abs=tol * abs(v) * abs(v) * L)
        assert j1 == pytest.approx(i1, rel=tol, abs=tol * abs(v) * abs(v) * L * L)


def test_ufc_coefficient_of_the_seed_hulls():
    """C_D = 0.22 sqrt(L C_m / (B C_b)) (UFC 4-159-03 eqs. (12)-(13) with A_m = C_m B d), C_m by
    Kerlen's relation: barge 2B (C_b 0.924, C_m 0.999) 0.387, tug SL 0.66 (C_b 0.625) 0.580."""
    cb = 3292.4 / (60.96 * 21.34 * 2.74)
    cm = 1.006 - 0.0056 * cb**-3.56
    assert hc.ufc_lateral_drag_coefficient(60.96, 21.34, 2.74, 3292.4) == pytest.approx(
        0.22 * math.sqrt(60.96 * cm / (21.34 * cb)), rel=1e-12)  # fmt: skip
    assert hc.ufc_lateral_drag_coefficient(60.96, 21.34, 2.74, 3292.4) == pytest.approx(0.3866, abs=5e-4)
    assert hc.ufc_lateral_drag_coefficient(40.0, 9.0, 2.2, 494.7) == pytest.approx(0.5798, abs=5e-4)
    with pytest.raises(ValueError, match="draft"):
        hc.ufc_lateral_drag_coefficient(60.0, 20.0, -1.0, 3000.0)


def test_pure_sway_is_drag_only_and_forces_are_odd(barge):
    """In pure sway (u = 0, r = 0) the lift vanishes and Y = -(1/2) rho C_D L d v|v| exactly, with
    no moment (uniform drag about midships); (v, r) -> (-v, -r) flips Y and N (port-starboard)."""
    hull, drag = barge.barge, barge.barge_crossflow
    L, d, cd = float(hull.length), float(hull.draft), float(drag.cd)
    X, Y, N = (float(x) for x in hc.hull_forces(hull, drag, RHO, 0.0, 0.8, 0.0))
    assert Y == pytest.approx(-0.5 * RHO * cd * L * d * 0.64, rel=1e-12)
    assert abs(N) < 1e-9 * abs(Y) * L
    for u, v, r in ((2.5, 0.9, 0.01), (1.0, -2.0, -0.03)):
        a = np.array([float(x) for x in hc.hull_forces(hull, drag, RHO, u, v, r)])
        b = np.array([float(x) for x in hc.hull_forces(hull, drag, RHO, u, -v, -r)])
        np.testing.assert_allclose(b, a * np.array([1.0, -1.0, -1.0]), rtol=1e-12)


def test_linear_derivatives_at_straight_running_are_table_2s(barge):
    """d(Y, N)/d(v, r) and the whole force at (U, 0, 0) equal the MMG polynomial's: Table 2's
    Y'v, Y'r, N'v, N'r (the cross-flow drag is of second order, the lift's cos(beta) too)."""
    hull, drag = barge.barge, barge.barge_crossflow
    U = 2.6
    jc = np.array(jax.jacfwd(lambda x: jnp.stack(hc.hull_forces(hull, drag, RHO, U, x[0], x[1])))(jnp.zeros(2)))
    jm = np.array(jax.jacfwd(lambda x: jnp.stack(mmg_forces(hull, RHO, U, x[0], x[1])))(jnp.zeros(2)))
    np.testing.assert_allclose(jc, jm, rtol=1e-12, atol=1e-9)
    L, d = float(hull.length), float(hull.draft)
    assert jc[1, 0] == pytest.approx(0.5 * RHO * L * d * U * float(hull.Yv), rel=1e-12)
    assert jc[2, 1] == pytest.approx(0.5 * RHO * L**3 * d * U * float(hull.Nr), rel=1e-12)
    np.testing.assert_allclose(np.array(hc.hull_forces(hull, drag, RHO, U, 0.0, 0.0)),
                               np.array(mmg_forces(hull, RHO, U, 0.0, 0.0)), rtol=1e-14)  # fmt: skip


@pytest.mark.slow  # two autodiff linear analyses, ~25 s: the default run is near its 10-minute limit
def test_the_linear_analysis_is_the_same_for_both_hull_models():
    """The straight-towing speed and the autodiff Jacobian's eigenvalues about straight towing
    (``linear.autodiff_modes``, N = 2 nodes) are those of Table 2's polynomial to round-off, with
    the cross-flow model on both hulls (issue 28: the new terms vanish to first order)."""
    mmg = case("towline.nodes=2").system
    cf = case(*CROSSFLOW).system
    assert cf.barge_crossflow is not None and cf.tug_crossflow is not None and mmg.barge_crossflow is None
    U = straight_towing_speed(mmg)
    assert float(straight_towing_speed(cf)) == pytest.approx(float(U), rel=1e-13)
    lam_m = np.sort_complex(np.asarray(st.autodiff_modes(mmg, U)["eigenvalues"]))
    lam_c = np.sort_complex(np.asarray(st.autodiff_modes(cf, U)["eigenvalues"]))
    np.testing.assert_allclose(lam_c, lam_m, rtol=1e-8, atol=1e-10)


def test_configuration_of_the_hull_model():
    """``crossflow_cd`` overrides the UFC coefficient and only with the cross-flow model; an
    unknown model is refused naming the key."""
    assert float(case(*CROSSFLOW, "barge.crossflow_cd=0.9").system.barge_crossflow.cd) == 0.9
    with pytest.raises(ConfigError, match=r"barge\.crossflow_cd"):
        case("barge.crossflow_cd=0.9")
    with pytest.raises(ConfigError, match=r"tug\.hull_model"):
        case('tug.hull_model="kijima"')
    with pytest.raises(ConfigError, match=r"barge\.crossflow_cd"):
        case('barge.hull_model="crossflow"', "barge.crossflow_cd=-1")
