"""Invariants of the coupled model: energy, mirror symmetry, straight towing."""

from __future__ import annotations

import dataclasses
import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from conftest import case, run_batch

from towjax.analysis.simulate import STATUS_OK, simulate
from towjax.systems import tug_towline_barge as ttb


@pytest.mark.parametrize("field", [ttb.vector_field, ttb.vector_field_lagrange], ids=["tension", "lagrange"])
def test_energy_conserved_without_fluid_forces(field):
    """Ideal fluid (hull, propeller, rudder and drag forces off): T(q, q_dot) is conserved.

    Tolerance 1e-7 relative over 200 s of a whipping line: the integrator's error at
    rtol = atol = 1e-10 (the exact system conserves T; drift is pure truncation error).
    """
    c = case("towline.nodes=10")
    s = dataclasses.replace(c.system, hydrodynamics=False)
    y0 = ttb.initial_state(s, 2.5, math.radians(10.0))
    rng = np.random.default_rng(0)
    y0 = ttb.TowState(
        q=y0.q, q_dot=y0.q_dot + jnp.asarray(rng.normal(0, 0.05, y0.q.shape)), rudder_angle=y0.rudder_angle
    )

    def energy(sys, y):
        return {"E": ttb.kinetic_energy(sys, y.q, y.q_dot)}

    traj = jax.jit(
        lambda s, y: simulate(
            s, y, t_end=200.0, save_dt=10.0, rtol=1e-10, atol=1e-10, output_fn=energy, vector_field=field
        )
    )(s, y0)
    assert int(traj.status) == STATUS_OK
    E = np.asarray(traj.channels["E"])
    assert np.max(np.abs(E / E[0] - 1.0)) < 1e-7
    # and the line really moved: the motion is not trivially a rigid translation
    assert float(jnp.std(y0.q_dot[3:-1])) > 0.01


@pytest.fixture(scope="module")
def mirrored_pair():
    """Default case (2B, autopilot) released with the line at +10 and -10 deg, 300 s."""
    cases = [case(f"initial.line_angle_deg={a}", t_end=300.0) for a in (10.0, -10.0)]
    traj, _ = run_batch(cases)
    return traj


def test_port_starboard_mirror_symmetry(mirrored_pair):
    """Mirroring the start about the X axis mirrors the whole run (to 1e-6 of each signal's
    scale: the two adaptive step sequences are not bit-identical)."""
    ch = mirrored_pair.channels
    even = ["X1", "u1", "X2", "u2", "tension_tug", "tension_barge"]
    odd = ["Y1", "psi1", "v1", "r1", "delta1", "Y2", "psi2", "v2", "r2"]
    for k in even + odd:
        a, b = ch[k][0], ch[k][1]
        sign = 1.0 if k in even else -1.0
        scale = np.max(np.abs(a)) + 1e-12
        assert np.max(np.abs(a - sign * b)) < 1e-6 * scale, k
    assert np.max(np.abs(ch["psi2"][0])) > math.radians(20)  # the run is not trivially symmetric


@pytest.mark.slow  # 20 s; test_equations' straight-towing equilibrium check runs by default
def test_straight_towing_of_2Bs_stays_straight():
    c = case('barge.preset="2Bs"', "initial.line_angle_deg=0.0", t_end=300.0, save_dt=5.0)
    traj, _ = run_batch([c])
    ch = traj.channels
    for k in ("Y1", "Y2", "psi1", "psi2", "delta1", "v1", "v2"):
        assert np.max(np.abs(ch[k])) < 1e-9, k
    U = float(ttb.straight_towing_speed(c.system))
    assert np.max(np.abs(ch["u1"] / U - 1.0)) < 1e-8  # the equilibrium speed holds
