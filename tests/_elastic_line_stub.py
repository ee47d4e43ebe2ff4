"""TEMPORARY test-only stand-in for ``towjax.physics.towline_elastic`` (owned by the seed001line
helper) with the agreed call shape, so the yoon_kim_2012 system can be exercised before that file
lands. Installed into ``sys.modules`` only when the real module is missing. Lumped masses at the
element joints, tension-only axial springs with material damping, weight in water, quadratic drag.
"""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp


class ElasticLine(eqx.Module):
    unstretched_length: jnp.ndarray
    axial_stiffness: jnp.ndarray
    diameter: jnp.ndarray
    mass_per_length: jnp.ndarray
    breaking_load: jnp.ndarray
    damping_ratio: jnp.ndarray = eqx.field(default_factory=lambda: jnp.asarray(0.5))
    cd_normal: jnp.ndarray = eqx.field(default_factory=lambda: jnp.asarray(1.2))
    cd_tangential: jnp.ndarray = eqx.field(default_factory=lambda: jnp.asarray(0.01))
    ca_normal: jnp.ndarray = eqx.field(default_factory=lambda: jnp.asarray(1.0))
    water_density: jnp.ndarray = eqx.field(default_factory=lambda: jnp.asarray(1025.0))
    gravity: jnp.ndarray = eqx.field(default_factory=lambda: jnp.asarray(9.80665))
    n_elements: int = eqx.field(static=True, default=11)


class LineRates(eqx.Module):
    node_position_dot: jnp.ndarray
    node_velocity_dot: jnp.ndarray
    force_on_end_a: jnp.ndarray
    force_on_end_b: jnp.ndarray
    tension: jnp.ndarray


def _node_mass(line):
    l0 = line.unstretched_length / line.n_elements
    return line.mass_per_length * l0


def line_derivatives(line, node_position, node_velocity, end_a_position, end_a_velocity, end_b_position,
                     end_b_velocity, current_velocity, parted=False):  # fmt: skip
    pos = jnp.concatenate([end_a_position[None], node_position, end_b_position[None]])
    vel = jnp.concatenate([end_a_velocity[None], node_velocity, end_b_velocity[None]])
    seg = pos[1:] - pos[:-1]
    length = jnp.sqrt(jnp.sum(seg * seg, axis=-1) + 1e-12)
    e = seg / length[:, None]
    l0 = line.unstretched_length / line.n_elements
    k = line.axial_stiffness / l0
    m = _node_mass(line)
    c = 2.0 * line.damping_ratio * jnp.sqrt(k * m)
    rate = jnp.sum((vel[1:] - vel[:-1]) * e, axis=-1)
    tension = jnp.where(length > l0, jnp.maximum(k * (length - l0) + c * rate, 0.0), 0.0)
    if parted:
        tension = jnp.zeros_like(tension)
    f_seg = tension[:, None] * e  # pulls node j towards j+1 for the element between them
    area = jnp.pi * line.diameter**2 / 4.0
    depth = node_position[:, 2]
    submerged = jnp.clip(depth / line.diameter + 0.5, 0.0, 1.0)
    weight = line.mass_per_length * l0 * line.gravity - submerged * line.water_density * area * l0 * line.gravity
    rel = node_velocity - current_velocity
    drag = -0.5 * line.water_density * line.diameter * l0 * line.cd_normal * submerged[:, None] * rel * jnp.sqrt(
        jnp.sum(rel * rel, axis=-1, keepdims=True) + 1e-8)
    force = f_seg[1:] - f_seg[:-1] + drag
    force = force.at[:, 2].add(weight)
    mass = m + submerged * line.ca_normal * line.water_density * area * l0
    acc = force / mass[:, None]
    return LineRates(node_position_dot=node_velocity, node_velocity_dot=acc, force_on_end_a=f_seg[0],
                     force_on_end_b=-f_seg[-1], tension=tension)


def initial_nodes(line, end_a_position, end_b_position):
    s = jnp.linspace(0.0, 1.0, line.n_elements + 1)[1:-1, None]
    pos = end_a_position[None] + s * (end_b_position - end_a_position)[None]
    return pos, jnp.zeros_like(pos)


def stable_time_step(line):
    l0 = line.unstretched_length / line.n_elements
    k = line.axial_stiffness / l0
    m = _node_mass(line)
    return 0.5 * 2.0 / (2.0 * jnp.sqrt(k / m))
