"""The elastic multi-element towline (towjax/physics/towline_elastic.py) against MoorDyn and MoorPy
(independent codes), invariants (energy, tension only), convergence in the number of elements,
gradients against finite differences, the stable step, breaking and bad input.

Reference lines: the seed 001 line of Yoon & Kim (2012), Table 2 (115 m, 1.725 kg/m, 16 t breaking
load, damping ratio 0.5), with EA = 1.569 MN (the package's assumption) and, for the MoorDyn and
MoorPy comparisons, one diameter of 0.040 m for drag, added mass and buoyancy (MoorDyn has a single
volume-equivalent diameter; with it the line sinks, submerged weight 4.29 N/m).
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from towjax.physics import towline_elastic as te

derivatives = eqx.filter_jit(te.line_derivatives)  # one compile per line structure, shared by the tests

REFERENCE_MODELS = Path(__file__).resolve().parents[1] / "reference_models"
ZERO = np.zeros(3)
END_A = np.array([0.0, 0.0, 5.0])  # m, earth frame, Z down: 5 m deep
END_B = np.array([-100.0, 0.0, 5.0])  # 100 m astern of end a, same depth (line 115 m: it sags)


def _moordyn_module():
    pytest.importorskip("moordyn")
    spec = importlib.util.spec_from_file_location("moordyn_line", REFERENCE_MODELS / "moordyn_line.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def comparison_line(n: int = 20, **changes) -> te.ElasticLine:
    return te.yoon_kim_2012_line(n, diameter=0.04, volume_diameter=0.04, **changes)


@pytest.fixture(scope="module")
def line20() -> te.ElasticLine:
    return comparison_line(20)


@pytest.fixture(scope="module")
def static20(line20):
    return np.asarray(te.static_nodes(line20, END_A, END_B))


# --------------------------------------------------------------------------------------------
# against MoorDyn and MoorPy


def test_static_catenary_against_moordyn(line20, static20):
    """MoorDyn-C's static solve of the same 20-element line between the same two points: node
    positions within 1 % of the sag and the fairlead (end b) segment tension within 1 % (the
    issue's tolerance). Observed: 2 mm of 25 m sag, 0.01 % in tension (MoorDyn stops its static
    solve at a residual acceleration of ~5e-4 m/s^2)."""
    mdl = _moordyn_module()
    with mdl.MoorDynLine(line20, END_A, END_B, dtM=1e-3, tmax_ic=200.0) as md:
        nodes_md = md.node_positions()
        fairlead_md = md.fairlead_tension()
    rates = derivatives(line20, static20, np.zeros_like(static20), END_A, ZERO, END_B, ZERO)
    assert np.max(np.abs(rates.node_velocity_dot)) < 1e-8  # towjax's static solve converged
    sag = np.max(static20[:, 2]) - END_A[2]
    assert sag > 10.0  # a real catenary, not a straight line
    assert np.max(np.abs(nodes_md[1:-1] - static20)) < 0.01 * sag
    assert float(rates.tension[-1]) == pytest.approx(fairlead_md, rel=0.01)


def test_harmonic_end_motion_against_moordyn(line20, static20):
    """End b moved harmonically in 3-D (0.5 m amplitude, 6 s period, along (-1, 0.3, 0.5)) from the
    static state, end a fixed, 24 s: the fairlead tension histories agree within 5 % RMS of
    MoorDyn's (the issue's tolerance). Both use RK4: MoorDyn dtM = 1e-3 s, towjax its
    stable_time_step divided to the 0.01 s coupling step. Observed 0.4 %; the line stays taut
    (where it went slack the two codes' damping rules differ, module docstring)."""
    mdl = _moordyn_module()
    a, b = END_A, END_B
    x0 = jnp.asarray(static20)
    e = np.array([-1.0, 0.3, 0.5]) / np.linalg.norm([-1.0, 0.3, 0.5])
    amp, w = 0.5, 2.0 * np.pi / 6.0
    t_end, dtc = 24.0, 0.01

    def motion(t, xp=np):
        return xp.asarray(a), xp.zeros(3), b + amp * (1 - xp.cos(w * t)) * e, amp * w * xp.sin(w * t) * e

    with mdl.MoorDynLine(line20, a, b, dtM=1e-3, tmax_ic=200.0) as md:
        # MoorDyn's static solve converged (at dtM = 5e-4 it stops at 0.98 m/s^2 and the run rings)
        assert md.fairlead_tension() == pytest.approx(
            float(derivatives(line20, x0, 0 * x0, a, ZERO, b, ZERO).tension[-1]), rel=1e-3
        )
        tension_md = []
        for k in range(int(round(t_end / dtc))):
            xa, va, xb, vb = motion((k + 1) * dtc)
            md.step(xa, va, xb, vb, k * dtc, dtc)
            tension_md.append(md.fairlead_tension())
    tension_md = np.array(tension_md)
    every = int(np.ceil(dtc / float(te.stable_time_step(line20))))
    _, tension, _, _ = jax.jit(
        lambda x: te.simulate_prescribed_ends(
            line20, x, jnp.zeros_like(x), lambda t: motion(t, jnp), dtc / every, every * len(tension_md), every=every
        )
    )(x0)
    tension = np.asarray(tension[:, -1])
    assert tension_md.min() > 50.0 and np.ptp(tension_md) > 0.2 * np.mean(tension_md)  # taut and dynamic
    rms = np.sqrt(np.mean((tension - tension_md) ** 2)) / np.sqrt(np.mean(tension_md**2))
    assert rms < 0.05


def test_static_against_moorpy_catenary(line20, static20):
    """MoorPy's quasi-static elastic catenary (the FAST v7 solver) and towjax's continuous elastic
        catenary agree to 1e-6 (the same equations, both solved to convergence); the lumped 20-element
        line's fairlead load |force_on_end_b| is within 1 % of the continuous end tension (lumping error,
    O(1/N^2); observed 0.04 %)."""
    moorpy = pytest.importorskip("moorpy")
    ws = float(te.submerged_weight_per_length(line20))
    L, EA = float(line20.unstretched_length), float(line20.axial_stiffness)
    fAH, fAV, fBH, fBV, _ = moorpy.catenary(100.0, 0.0, L, EA, ws, CB=-1000.0, Tol=1e-10, MaxIter=200)
    _, tension, (H, V0) = te.elastic_catenary(line20, END_A, END_B)
    assert float(H) == pytest.approx(abs(fBH), rel=1e-6)
    assert float(tension[-1]) == pytest.approx(np.hypot(fBH, fBV), rel=1e-6)
    rates = derivatives(line20, static20, np.zeros_like(static20), END_A, ZERO, END_B, ZERO)
    # the load on the fairlead: the end element's tension plus the end node's half-element weight
    assert float(jnp.linalg.norm(rates.force_on_end_b)) == pytest.approx(np.hypot(fBH, fBV), rel=0.01)


# --------------------------------------------------------------------------------------------
# invariants and numerics


def _fixed_ends(line, x, v, a, b, dt, n_steps, every, parted=False):
    return te.simulate_prescribed_ends(
        line, x, v, lambda t: (a, jnp.zeros(3), b, jnp.zeros(3)), dt, n_steps, every=every, parted=parted
    )


_run_fixed = eqx.filter_jit(_fixed_ends)


def run_fixed(line, x, v, a, b, dt, n_steps, every, parted=False):
    """One compile per (line structure, n_steps, every): dt, parted and every number are traced."""
    return _run_fixed(line, x, v, a, b, jnp.asarray(dt), n_steps, every, jnp.asarray(parted))


N_SMALL = 10


def small_line(**changes) -> te.ElasticLine:
    return comparison_line(N_SMALL, **changes)


def test_energy_conserved_without_fluid_forces_and_damping():
    """No drag, no added mass, no damping, ends fixed: the line released from a bent, partly slack
    shape keeps its energy (kinetic + elastic + weight/buoyancy potential). 8 s of RK4 at an
    eighth of the stable step: drift < 1e-3 of the kinetic energy exchanged (observed 5.6e-4); the
    tension-only switch is conservative (its potential is C1). At the stable step itself (safety
    0.5) RK4's amplification 1 - (omega h)^6 / 144 damps the fastest axial modes that every snap
    excites: this undamped line then loses 82 % of that energy in 8 s (measured), which the real
    line's material damping (ratio 0.5) removes anyway (docs/towline_elastic.md)."""
    line = small_line(normal_drag=0.0, tangential_drag=0.0, normal_added_mass=0.0, damping_ratio=0.0)
    a, b = END_A, np.array([-110.0, 0.0, 5.0])
    x = te.discrete_catenary(line, a, b)[0][1:-1]
    x = x + np.array([0.0, 3.0, -2.0]) * np.sin(np.pi * np.arange(1, N_SMALL) / N_SMALL)[:, None]
    v = jnp.zeros_like(x)
    dt = te.stable_time_step(line) / 8
    energy = eqx.filter_jit(te.line_energy)
    energies, kinetic = [float(energy(line, x, v, a, b))], [0.0]
    for _ in range(int(8.0 / (300 * float(dt)))):
        _, _, x, v = run_fixed(line, x, v, a, b, dt, 300, 300)
        energies.append(float(energy(line, x, v, a, b)))
        kinetic.append(float(energy(line, x, v, a, b) - energy(line, x, 0 * v, a, b)))
    exchanged = max(kinetic)
    assert exchanged > 100.0  # the line really moves
    assert np.max(np.abs(np.array(energies) - energies[0])) < 1e-3 * exchanged


def test_tension_only_slack_line_carries_nothing():
    """A straight line shorter than its unstretched length (no weight) carries zero tension and
    feels no internal force; the same line stretched by 1 % carries EA * 0.01 in every element;
    a slack line whose end is pulled in fast (50 m/s) still does not push."""
    line = small_line(gravity=0.0)
    L = float(line.unstretched_length)
    for span, expected in ((0.9 * L, 0.0), (1.01 * L, 0.01 * float(line.axial_stiffness))):
        b = END_A + np.array([-span, 0.0, 0.0])
        x, v = te.initial_nodes(line, END_A, b)
        rates = derivatives(line, x, v, END_A, ZERO, b, ZERO)
        np.testing.assert_allclose(np.asarray(rates.tension), expected, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(np.asarray(rates.node_velocity_dot), 0.0, atol=1e-9)
        np.testing.assert_allclose(np.asarray(rates.force_on_end_a), [-expected, 0, 0], atol=1e-6)
    b = END_A + np.array([-0.9 * L, 0.0, 0.0])
    x, v = te.initial_nodes(line, END_A, b)
    rates = derivatives(line, x, v, END_A, ZERO, b, np.array([50.0, 0.0, 0.0]))
    assert np.all(np.asarray(rates.tension) == 0.0)


def test_convergence_in_number_of_elements():
    """Static fairlead load of N = 5, 10, 20 elements approaches the continuous elastic catenary at
    second order (error ratio per doubling > 3, ideal 4; observed ~4, 0.04 % at N = 20); the first
    axial frequency of the linearised line, 2 sqrt(k/m) sin(pi / 2N), approaches the continuous
    rod's (pi / L) sqrt(EA / w) at second order too."""
    errors, freq_errors = [], []
    exact = float(te.elastic_catenary(comparison_line(5), END_A, END_B)[1][-1])  # the same for any N
    for n in (5, 10, 20):
        line = comparison_line(n)
        r, tension = (np.asarray(z) for z in te.discrete_catenary(line, END_A, END_B))  # exact lumped statics
        q = (r[-1] - r[-2]) / np.linalg.norm(r[-1] - r[-2])
        end_weight = float(te.submerged_weight_per_length(line)) * float(line.element_length) / 2
        fairlead = np.linalg.norm(-tension[-1] * q + np.array([0.0, 0.0, end_weight]))  # = |force_on_end_b|
        errors.append(abs(fairlead / exact - 1.0))
        rod = np.pi / float(line.unstretched_length) * np.sqrt(float(line.axial_stiffness / line.mass_per_length))
        freq_errors.append(abs(float(te.axial_frequencies(line)[0]) / rod - 1.0))
    ratios = np.array(errors[:-1]) / np.array(errors[1:])
    assert np.all(ratios > 3.0), errors
    assert errors[-1] < 1e-3
    f_ratios = np.array(freq_errors[:-1]) / np.array(freq_errors[1:])
    assert np.all(f_ratios > 3.5), freq_errors


def test_simulated_axial_frequency_matches_linearised():
    """A taut straight line (no weight, no fluid, no damping) released from its first axial mode
    shape oscillates at axial_frequencies(line)[0]: the period of the end element's tension, from
    its zero crossings about the mean over 6 periods, within 0.5 %."""
    line = small_line(gravity=0.0, normal_drag=0.0, tangential_drag=0.0, damping_ratio=0.0)
    L = float(line.unstretched_length)
    b = END_A + np.array([-1.01 * L, 0.0, 0.0])
    x, v = te.initial_nodes(line, END_A, b)
    x = x + np.array([-0.05, 0.0, 0.0]) * np.sin(np.pi * np.arange(1, N_SMALL) / N_SMALL)[:, None]
    omega = float(te.axial_frequencies(line)[0])
    dt = float(te.stable_time_step(line)) / 4
    n_steps = 1200
    assert n_steps * dt > 6 * 2 * np.pi / omega
    _, tension, _, _ = run_fixed(line, x, v, END_A, b, jnp.asarray(dt), n_steps, 1)
    signal = np.asarray(tension[:, 0]) - np.mean(np.asarray(tension[:, 0]))
    k = np.nonzero(np.diff(np.sign(signal)) != 0)[0]
    t_cross = (k + signal[k] / (signal[k] - signal[k + 1])) * dt
    period = 2.0 * np.mean(np.diff(t_cross))
    assert period == pytest.approx(2 * np.pi / omega, rel=0.005)


def test_stable_time_step_is_the_rk4_limit():
    """A taut line (1 % strain, with its material damping) started with a small disturbance of its
    fastest axial mode: at 0.9 of the predicted RK4 limit the disturbance dies out (tension back
    to EA * 0.01 within 1e-6 after 300 steps); at 1.2 of it the mode grows until the slack switch
    bounds it (the tension stays above 1.5 times the static value): the helper finds the real
    boundary, not just some small step."""
    line = small_line(gravity=0.0, normal_drag=0.0, tangential_drag=0.0)
    L = float(line.unstretched_length)
    b = END_A + np.array([-1.01 * L, 0.0, 0.0])
    x, v = te.initial_nodes(line, END_A, b)
    x = x + 1e-3 * np.cos(np.pi * np.arange(1, N_SMALL))[:, None] * np.array([1.0, 0.0, 0.0])  # fastest mode
    static = 0.01 * float(line.axial_stiffness)

    def final_peak(safety):
        _, tension, _, _ = run_fixed(line, x, v, END_A, b, te.stable_time_step(line, safety=safety), 300, 300)
        return float(jnp.max(tension[-1]))

    assert 1e-3 < float(te.stable_time_step(line, safety=1.0)) < 0.1
    assert final_peak(0.9) == pytest.approx(static, rel=1e-6)
    assert final_peak(1.2) > 1.5 * static


def test_gradient_of_static_tension_matches_finite_differences():
    """d(static fairlead load)/d(EA) and /d(length), by jax.grad through discrete_catenary's Newton
    solve, agree with central differences (relative steps 1e-3 in EA, 1e-5 in length) within 1e-5."""
    a, b = END_A, np.array([-110.0, 0.0, 5.0])

    def metric(EA, L):
        line = small_line(axial_stiffness=EA, unstretched_length=L)
        x = te.discrete_catenary(line, a, b)[0][1:-1]
        return jnp.linalg.norm(te.line_derivatives(line, x, jnp.zeros_like(x), a, ZERO, b, ZERO).force_on_end_b)

    base = small_line()
    EA0, L0 = float(base.axial_stiffness), float(base.unstretched_length)
    value_and_grad = jax.jit(jax.value_and_grad(metric, argnums=(0, 1)))  # one compile for both

    def f(EA, L):
        return value_and_grad(EA, L)[0]

    g = value_and_grad(EA0, L0)[1]
    for i, h in enumerate((1e-3 * EA0, 1e-5 * L0)):  # the load is nearly linear in EA: a larger step
        up, down = [EA0, L0], [EA0, L0]
        up[i] += h
        down[i] -= h
        fd = (float(f(*up)) - float(f(*down))) / (2 * h)
        assert float(g[i]) == pytest.approx(fd, rel=1e-5), (i, float(g[i]), fd)
    assert float(g[1]) < 0.0 < float(g[0])  # a longer line sags more, a stiffer one stretches less


@pytest.mark.slow
def test_gradient_of_dynamic_tension_metric_matches_finite_differences():
    """d(mean fairlead tension over a 3 s pull of end b)/d(EA) and /d(length), by jax.grad through
    the static start (discrete_catenary's Newton) and 300 RK4 steps, agree with central differences
    (relative steps 1e-5; observed agreement ~1e-7) within 1e-5. Starting each case from its own
    equilibrium matters: a start fixed at the base case's shape rings the axial modes and makes the
    metric far from linear in the length. (slow: reverse mode through the scan compiles for ~10 s)"""
    a, b = END_A, np.array([-110.0, 0.0, 5.0])
    e = np.array([-1.0, 0.0, 0.0])

    def metric(EA, L):
        line = comparison_line(5, axial_stiffness=EA, unstretched_length=L)
        x0 = te.discrete_catenary(line, a, b)[0][1:-1]

        def motion(t):
            return jnp.asarray(a), jnp.zeros(3), b + 0.5 * (1 - jnp.cos(t)) * e, 0.5 * jnp.sin(t) * e

        _, tension, _, _ = te.simulate_prescribed_ends(line, x0, jnp.zeros_like(x0), motion, 0.01, 300)
        return jnp.mean(tension[::10, -1])

    base = comparison_line(5)
    EA0, L0 = float(base.axial_stiffness), float(base.unstretched_length)
    f = jax.jit(metric)
    g = jax.jit(jax.grad(metric, argnums=(0, 1)))(EA0, L0)
    for i, h in enumerate((1e-5 * EA0, 1e-5 * L0)):
        up, down = [EA0, L0], [EA0, L0]
        up[i] += h
        down[i] -= h
        fd = (float(f(*up)) - float(f(*down))) / (2 * h)
        assert float(g[i]) == pytest.approx(fd, rel=1e-5), (i, float(g[i]), fd)
    assert float(g[1]) < 0.0 < float(g[0])


def test_vmap_over_cases_equals_loop():
    """A batch of lines (EA and length vary) vmapped equals the cases run one by one."""
    EA = jnp.array([1.0e6, 1.5e6, 2.0e6])
    L = jnp.array([112.0, 115.0, 118.0])
    lines = jax.vmap(lambda ea, ln: small_line(axial_stiffness=ea, unstretched_length=ln))(EA, L)
    b = np.array([-120.0, 0.0, 5.0])  # every line taut (112 .. 118 m)
    x0 = jnp.broadcast_to(te.initial_nodes(small_line(), END_A, b)[0], (3, N_SMALL - 1, 3))  # straight: they move
    dt = jnp.asarray(0.004)
    batch = jax.jit(jax.vmap(lambda ln, x: _fixed_ends(ln, x, 0 * x, END_A, b, dt, 300, 300)[1]))(lines, x0)
    for i in range(3):
        single = run_fixed(
            small_line(axial_stiffness=EA[i], unstretched_length=L[i]), x0[i], 0 * x0[i], END_A, b, dt, 300, 300
        )[1]
        np.testing.assert_allclose(np.asarray(batch[i]), np.asarray(single), rtol=1e-8, atol=1e-8)
    assert float(jnp.std(batch[:, -1, -1])) > 10.0  # the cases differ


def test_trailing_case_axis_broadcasts_like_vmap():
    """Leaves of shape (B,) with nodes (N - 1, 3, B) and ends (3, B) give, case by case, what vmap
    over the cases gives (the broadcasting path that a batched system's vector field uses)."""
    EA = jnp.array([1.0e6, 1.5e6, 2.0e6])
    lines = jax.vmap(lambda ea: small_line(axial_stiffness=ea))(EA)
    b = np.array([[-105.0, -110.0, -114.0], [0.0, 2.0, -2.0], [5.0, 6.0, 4.0]])  # (3, B)
    x = jax.vmap(lambda ln, bb: te.initial_nodes(ln, END_A, bb)[0], in_axes=(0, 1), out_axes=2)(lines, b)
    x = x + jnp.asarray(np.random.default_rng(0).normal(0.0, 0.3, x.shape))
    v = jnp.asarray(np.random.default_rng(1).normal(0.0, 0.5, x.shape))
    current = np.array([0.3, -0.2, 0.0])
    broadcast = derivatives(lines, x, v, END_A, ZERO, b, 0 * b, current)
    mapped = jax.vmap(
        lambda ln, xx, vv, bb: te.line_derivatives(ln, xx, vv, END_A, ZERO, bb, ZERO, current),
        in_axes=(0, 2, 2, 1),
        out_axes=te.LineRates(2, 2, 1, 1, 1),
    )(lines, x, v, b)
    for got, want in zip(broadcast, mapped, strict=True):
        np.testing.assert_allclose(np.asarray(got), np.asarray(want), rtol=1e-12, atol=1e-9)


# --------------------------------------------------------------------------------------------
# air, current, breaking, bad input


def test_part_in_air_has_weight_only_and_current_acts_in_water():
    """Nodes 1 m above the surface (Z = -1) feel their weight and nothing of the water (no
    buoyancy, no drag from a 2 m/s current, no added mass); submerged ones are pushed by the current
    and buoyed up. The callable current gives the same answer as the uniform vector."""
    line = small_line()
    current = np.array([0.0, 2.0, 0.0])
    for depth, in_water in ((-1.0, False), (3.0, True)):
        a, b = np.array([0.0, 0.0, depth]), np.array([-100.0, 0.0, depth])  # 100 m < 115 m: slack
        x, v = te.initial_nodes(line, a, b)
        rates = derivatives(line, x, v, a, ZERO, b, ZERO, current)
        rates_fn = derivatives(line, x, v, a, ZERO, b, ZERO, lambda r: current + 0.0 * r)
        np.testing.assert_allclose(np.asarray(rates.node_velocity_dot), np.asarray(rates_fn.node_velocity_dot))
        acc = np.asarray(rates.node_velocity_dot)
        assert np.all(np.asarray(rates.tension) == 0.0)
        if in_water:
            assert np.all(acc[:, 1] > 0.1) and np.all((0.0 < acc[:, 2]) & (acc[:, 2] < float(line.gravity)))
        else:
            np.testing.assert_allclose(acc, np.tile([0.0, 0.0, float(line.gravity)], (N_SMALL - 1, 1)), atol=1e-12)


def test_breaking_flag_and_parted_line():
    """A pull beyond the breaking load (16 t) is flagged per case with its time and element;
    ``breaking_state`` latches; a parted line carries no tension and its ends feel only the end
    nodes' weight; the run goes on (finite)."""
    line = small_line()
    L = float(line.unstretched_length)
    strain = 1.2 * float(line.breaking_load) / float(line.axial_stiffness)  # 120 % of breaking
    b = END_A + np.array([-(1 + strain) * L, 0.0, 0.0])
    x, v = te.initial_nodes(line, END_A, b)
    rates = derivatives(line, x, v, END_A, ZERO, b, ZERO)
    assert bool(te.breaking_state(line, rates.tension))
    assert bool(te.breaking_state(line, 0.0 * rates.tension, parted=True))
    assert not bool(te.breaking_state(line, 0.5 * rates.tension))
    parted = derivatives(line, x, v, END_A, ZERO, b, ZERO, parted=True)
    assert np.all(np.asarray(parted.tension) == 0.0)
    assert abs(float(parted.force_on_end_a[0])) < 1e-9 and float(parted.force_on_end_a[2]) > 0.0
    times = np.arange(5.0)
    history = np.zeros((2, 5, 4))
    history[1, 3, 2] = 1.1 * float(line.breaking_load)
    history[1, 4, 0] = 1.3 * float(line.breaking_load)
    exceeded, t_first, element, peak = te.first_break(line, times, history)
    assert exceeded.tolist() == [False, True]
    assert np.isnan(float(t_first[0])) and float(t_first[1]) == 3.0
    assert element.tolist() == [-1, 2]
    assert float(peak[1]) == pytest.approx(1.3 * float(line.breaking_load))
    _, tension, xe, _ = run_fixed(line, x, v, END_A, b, jnp.asarray(0.004), 300, 300, parted=jnp.asarray(True))
    assert np.all(np.isfinite(np.asarray(xe))) and float(jnp.max(tension)) == 0.0
    assert float(jnp.min(xe[:, 2])) > END_A[2]  # the parted line sinks


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("axial_stiffness", 0.0),
        ("axial_stiffness", -1.0e6),
        ("diameter", 0.0),
        ("unstretched_length", -5.0),
        ("mass_per_length", 0.0),
        ("damping_ratio", -0.1),
        ("breaking_load", float("nan")),
    ],
)
def test_bad_input_names_the_field(field, value):
    """Every non-positive stiffness, diameter, length or mass (and a negative damping ratio, a NaN)
    is reported with its dotted path and value, before any compiling; ``check_line`` raises
    ``LineError`` (a ``ValueError``) carrying the same (path, message) pairs."""
    line = te.yoon_kim_2012_line(11, **{field: value})
    errors = te.validate_line(line, "towline")
    assert [p for p, _ in errors] == [f"towline.{field}"]
    with pytest.raises(te.LineError) as info:
        te.check_line(line)
    assert isinstance(info.value, ValueError) and info.value.errors == errors


def test_bad_element_count_and_all_errors_at_once():
    """n_elements < 1 (or not an integer) is named; several problems are all reported; a dict of
    config values is checked the same way; the seed's line passes, unless its tow points start
    farther apart than its length."""
    errors = te.validate_line(
        {"n_elements": 0, "unstretched_length": 0.0, "axial_stiffness": 1e6, "diameter": -1, "mass_per_length": 1.0},
        "system.towline",
    )
    assert [p for p, _ in errors] == [
        "system.towline.n_elements",
        "system.towline.unstretched_length",
        "system.towline.diameter",
    ]
    assert "0" in errors[0][1]
    assert [
        p
        for p, _ in te.validate_line(
            {
                "n_elements": 2.5,
                "unstretched_length": 1.0,
                "axial_stiffness": 1.0,
                "diameter": 1.0,
                "mass_per_length": 1.0,
            }
        )
    ] == ["towline.n_elements"]
    assert te.validate_line(te.yoon_kim_2012_line()) == []
    # a line shorter than the tow-point distance at the start
    short = te.validate_line(te.yoon_kim_2012_line(), "towline", [0.0, 0.0, -1.0], [-120.0, 0.0, -1.0])
    assert [p for p, _ in short] == ["towline.unstretched_length"] and "120" in short[0][1]
    assert te.validate_line(te.yoon_kim_2012_line(), "towline", [0.0, 0.0, -1.0], [-110.0, 0.0, -1.0]) == []
