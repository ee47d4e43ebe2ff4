"""The implicit (generalised-alpha, block-tridiagonal Newton) steps of the elastic line
(towjax/physics/towline_implicit.py) against the explicit RK4 reference at its stable step and
against MoorDyn-C (an independent code), its convergence order, its damping of the high modes by
rho_inf, and its gradient against finite differences.

The harmonic case is that of tests/physics/test_towline_elastic.py's MoorDyn comparison: the seed 001
line (Yoon & Kim 2012, Table 2) with 20 elements and one 0.040 m diameter, end b moved 0.5 m
along (-1, 0.3, 0.5) with a 6 s period from the static catenary, end a fixed, 24 s.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from towjax.physics import towline_elastic as te
from towjax.physics import towline_implicit as ti

REFERENCE_MODELS = Path(__file__).resolve().parents[1] / "reference_models"
END_A = np.array([0.0, 0.0, 5.0])
END_B = np.array([-100.0, 0.0, 5.0])
DIRECTION = np.array([-1.0, 0.3, 0.5]) / np.linalg.norm([-1.0, 0.3, 0.5])
AMP, OMEGA, T_END, SAMPLE = 0.5, 2.0 * np.pi / 6.0, 24.0, 0.1


def motion(t, xp=jnp):
    return (xp.asarray(END_A), xp.zeros(3), END_B + AMP * (1 - xp.cos(OMEGA * t)) * DIRECTION,
            AMP * OMEGA * xp.sin(OMEGA * t) * DIRECTION)  # fmt: skip


@pytest.fixture(scope="module")
def line20():
    return te.yoon_kim_2012_line(20, diameter=0.04, volume_diameter=0.04)


@pytest.fixture(scope="module")
def static20(line20):
    return jnp.asarray(te.static_nodes(line20, END_A, END_B))


@pytest.fixture(scope="module")
def rk4_reference(line20, static20):
    """The fairlead (end b) tension every 0.1 s by RK4 at its stable step (0.1 s / 26 = 3.85 ms)."""
    every = int(np.ceil(SAMPLE / float(te.stable_time_step(line20))))
    n = int(round(T_END / SAMPLE)) * every
    run = jax.jit(lambda x: te.simulate_prescribed_ends(line20, x, 0 * x, motion, SAMPLE / every, n, every=every))
    return np.asarray(run(static20)[1][:, -1]), SAMPLE / every


def implicit_tension(line, x0, h, rho_inf=0.5, iterations=2):
    every = int(round(SAMPLE / h))
    n = int(round(T_END / h))
    run = jax.jit(lambda x: ti.simulate_prescribed_ends_implicit(
        line, x, 0 * x, motion, h, n, every=every, rho_inf=rho_inf, newton_iterations=iterations))  # fmt: skip
    return np.asarray(run(x0)[1][:, -1])


def rms(a, ref):
    return float(np.sqrt(np.mean((a - ref) ** 2)) / np.sqrt(np.mean(ref**2)))


@pytest.mark.slow  # ~6 s: the RK4 reference (6,240 steps) and two implicit runs compile
def test_harmonic_tension_within_one_percent_of_rk4_at_13_times_the_step(line20, static20, rk4_reference):
    """At h = 0.05 s (13 times RK4's 3.85 ms step) the fairlead tension history is within 1 % RMS
    of RK4's (the issue's tolerance); observed 0.46 % (rho_inf = 0.5, 2 Newton iterations; 1
    iteration gives the same to 4 digits: the step's equations are nearly linear). At h = 0.1 s
    (26 times) it is 1.6 %: the phase error of a second-order method on the line's transverse
    (sag) response, (h omega)^2 / 12 per radian, is what sets the step, not stability."""
    ref, dt_rk4 = rk4_reference
    t = implicit_tension(line20, static20, 0.05)
    assert 0.05 / dt_rk4 > 10
    assert ref.min() > 50.0 and np.ptp(ref) > 0.2 * np.mean(ref)  # taut and dynamic
    assert rms(t, ref) < 0.01
    assert rms(implicit_tension(line20, static20, 0.1), ref) < 0.03  # observed 1.6 %: no instability at 26x


@pytest.mark.slow  # ~8 s: MoorDyn-C's run at dtM = 1 ms and the implicit run
def test_harmonic_tension_within_one_percent_of_moordyn(line20, static20):
    """The same history from MoorDyn-C (RK4 at dtM = 1 ms, coupled every 0.01 s as in
    tests/physics/test_towline_elastic.py) against the implicit step at h = 0.05 s: within 1 % RMS (the
    issue's tolerance; RK4 towjax against MoorDyn is 0.4 %)."""
    pytest.importorskip("moordyn")
    spec = importlib.util.spec_from_file_location("moordyn_line", REFERENCE_MODELS / "moordyn_line.py")
    mdl = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mdl)
    dtc = 0.01
    with mdl.MoorDynLine(line20, END_A, END_B, dtM=1e-3, tmax_ic=200.0) as md:
        out = []
        for k in range(int(round(T_END / dtc))):
            xa, va, xb, vb = motion((k + 1) * dtc, np)
            md.step(xa, va, xb, vb, k * dtc, dtc)
            out.append(md.fairlead_tension())
    tension_md = np.array(out)[int(round(SAMPLE / dtc)) - 1 :: int(round(SAMPLE / dtc))]
    t = implicit_tension(line20, static20, 0.05)
    assert rms(t, tension_md) < 0.01


@pytest.mark.slow  # ~20 s: five step sizes compile
def test_second_order_convergence():
    """A 6-element line, the harmonic end motion for 12 s: the RMS error of the fairlead tension
    against a fine implicit run (h = 0.1 / 32 s) falls by >= 3.0 each time the step halves from
    0.1 to 0.05 to 0.025 s (second order gives 4; observed 3.1 and 3.5, the
    errors 2.8, 0.88, 0.25 N on a 330 N mean)."""
    line = te.yoon_kim_2012_line(6, diameter=0.04, volume_diameter=0.04)
    x0 = jnp.asarray(te.static_nodes(line, END_A, END_B))

    def tension(h, t_end=12.0):
        n, every = int(round(t_end / h)), int(round(0.1 / h))
        f = jax.jit(lambda x: ti.simulate_prescribed_ends_implicit(
            line, x, 0 * x, motion, h, n, every=every, newton_iterations=3))  # fmt: skip
        return np.asarray(f(x0)[1][:, -1])

    fine = tension(0.1 / 32)
    errs = [np.sqrt(np.mean((tension(h) - fine) ** 2)) for h in (0.1, 0.05, 0.025)]
    print("errors", errs, "ratios", errs[0] / errs[1], errs[1] / errs[2])
    assert errs[0] / errs[1] > 3.0 and errs[1] / errs[2] > 3.0


def _free_line():
    """A 6-element line without damping, drag or added mass between fixed ends, from its static
    catenary with every second interior node moved 1 mm along the chord (the fast axial modes;
    the highest at 96 rad/s, so h = 0.1 s has h omega = 9.6)."""
    line = te.yoon_kim_2012_line(6, diameter=0.04, volume_diameter=0.04, damping_ratio=0.0, normal_drag=0.0,
                                 tangential_drag=0.0, normal_added_mass=0.0)  # fmt: skip
    x0 = jnp.asarray(te.static_nodes(line, END_A, END_B))
    return line, x0, x0 + 0.001 * ((-1.0) ** jnp.arange(5))[:, None] * jnp.array([1.0, 0.0, 0.0])


@pytest.mark.slow  # ~15 s: two runs of 4 Newton iterations compile
def test_rho_inf_sets_the_numerical_damping_of_the_high_modes():
    """20 steps of h = 0.1 s of the free line (_free_line): with rho_inf = 1 (the trapezoidal rule,
    no numerical damping) the energy above the static state is kept within 1e-6 (observed 5e-9);
    with rho_inf = 0.5 over 99.9 % of it is gone (observed 3e-5 left): modes with h omega >> 1 lose
    a factor rho_inf per step. 4 Newton iterations: the 1 mm steps stretch segments by 2 mm on a
    3 mm static stretch, a strongly nonlinear step (2 iterations leave rho_inf = 1 unconverged)."""
    line, x0, start = _free_line()

    def fixed(t):
        return jnp.asarray(END_A), jnp.zeros(3), jnp.asarray(END_B), jnp.zeros(3)

    e_static = te.line_energy(line, x0, 0 * x0, END_A, END_B)
    e0 = float(te.line_energy(line, start, 0 * start, END_A, END_B) - e_static)

    def energy_left(rho_inf):
        f = jax.jit(lambda x: ti.simulate_prescribed_ends_implicit(
            line, x, 0 * x, fixed, 0.1, 20, every=20, rho_inf=rho_inf, newton_iterations=4))  # fmt: skip
        _, _, x, v = f(start)
        return float(te.line_energy(line, x, v, END_A, END_B) - e_static) / e0

    assert abs(energy_left(1.0) - 1.0) < 1e-6
    assert energy_left(0.5) < 1e-3


@pytest.mark.slow  # ~30 s: forward mode through 40 steps of unrolled Newton iterations compiles
def test_gradient_matches_finite_differences():
    """d(mean fairlead tension over 2 s)/d(EA) and d/d(damping ratio) of a 4-element line at
    h = 0.05 s by forward mode through the unrolled Newton iterations and block solves, against
    central differences (relative steps 1e-4; at 1e-6 the damping's difference loses 3 digits to
    round-off): within 1e-5 relative (observed 1e-7 and 1e-5)."""
    x0 = jnp.asarray(te.static_nodes(te.yoon_kim_2012_line(4, diameter=0.04, volume_diameter=0.04), END_A, END_B))

    def mean_tension(p):
        ea, zeta = p[0], p[1]
        line = te.yoon_kim_2012_line(4, diameter=0.04, volume_diameter=0.04, axial_stiffness=ea, damping_ratio=zeta)
        t = ti.simulate_prescribed_ends_implicit(line, x0, 0 * x0, motion, 0.05, 40)[1]
        return jnp.mean(t[:, -1])

    p = jnp.array([1.569e6, 0.5])
    g = np.asarray(jax.jit(jax.jacfwd(mean_tension))(p))
    f = jax.jit(mean_tension)
    for i in range(2):
        d = jnp.zeros(2).at[i].set(1e-4 * p[i])
        fd = (float(f(p + d)) - float(f(p - d))) / (2 * float(d[i]))
        assert g[i] == pytest.approx(fd, rel=1e-5)
