"""The towed barge's main line (``physics.towline_spring``): the massless spring and the same line
with a weight, hung as a quasi-static elastic catenary (``catenary_force``, EA = k l_0).

The catenary is checked against MoorPy's quasi-static solver (an independent code, the FAST v7
catenary), against the line's weight balance, against the spring it tends to as the weight goes
to zero, and its gradient against central differences.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from towjax.physics.towline_spring import SpringLine, catenary_force, catenary_span, spring_force

# seed 002's line at model scale (1:50): 7.347 N/m, 1 L = 1.219 m of barge 1B (bridle_towline_cfd.toml)
LINE = SpringLine(stiffness=jnp.asarray(7.347), length=jnp.asarray(1.219), damping=jnp.asarray(0.0))
FORCE = jax.jit(catenary_force)
# (span X [m], end b's depth below end a [m], weight [N/m]): taut and level, sagging with b lower,
# slack with b higher, and a near-weightless taut line
GEOMETRIES = [(1.30, 0.0, 0.5), (1.10, 0.2, 0.5), (0.80, -0.1, 0.5), (1.30, 0.0, 0.05), (1.10, 0.2, 0.05),
              (1.25, 0.05, 1e-4)]  # fmt: skip


@pytest.mark.parametrize(("span", "depth", "weight"), GEOMETRIES)
def test_catenary_against_moorpy(span, depth, weight):
    """End b's horizontal and vertical loads equal MoorPy's to 1e-7 of the tension (the same
    equations, both solved to convergence; observed <= 6e-9, MoorPy's own tolerance). MoorPy's end
    A is the lower end (our b, the barge), its end B ``depth`` above it (our a, the tug)."""
    moorpy = pytest.importorskip("moorpy")
    force, tension = FORCE(LINE, weight, jnp.array([span, 0.0, 0.0]), jnp.array([0.0, 0.0, depth]))
    fah, fav, _, _, _ = moorpy.catenary(span, depth, float(LINE.length), float(LINE.stiffness * LINE.length), weight,
                                        CB=-1000.0, Tol=1e-12, MaxIter=200)  # fmt: skip
    scale = float(tension)
    assert abs(float(force[0]) - fah) < 1e-7 * scale  # pulled towards the tug (+x)
    assert abs(float(force[1])) < 1e-12 * scale
    assert abs(float(force[2]) - (-fav)) < 1e-7 * scale  # MoorPy's fAV < 0 is down; NED z is down
    assert float(tension) == pytest.approx(np.hypot(fah, fav), rel=1e-7)


def test_ends_carry_the_line_weight_and_horizontal_balance():
    """The line is massless in inertia but weighs w_s L: the forces on its two ends sum to its
    weight straight down (1e-12 relative: exact algebra), in any direction of the span."""
    w = 0.3
    p_a, p_b = jnp.array([0.9, 0.6, -0.05]), jnp.array([0.0, 0.0, 0.1])
    f_b, _ = FORCE(LINE, w, p_a, p_b)
    f_a, _ = FORCE(LINE, w, p_b, p_a)  # the same line seen from the other end
    total = np.asarray(f_a + f_b)
    assert np.allclose(total, [0.0, 0.0, w * float(LINE.length)], atol=1e-12 * float(jnp.linalg.norm(f_b)))
    assert float(f_b[0]) * 0.6 == pytest.approx(float(f_b[1]) * 0.9, rel=1e-12)  # along the span


def test_weightless_limit_is_the_spring():
    """As w_s -> 0 a taut catenary is the straight spring: at 1e-6 N/m (line weight 1.2e-6 N against
    a 0.3 N pull) the force is the spring's to 1e-5 of the tension (the sag's vertical component,
    w_s L / 2, is 2e-6 of it)."""
    p_a, p_b = jnp.array([1.25, 0.02, -0.03]), jnp.array([0.0, 0.0, 0.01])
    f_c, t_c = FORCE(LINE, 1e-6, p_a, p_b)
    f_s, t_s = spring_force(LINE, p_a, p_b)
    assert np.allclose(np.asarray(f_c), np.asarray(f_s), atol=1e-5 * float(t_s))
    assert float(t_c) == pytest.approx(float(t_s), rel=1e-5)


def test_steady_span_carries_the_pull():
    """``catenary_span`` places the ends so that the line carries the horizontal tension it was
    asked for: the force at that span has H within 1e-9 relative (two Newton solves of the same
    equations)."""
    for pull, rise in ((0.56, 0.0), (0.56, 0.04), (0.05, -0.03)):
        span = catenary_span(LINE, 0.2, pull, rise)
        force, _ = FORCE(LINE, 0.2, jnp.array([float(span), 0.0, 0.0]), jnp.array([0.0, 0.0, -rise]))
        assert float(force[0]) == pytest.approx(pull, rel=1e-9), (pull, rise)


def test_gradient_against_central_differences():
    """d F_b / d(weight, end b's position) through the Newton solve (the implicit-function step)
    against central differences of step 1e-6, to 1e-6 relative (observed ~1e-9)."""

    def load(params: jax.Array) -> jax.Array:
        w, x, z = params
        f, t = catenary_force(LINE, w, jnp.array([1.2, 0.0, 0.0]), jnp.stack([x, 0.0 * x, z]))
        return jnp.stack([f[0], f[2], t])

    p = jnp.array([0.2, 0.05, 0.02])
    jac = np.asarray(jax.jacfwd(load)(p))
    h = 1e-6
    fd = np.stack([(np.asarray(load(p.at[i].add(h))) - np.asarray(load(p.at[i].add(-h)))) / (2 * h) for i in range(3)],
                  axis=1)  # fmt: skip
    assert np.allclose(jac, fd, rtol=1e-6, atol=1e-6 * np.abs(fd).max())
