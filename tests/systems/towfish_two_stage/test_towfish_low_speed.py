"""The towfish's low-speed stability (issue 24, docs/towfish_low_speed.md): the linearised steady
tow of ``towjax.systems.towfish_two_stage.diagnosis``.

The finding: the spring-damper pigtail carried no drag of its own, so the chord from the nose to
the depressor took the direction of the towfish's pull (75 deg steep at 1 m/s, trimmed) and the
towfish swung about the depressor on it, surging, with no damping but its own drag; the lift of
its fins, tilted by the attitude the swing drives, fed the swing, and at 1 m/s it grew
(+0.028 +- 0.072i 1/s trimmed, +0.007 +- 0.049i passive). With the cable's normal drag lumped
at the pigtail's ends (C_dn d l / 2 each, the main catenary's rule; Irvine's end slopes of a
cable under a normal load) the chord streams behind the depressor and every mode decays at 1, 2
and 3 m/s, as with the elastic lumped-mass pigtail, which resolves the cable's drag along it.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from jax.flatten_util import ravel_pytree

from towjax.systems.towfish_two_stage import build
from towjax.systems.towfish_two_stage import diagnosis as dg


def _system(speed: float, free: str, **pigtail):
    cfg = build.merged({"tow": {"speed_mps": speed}, "controller": {"feedback": free == "planes"},
                        "pigtail": pigtail})  # fmt: skip
    return build.parameters(cfg)


@pytest.mark.slow
def test_the_split_vector_field_is_the_models():
    """``scaled_vector_field`` with every scale 1 is the model's vector field with the planes held
    (feedback off), at a state off the equilibrium (the static solve's first guess, moving), to
    round-off; each force scaled by 0 is missing from it (the pigtail drag's scale changes the
    towfish's and the depressor's accelerations). Fails if the diagnosis's split of the forces
    drifts from the model."""
    system = build.calm(_system(1.0, "attitude"))
    held = eqx.tree_at(lambda s: s.controller.feedback, system, jnp.zeros(()))
    y = build._state(held, jnp.asarray(build._guess(held)), "attitude")
    y = {**y, "fish": {**y["fish"], "omega": jnp.array([0.01, -0.02, 0.03])}}
    f_model = ravel_pytree(held.vector_field(0.0, y))[0]
    f_split = ravel_pytree(dg.scaled_vector_field(held, 0.0, y, {}))[0]
    np.testing.assert_allclose(f_split, f_model, rtol=1e-12, atol=1e-12)
    no_drag = ravel_pytree(dg.scaled_vector_field(held, 0.0, y, {"pigtail_drag": 0.0}))[0]
    assert float(jnp.max(jnp.abs(no_drag - f_model))) > 1e-3


@pytest.fixture(scope="module")
def before():
    """The trimmed tow at 1 m/s without the pigtail's drag (``pigtail.normal_drag = 0``)."""
    system = _system(1.0, "planes", normal_drag=0.0)
    lin = dg.linearise(system, "planes")
    return system, lin, dg.steady_tow(system, "planes")[1]


@pytest.mark.slow
def test_without_the_pigtails_drag_the_1_mps_swing_grows_fed_by_the_fins_lift(before):
    """Without the cable's drag the trimmed tow at 1 m/s has the growing swing of docs
    (+0.0278 +- 0.0724i 1/s, measured; 1e-3 absolute: the same Jacobian as
    test_towfish_pigtail's former test), a translation of the towfish (its surge the largest
    component, attitude under a tenth); the eigenvalue shares of the forces sum to it (1e-10:
    exact by construction, A = A_0 + sum A_k); the fins' lift puts power into it, the hull's drag
    takes it out, and the pigtail drag does nothing (its scale is 0)."""
    _, lin, held = before
    lam = complex(lin.eigenvalues[0])
    assert lam.real == pytest.approx(0.0278, abs=1e-3) and abs(lam.imag) == pytest.approx(0.0724, abs=1e-3)
    shape = dict(dg.mode_shape(lin, 0, 40))
    assert max(shape, key=shape.get) == "fish.position[0]"
    assert max(shape[f"fish.euler[{i}]"] for i in range(3)) < 0.1
    shares = dg.eigenvalue_shares(lin, 0)
    assert abs(sum(shares.values()) - lam) < 1e-10
    power = dg.energy_flow(held, lin, 0)
    fins = sum(power[k] for k in ("fin_starboard", "fin_port", "fin_upper", "fin_lower"))
    assert fins > 0.5 * lam.real and power["hull_drag"] < -0.5 * lam.real
    assert power["pigtail_drag"] == 0.0


@pytest.mark.slow
@pytest.mark.parametrize("drag_fraction", [0.2, 1.0])
def test_the_cables_drag_damps_the_swing_from_a_fifth_of_its_size(drag_fraction):
    """With the lumped drag area (C_dn d l / 2 = 0.51 m^2 at 50 m) or a fifth of it (the margin
    the lumping's rigid-chord velocity profile may overstate it by: docs), every mode of the
    trimmed 1 m/s tow decays (measured: least stable -0.0202 and -0.0203 1/s, the depressor's
    pendulum; the threshold is near 0.02 m^2, 4 % of the lumped value)."""
    system = _system(1.0, "planes")
    area = system.tow.pigtail_drag_area
    assert float(area) == pytest.approx(0.5 * 1.2 * 0.017 * 50.0)
    system = eqx.tree_at(lambda s: s.tow.pigtail_drag_area, system, drag_fraction * area)
    lin = dg.linearise(system, "planes")
    assert lin.eigenvalues[0].real < -0.01


@pytest.mark.slow
def test_the_elastic_pigtail_tow_is_stable_at_1_mps():
    """The independent check: the elastic lumped-mass pigtail (5 elements, its drag, sag and added
    mass along the line, no lumping to the ends) linearised about its own trim at 1 m/s with the
    planes held: every mode decays (measured: least stable -0.019 1/s, real; the oscillatory
    ones -0.099 +- 0.173i and below)."""
    system = build.calm(_system(1.0, "planes", model="elastic", elements=5))
    y, res = build.static_equilibrium(system, "planes")
    assert res < 1e-8
    held = eqx.tree_at(lambda s: s.controller.feedback, system, jnp.zeros(()))
    x0, unravel = ravel_pytree(jax.tree.map(jnp.asarray, y))
    A = jax.jit(jax.jacfwd(lambda x: ravel_pytree(held.vector_field(0.0, unravel(x)))[0]))(x0)
    ev = np.linalg.eigvals(np.asarray(A))
    ev = ev[np.abs(ev) > 1e-9]
    assert ev.real.max() < -0.01
