"""Elastic multi-element towline in 3-D: the lumped-mass formulation of MoorDyn (Hall & Goupee 2015).

The seed (Yoon & Kim 2012, section 2.2) models the towline as N rigid cylinders, each moving in
5 DOF (no roll) and joined at their ends by spring-dampers. This module uses MoorDyn's lumped-mass
form of the same physics instead: the line is N straight elastic segments ("elements") joining
N + 1 point masses (nodes), node 0 on end body a (e.g. the tug's tow point) and node N on end body
b (the barge's); the N - 1 interior nodes carry the line's dynamics. What changes (see
``docs/towline_elastic.md``): the elements' rotational inertia and the distributed rotary added
mass are neglected (each element's mass and its fluid loads are lumped half and half on its two
nodes); the joints are exact (a node is shared by its two segments), so the seed's transverse joint
springs and dampers have no counterpart; there is no bending stiffness (as in the seed, whose joints
carry no moment). Degrees of freedom: 3 (N - 1) positions instead of 5 N.

Frames and units: earth frame X north, Y east, Z DOWN, mean free surface at Z = 0 (the project's
convention; MoorDyn's z is up). SI throughout. Segment j (j = 0..N-1) joins node j to node j + 1,
unstretched length l = L / N.

Per segment (MoorDyn ``Line::getStateDeriv``):

    stretched length  l_s = |r_{j+1} - r_j|,  unit vector q_j = (r_{j+1} - r_j) / l_s
    strain eps = l_s / l - 1,   strain rate  eps_dot = q_j . (v_{j+1} - v_j) / l
    axial force  T_j = max(EA eps + BA eps_dot, 0)  if eps > 0,  else 0    (tension only)
    BA = zeta l sqrt(EA w)   [N s]   (MoorDyn's "negative BA = damping ratio" rule, w = mass/length)

The seed's material damping is a "standard damping ratio" 0.5 in the element's x (axial) and y
directions, the transverse coefficient a tenth of the axial one. Mapping used here: the axial
ratio zeta = ``damping_ratio`` enters BA as above (exactly MoorDyn's rule, so a MoorDyn input with
BA = -zeta is the same line); the transverse joint damping has no counterpart (exact joints).
Unlike MoorDyn, the damping force is not applied to a slack segment and the total may not push
(a rope cannot be compressed); both codes agree wherever the line is taut.

Per node i, with L_i the unstretched length lumped on it (l for interior nodes, l / 2 at the
ends), m_i = w L_i, hydrodynamic volume V_i = pi d^2 / 4 L_i, buoyant volume
Vb_i = pi d_b^2 / 4 L_i (d_b = ``volume_diameter``, see below), submerged fraction f_i and node
tangent q_i (unit vector from node i - 1 to i + 1; at the ends that of the end segment):

    weight and buoyancy  W_i = (m_i - rho f_i Vb_i) g e_Z
    relative flow  u = U(r_i) - v_i,  u_t = (u . q_i) q_i,  u_n = u - u_t
    drag  D_i = 1/2 rho f_i L_i (Cdn d |u_n| u_n + Cdt pi d |u_t| u_t)
    mass  M_i = m_i I + rho f_i V_i (Can (I - q_i q_i^T) + Cat q_i q_i^T)
    M_i a_i = T_i q_i - T_{i-1} q_{i-1} + W_i + D_i

(MoorDyn's equations; its Froude-Krylov term is zero in a steady current and left out.) M_i is
inverted in closed form: M_i^-1 = (I - q q^T) / (m_i + rho f_i V_i Can) + q q^T / (m_i + rho f_i V_i Cat).

The part of the line in air: f_i is a smooth (C1) per-node switch of the node's depth Z_i,
f = s^2 (3 - 2 s) with s = clip(Z_i / d + 1/2, 0, 1), i.e. it goes from 0 to 1 while the node
crosses the surface over one line diameter (MoorDyn computes a per-segment submerged fraction;
both are 1 for a submerged line). In air there is no buoyancy, no drag and no added mass; the
weight always acts. No water-entry impact force (the seed's impact term) is modelled.

Diameter and mass: the seed's line (d = 0.05 m, 1.725 kg/m in air) is lighter than the water it
would displace as a solid 0.05 m cylinder and would float. ``diameter`` is the hydrodynamic
(drag, added mass) diameter; ``volume_diameter`` the volume-equivalent diameter for buoyancy
(the default preset uses the polyester-rope value 0.040 m, submerged weight 0.44 kg/m; MoorDyn
comparisons set it equal to ``diameter``).

Forces on the end bodies: ``force_on_end_a`` = T_0 q_0 + W_0 + D_0 and ``force_on_end_b`` =
-T_{N-1} q_{N-1} + W_N + D_N, the force the line exerts on each end body including the weight,
buoyancy and drag of the half-element lumped on the end node; its inertia (m_0 = w l / 2) is not
passed on (a few kg against a ship's mass).

Breaking: ``breaking_load`` [N] is a leaf; ``breaking_state`` / ``first_break`` flag a tension above
it per case with the time and the element; ``parted`` (a bool or 0/1 array, per case) zeroes every
segment tension, so a run can go on with the line parted (the nodes then sink and drift freely).

Shapes: one case per call (interior nodes (N - 1, 3), ends (3,), leaves scalar), or a batch by
broadcasting over trailing case axes: leaves of shape (B,), nodes (N - 1, 3, B), ends (3,) or
(3, B), current (3,) or (3, B); outputs then carry the same trailing B. ``jax.vmap`` over the leaves
and states works as well (the benchmark vmaps chunks of cases). The statics (``elastic_catenary``,
``discrete_catenary``, ``static_nodes``) take one case (vmap them). All functions work under
``jit``, ``vmap`` and ``grad``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, NamedTuple

import equinox as eqx
import jax
import jax.numpy as jnp
from jax import Array
from jax.typing import ArrayLike

__all__ = [
    "ElasticLine",
    "LineRates",
    "line_derivatives",
    "initial_nodes",
    "static_nodes",
    "catenary_guess",
    "catenary_tensions",
    "catenary_xz",
    "elastic_catenary",
    "discrete_catenary",
    "stable_time_step",
    "simulate_prescribed_ends",
    "axial_frequencies",
    "line_energy",
    "validate_line",
    "LineError",
    "check_line",
    "breaking_state",
    "first_break",
    "segment_damping",
    "yoon_kim_2012_line",
]

TONNE_FORCE: float = 1000.0 * 9.80665  # N per tonne-force (t)


def _arr(x: ArrayLike) -> Array:
    return jnp.asarray(x, dtype=float)


class ElasticLine(eqx.Module):
    """Parameters of an elastic multi-element line (module docstring for the equations).

    Every physical number is an array leaf (vmap, grad); only ``n_elements`` is static.

    - ``n_elements`` N [-]: number of elements (segments); N - 1 interior nodes.
    - ``unstretched_length`` L [m]; ``axial_stiffness`` EA [N]; ``diameter`` d [m] (drag, added mass);
      ``mass_per_length`` w [kg/m] in air; ``volume_diameter`` d_b [m] (buoyancy; default d).
    - ``damping_ratio`` zeta [-]: axial material damping, BA = zeta l sqrt(EA w).
    - ``normal_drag`` Cdn, ``tangential_drag`` Cdt, ``normal_added_mass`` Can,
      ``tangential_added_mass`` Cat [-] (MoorDyn's coefficients; Cdt on the area pi d L_i).
    - ``water_density`` rho [kg/m^3]; ``gravity`` g [m/s^2]; ``breaking_load`` [N].
    """

    n_elements: int = eqx.field(static=True)
    unstretched_length: Array = eqx.field(converter=_arr)
    axial_stiffness: Array = eqx.field(converter=_arr)
    diameter: Array = eqx.field(converter=_arr)
    mass_per_length: Array = eqx.field(converter=_arr)
    volume_diameter: Array = eqx.field(converter=_arr)
    damping_ratio: Array = eqx.field(converter=_arr)
    normal_drag: Array = eqx.field(converter=_arr)
    tangential_drag: Array = eqx.field(converter=_arr)
    normal_added_mass: Array = eqx.field(converter=_arr)
    tangential_added_mass: Array = eqx.field(converter=_arr)
    water_density: Array = eqx.field(converter=_arr)
    gravity: Array = eqx.field(converter=_arr)
    breaking_load: Array = eqx.field(converter=_arr)

    def __init__(
        self,
        n_elements: int,
        unstretched_length: ArrayLike,
        axial_stiffness: ArrayLike,
        diameter: ArrayLike,
        mass_per_length: ArrayLike,
        volume_diameter: ArrayLike | None = None,
        damping_ratio: ArrayLike = 0.5,
        normal_drag: ArrayLike = 1.2,
        tangential_drag: ArrayLike = 0.008,
        normal_added_mass: ArrayLike = 1.0,
        tangential_added_mass: ArrayLike = 0.0,
        water_density: ArrayLike = 1025.0,
        gravity: ArrayLike = 9.80665,
        breaking_load: ArrayLike = 16.0 * TONNE_FORCE,
    ):
        self.n_elements = int(n_elements)
        self.unstretched_length = unstretched_length
        self.axial_stiffness = axial_stiffness
        self.diameter = diameter
        self.mass_per_length = mass_per_length
        self.volume_diameter = diameter if volume_diameter is None else volume_diameter
        self.damping_ratio = damping_ratio
        self.normal_drag = normal_drag
        self.tangential_drag = tangential_drag
        self.normal_added_mass = normal_added_mass
        self.tangential_added_mass = tangential_added_mass
        self.water_density = water_density
        self.gravity = gravity
        self.breaking_load = breaking_load

    @property
    def element_length(self) -> Array:
        """Unstretched element length l = L / N [m]."""
        return self.unstretched_length / self.n_elements


# the seed's line (Yoon & Kim 2012, Table 2 and section 2.2), copied from
# ../shared/reference/yoon_kim_2012.toml [towline]; the choices the seed leaves open are marked
YOON_KIM_2012_LINE: dict[str, float] = {
    "unstretched_length": 115.0,  # m, Table 2
    "diameter": 0.05,  # m, Table 2 (hydrodynamic diameter: drag, added mass)
    "mass_per_length": 1.725,  # kg/m, Table 2 "1.725 kgf/m" read as mass in air
    # assumption: volume-equivalent diameter of a polyester rope (1380 kg/m^3) of that mass, so the
    # line sinks (submerged weight 0.44 kg/m) as the seed's figures show
    "volume_diameter": 0.040,
    # assumption: the seed gives no stiffness; EA such that the breaking load (16 t) is reached at
    # 10 % strain (fibre rope: polyester/nylon break at 10-20 %)
    "axial_stiffness": 16.0 * TONNE_FORCE / 0.10,
    "damping_ratio": 0.5,  # section 2.2, axial ("x") standard damping ratio
    "normal_drag": 1.2,  # assumption: circular cylinder, subcritical
    "tangential_drag": 0.008,  # assumption: MoorDyn's guideline for rope
    "normal_added_mass": 1.0,  # section 2.2: full cylinder of the enclosed fluid's density
    "tangential_added_mass": 0.0,  # section 2.2: "x-directional added mass is assumed as zero"
    "breaking_load": 16.0 * TONNE_FORCE,  # Table 2, maximum tensile 16 t
}


def yoon_kim_2012_line(n_elements: int = 11, **changes: ArrayLike) -> ElasticLine:
    """The towline of seed 001 (Yoon & Kim 2012; 11 elements of 10.45 m in the paper) with
    ``changes`` (field -> value) applied; ``YOON_KIM_2012_LINE`` lists the values and sources."""
    return ElasticLine(n_elements=n_elements, **{**YOON_KIM_2012_LINE, **changes})


class LineRates(NamedTuple):
    """What ``line_derivatives`` returns (earth frame, Z down, SI).

    - ``node_position_dot`` (N - 1, 3) [m/s], ``node_velocity_dot`` (N - 1, 3) [m/s^2]: the
      interior nodes' state derivatives;
    - ``force_on_end_a``, ``force_on_end_b`` (3,) [N]: the force the line exerts on each end body;
    - ``tension`` (N,) [N]: each segment's axial force (>= 0), element 0 at end a.
    """

    node_position_dot: Array
    node_velocity_dot: Array
    force_on_end_a: Array
    force_on_end_b: Array
    tension: Array


def _norm(x: Array) -> Array:
    """|x| along the component axis (axis 1 of (nodes, 3, *cases)), with a zero (not NaN) gradient at 0."""
    s = jnp.sum(x * x, axis=1)
    pos = s > 0.0
    return jnp.where(pos, jnp.sqrt(jnp.where(pos, s, 1.0)), 0.0)


def segment_damping(line: ElasticLine) -> Array:
    """BA = zeta l sqrt(EA w) [N s]: the axial damping coefficient (force per unit strain rate)."""
    return line.damping_ratio * line.element_length * jnp.sqrt(line.axial_stiffness * line.mass_per_length)


def _lumped_lengths(line: ElasticLine) -> Array:
    """Unstretched length lumped on each node, (N + 1,): l/2 at the ends, l inside."""
    n = line.n_elements
    half = jnp.full((n + 1,), 1.0).at[0].set(0.5).at[n].set(0.5)
    el = line.element_length
    return jnp.expand_dims(half, tuple(range(1, 1 + jnp.ndim(el)))) * el  # (N + 1, *cases)


def _submerged_fraction(line: ElasticLine, z: Array) -> Array:
    """Smooth per-node submerged fraction f(Z) in [0, 1] (module docstring)."""
    s = jnp.clip(z / line.diameter + 0.5, 0.0, 1.0)
    return s * s * (3.0 - 2.0 * s)


def _current_at(current_velocity: ArrayLike | Callable[[Array], Array], r: Array) -> Array:
    if callable(current_velocity):
        return jnp.broadcast_to(current_velocity(r), r.shape)
    u = jnp.asarray(current_velocity, dtype=r.dtype)
    if u.ndim >= 1:  # (3, *cases) or (3,): the component axis first, after the node axis
        u = u.reshape(u.shape + (1,) * (r.ndim - 1 - u.ndim))
    return jnp.broadcast_to(u, r.shape)


def _segment_tension(line: ElasticLine, r: Array, v: Array, parted: ArrayLike) -> tuple[Array, Array]:
    """(tension (N,), unit vectors q (N, 3)) of the segments for all nodes r, v (N + 1, 3)."""
    d = r[1:] - r[:-1]
    ls = _norm(d)
    q = d / jnp.where(ls > 0.0, ls, 1.0)[:, None]
    l0 = line.element_length
    strain = ls / l0 - 1.0
    strain_rate = jnp.sum(q * (v[1:] - v[:-1]), axis=1) / l0
    axial = line.axial_stiffness * strain + segment_damping(line) * strain_rate
    tension = jnp.where(strain > 0.0, jnp.maximum(axial, 0.0), 0.0)
    tension = tension * (1.0 - jnp.asarray(parted, dtype=tension.dtype))
    return tension, q


def _node_tangents(r: Array, q_seg: Array) -> Array:
    """Unit tangent at each node (N + 1, 3): from node i - 1 to i + 1 inside, the end segment's at the ends."""
    inner = r[2:] - r[:-2]
    inner = inner / jnp.maximum(_norm(inner), 1e-300)[:, None]
    return jnp.concatenate([q_seg[:1], inner, q_seg[-1:]], axis=0)


def _node_loads(line: ElasticLine, r: Array, v: Array, current: Array, q_node: Array) -> tuple[Array, Array, Array]:
    """(external force W + D (N + 1, 3), inverse-mass scalars (normal, tangential) (N + 1,) each)."""
    Li = _lumped_lengths(line)
    f = _submerged_fraction(line, r[:, 2])
    rho, g, d = line.water_density, line.gravity, line.diameter
    m = line.mass_per_length * Li
    vb = jnp.pi / 4.0 * line.volume_diameter**2 * Li
    vh = jnp.pi / 4.0 * d**2 * Li
    weight = (m - rho * f * vb) * g
    u = current - v
    ut = jnp.sum(u * q_node, axis=1, keepdims=True) * q_node
    un = u - ut
    k = 0.5 * rho * f * Li
    drag = k[:, None] * (
        line.normal_drag * d * _norm(un)[:, None] * un + line.tangential_drag * jnp.pi * d * _norm(ut)[:, None] * ut
    )
    ext = drag.at[:, 2].add(weight)
    mass_n = m + rho * f * vh * line.normal_added_mass
    mass_t = m + rho * f * vh * line.tangential_added_mass
    return ext, mass_n, mass_t


def _all_nodes(node_position: Array, end_a: Array, end_b: Array) -> Array:
    """(N + 1, 3, *cases): the ends (3,) or (3, *cases) around the interior nodes (N - 1, 3, *cases)."""
    node_position = jnp.asarray(node_position)
    shape = node_position.shape[1:]

    def end(e: Array) -> Array:
        e = jnp.asarray(e, dtype=node_position.dtype)
        return jnp.broadcast_to(e.reshape(e.shape + (1,) * (len(shape) - e.ndim)), shape)[None]

    return jnp.concatenate([end(end_a), node_position, end(end_b)], axis=0)


def _node_forces(
    line: ElasticLine, r: Array, v: Array, current_velocity: ArrayLike | Callable[[Array], Array], parted: ArrayLike
) -> tuple[Array, Array, Array, Array, Array]:
    """(net force on every node (N + 1, 3), tension (N,), node tangents (N + 1, 3), normal and
    tangential node masses (N + 1,)) for all nodes r, v (N + 1, 3)."""
    tension, q_seg = _segment_tension(line, r, v, parted)
    q_node = _node_tangents(r, q_seg)
    ext, mass_n, mass_t = _node_loads(line, r, v, _current_at(current_velocity, r), q_node)
    tq = tension[:, None] * q_seg  # force of segment j on node j (towards j + 1)
    internal = jnp.concatenate([tq[:1], tq[1:] - tq[:-1], -tq[-1:]], axis=0)
    return internal + ext, tension, q_node, mass_n, mass_t


def line_derivatives(
    line: ElasticLine,
    node_position: Array,
    node_velocity: Array,
    end_a_position: Array,
    end_a_velocity: Array,
    end_b_position: Array,
    end_b_velocity: Array,
    current_velocity: ArrayLike | Callable[[Array], Array] = 0.0,
    parted: ArrayLike = False,
) -> LineRates:
    """State derivatives of the interior nodes and the end forces (module docstring, MoorDyn's
    lumped-mass equations).

    ``node_position``, ``node_velocity`` (N - 1, 3) [m, m/s] interior nodes, earth frame (Z down);
    ``end_*_position``, ``end_*_velocity`` (3,) the prescribed end points (tow points); end a is
    node 0. ``current_velocity`` [m/s]: (3,) uniform, or a callable of positions (N + 1, 3) ->
    (N + 1, 3). ``parted``: True / 1 zeroes every tension. Returns ``LineRates``.
    """
    r = _all_nodes(node_position, end_a_position, end_b_position)
    v = _all_nodes(node_velocity, end_a_velocity, end_b_velocity)
    force, tension, q_node, mass_n, mass_t = _node_forces(line, r, v, current_velocity, parted)
    fi, qi = force[1:-1], q_node[1:-1]
    ft = jnp.sum(fi * qi, axis=1, keepdims=True) * qi
    acc = (fi - ft) / mass_n[1:-1, None] + ft / mass_t[1:-1, None]
    return LineRates(
        node_position_dot=jnp.asarray(node_velocity),
        node_velocity_dot=acc,
        force_on_end_a=force[0],
        force_on_end_b=force[-1],
        tension=tension,
    )


def line_energy(
    line: ElasticLine, node_position: Array, node_velocity: Array, end_a_position: Array, end_b_position: Array
) -> Array:
    """Mechanical energy [J] of the line with fixed ends: kinetic (node masses, no added mass) +
    elastic (EA / (2 l) (l_s - l)^2 per taut segment) + gravity and buoyancy (-(m_i - rho Vb_i) g Z_i,
    the node taken as fully submerged). Conserved when drag, added mass and damping are zero and the
    line stays submerged."""
    r = _all_nodes(node_position, end_a_position, end_b_position)
    Li = _lumped_lengths(line)
    m = line.mass_per_length * Li
    kinetic = 0.5 * jnp.sum(m[1:-1] * jnp.sum(node_velocity**2, axis=1), axis=0)
    ls = _norm(r[1:] - r[:-1])
    stretch = jnp.maximum(ls - line.element_length, 0.0)
    elastic = 0.5 * line.axial_stiffness / line.element_length * jnp.sum(stretch**2, axis=0)
    wet = m - line.water_density * jnp.pi / 4.0 * line.volume_diameter**2 * Li
    potential = -jnp.sum(wet * line.gravity * r[:, 2], axis=0)
    return kinetic + elastic + potential


# ---------------------------------------------------------------------------------------------
# statics: the elastic catenary and the lumped line's equilibrium


def submerged_weight_per_length(line: ElasticLine) -> Array:
    """w_s = (w - rho pi d_b^2 / 4) g [N/m], fully submerged."""
    return (line.mass_per_length - line.water_density * jnp.pi / 4.0 * line.volume_diameter**2) * line.gravity


def catenary_xz(H: Array, V0: Array, s: Array, ws: Array, EA: Array) -> tuple[Array, Array]:
    """Horizontal and upward coordinates (x, h) at arc length s of an elastic catenary hanging
    from end a with horizontal tension H and upward tension component V0 at a (Irvine 1981)."""
    Vs = V0 + ws * s
    x = H * s / EA + H / ws * (jnp.arcsinh(Vs / H) - jnp.arcsinh(V0 / H))
    h = (V0 * s + 0.5 * ws * s * s) / EA + H / ws * (jnp.sqrt(1.0 + (Vs / H) ** 2) - jnp.sqrt(1.0 + (V0 / H) ** 2))
    return x, h


def catenary_guess(span: Array, rise: Array, length: Array, weight: Array) -> Array:
    """The starting (log H, V0) of the catenary Newton (FAST's and MoorPy's guess, Jonkman 2007):
    ``span`` X and ``rise`` (end b above end a) [m], unstretched ``length`` L [m], submerged
    ``weight`` per length w_s [N/m]."""
    chord2 = span**2 + rise**2
    lam = jnp.where(
        length**2 > chord2,
        jnp.sqrt(jnp.maximum(3.0 * ((length**2 - rise**2) / jnp.maximum(span, 1e-9) ** 2 - 1.0), 1e-6)),
        0.2,
    )
    H0 = jnp.maximum(jnp.abs(weight * span / (2.0 * lam)), 1e-3 * jnp.abs(weight) * length + 1e-6)
    Vb0 = 0.5 * weight * (rise / jnp.tanh(lam) + length)
    return jnp.stack([jnp.log(H0), Vb0 - weight * length])


def catenary_tensions(
    length: Array, axial_stiffness: Array, weight: Array, span: Array, rise: Array, start: Array,
    iterations: int = 60,
) -> Array:  # fmt: skip
    """(H, V0) [N] of the elastic catenary (Irvine 1981; no seabed, one medium, no current) of
    unstretched ``length`` L [m], ``axial_stiffness`` EA [N] and submerged ``weight`` w_s [N/m]
    from end a to end b ``span`` X [m] away horizontally and ``rise`` [m] above it: H the
    horizontal tension, V0 the upward component of the tension at end a (the line's upward pull on
    end b is -(V0 + w_s L)). Newton on (log H, V0) from ``start`` ((log H, V0), e.g.
    ``catenary_guess``): ``iterations`` steps without derivatives, then one that carries them (its
    derivative is the implicit-function one, -J^-1 dr/dtheta at the root)."""

    def residual(p: Array) -> Array:
        x, h = catenary_xz(jnp.exp(p[0]), p[1], length, weight, axial_stiffness)
        return jnp.stack([x - span, h - rise])

    def step(_: int, p: Array) -> Array:
        return _newton_2x2(residual, p)

    p = step(0, jax.lax.stop_gradient(jax.lax.fori_loop(0, iterations, step, jax.lax.stop_gradient(start))))
    return jnp.stack([jnp.exp(p[0]), p[1]])


@eqx.filter_jit
def elastic_catenary(
    line: ElasticLine, end_a_position: Array, end_b_position: Array, iterations: int = 60
) -> tuple[Array, Array, Array]:
    """The continuous elastic catenary through both ends (no seabed, fully submerged, no current).

    Solves x(L) = X, h(L) = H_ab for the horizontal tension H and the vertical component V0 at end
    a (``catenary_tensions`` from ``catenary_guess``). Returns (positions of the N + 1 nodes
    at arc lengths j l along the unstretched line (N + 1, 3), tension magnitude at each node (N + 1,),
    (H, V0)). Needs a non-zero submerged weight.
    """
    a, b = jnp.asarray(end_a_position, dtype=float), jnp.asarray(end_b_position, dtype=float)
    d = b - a
    X = jnp.sqrt(d[0] ** 2 + d[1] ** 2)
    Zup = -d[2]
    L, EA = line.unstretched_length, line.axial_stiffness
    ws = submerged_weight_per_length(line)
    H, V0 = catenary_tensions(L, EA, ws, X, Zup, catenary_guess(X, Zup, L, ws), iterations)
    s = jnp.arange(line.n_elements + 1) * line.element_length
    x, h = catenary_xz(H, V0, s, ws, EA)
    e = jnp.where(X > 0, jnp.stack([d[0], d[1]]) / jnp.maximum(X, 1e-300), jnp.array([1.0, 0.0]))
    pos = a + jnp.stack([x * e[0], x * e[1], -h], axis=-1)
    tension = jnp.sqrt(H**2 + (V0 + ws * s) ** 2)
    return pos, tension, jnp.stack([H, V0])


@eqx.filter_jit
def discrete_catenary(
    line: ElasticLine, end_a_position: Array, end_b_position: Array, iterations: int = 40
) -> tuple[Array, Array]:
    """The exact still-water equilibrium of the lumped line (fully submerged, no current).

    Node j's submerged weight w_j = (m_j - rho Vb_j) g is carried by the segment tension vectors
    S_j = (H, V_j) in the vertical plane through the ends (H horizontal, V_j = V_0 + sum_{i<=j} w_i
    upward for the segment beyond node j), and segment j is l (1 + |S_j| / EA) S_j / |S_j| long.
    Newton on (log H, V_0) so that the segments end at end b, from the continuous elastic catenary.
    Returns (node positions (N + 1, 3), segment tensions (N,)).
    """
    a, b = jnp.asarray(end_a_position, dtype=float), jnp.asarray(end_b_position, dtype=float)
    d = b - a
    X = jnp.sqrt(d[0] ** 2 + d[1] ** 2)
    Zup = -d[2]
    Li = _lumped_lengths(line)
    wj = (line.mass_per_length - line.water_density * jnp.pi / 4.0 * line.volume_diameter**2) * Li * line.gravity
    EA, l0 = line.axial_stiffness, line.element_length
    HV = elastic_catenary(line, a, b)[2]
    p0 = jnp.stack([jnp.log(HV[0]), HV[1]])

    def segments(p: Array) -> tuple[Array, Array, Array]:
        H = jnp.exp(p[0])
        V = p[1] + jnp.cumsum(wj[:-1]) - wj[0]  # V_j for j = 0..N-1 (node 0's weight is on end a)
        T = jnp.sqrt(H**2 + V**2)
        stretch = l0 * (1.0 + T / EA) / T
        return H * stretch, V * stretch, T

    def residual(p: Array) -> Array:
        dx, dh, _ = segments(p)
        return jnp.stack([jnp.sum(dx) - X, jnp.sum(dh) - Zup])

    def step(_: int, p: Array) -> Array:
        return _newton_2x2(residual, p)

    # converge without derivatives, then one Newton step that carries them: its derivative is the
    # implicit-function one, -J^-1 dr/dtheta (r = 0 at the solution), at a fraction of the compile cost
    p = step(0, jax.lax.stop_gradient(jax.lax.fori_loop(0, iterations, step, jax.lax.stop_gradient(p0))))
    dx, dh, T = segments(p)
    x = jnp.concatenate([jnp.zeros(1), jnp.cumsum(dx)])
    h = jnp.concatenate([jnp.zeros(1), jnp.cumsum(dh)])
    e = jnp.where(X > 0, jnp.stack([d[0], d[1]]) / jnp.maximum(X, 1e-300), jnp.array([1.0, 0.0]))
    return a + jnp.stack([x * e[0], x * e[1], -h], axis=-1), T


def initial_nodes(
    line: ElasticLine, end_a_position: Array, end_b_position: Array, shape: str = "straight"
) -> tuple[Array, Array]:
    """Interior node positions and velocities (N - 1, 3) at rest between the two ends.

    ``shape``: "straight" (evenly along the chord; MoorDyn's fallback) or "catenary" (the lumped
    line's exact still-water equilibrium, ``discrete_catenary``; a start for ``static_nodes``).
    """
    a, b = jnp.asarray(end_a_position, dtype=float), jnp.asarray(end_b_position, dtype=float)
    n = line.n_elements
    if shape == "straight":
        frac = (jnp.arange(1, n) / n)[:, None]
        pos = a + frac * (b - a)
    elif shape == "catenary":
        pos = discrete_catenary(line, a, b)[0][1:-1]
    else:
        raise ValueError(f"initial_nodes: shape {shape!r} is not 'straight' or 'catenary'")
    return pos, jnp.zeros_like(pos)


@eqx.filter_jit
def static_nodes(
    line: ElasticLine,
    end_a_position: Array,
    end_b_position: Array,
    current_velocity: ArrayLike | Callable[[Array], Array] = 0.0,
    iterations: int = 30,
    start: Array | None = None,
) -> Array:
    """Equilibrium of the lumped line (N - 1, 3): Newton on the interior nodes' net forces (a dense
    3 (N - 1) Jacobian by forward differentiation), from ``start`` or ``discrete_catenary``. The
    ends are at rest; drag from ``current_velocity`` is included. Converges from the catenary start
    while every segment is taut; a slack segment has no stiffness (then relax dynamically instead).
    """
    a, b = jnp.asarray(end_a_position, dtype=float), jnp.asarray(end_b_position, dtype=float)
    x0 = initial_nodes(line, a, b, "catenary")[0] if start is None else jnp.asarray(start, dtype=float)

    def net(x: Array) -> Array:
        r = _all_nodes(x.reshape(-1, 3), a, b)
        return _node_forces(line, r, jnp.zeros_like(r), current_velocity, False)[0][1:-1].reshape(-1)

    def step(_: int, x: Array) -> Array:
        J = jax.jacfwd(net)(x)
        return x - jnp.linalg.solve(J, net(x))

    x = jax.lax.stop_gradient(jax.lax.fori_loop(0, iterations, step, jax.lax.stop_gradient(x0.reshape(-1))))
    return step(0, x).reshape(-1, 3)  # the last step carries the (implicit-function) derivatives


# ---------------------------------------------------------------------------------------------
# step size


def axial_frequencies(line: ElasticLine) -> Array:
    """Undamped natural frequencies [rad/s] of the linearised line's axial modes, (N - 1,), ascending.

    The taut line with both ends fixed, linearised about a straight state, is an axial chain of
    N - 1 equal masses m + rho V Cat (interior nodes) joined by N springs k = EA / l:
    omega_k = 2 sqrt(k / m) sin(k pi / (2 N)), k = 1..N-1. The fastest (k = N - 1) sets the step.
    """
    n = line.n_elements
    k = line.axial_stiffness / line.element_length
    l0 = line.element_length
    m = (
        line.mass_per_length * l0
        + line.water_density * jnp.pi / 4.0 * line.diameter**2 * l0 * line.tangential_added_mass
    )
    modes = jnp.expand_dims(jnp.arange(1, n), tuple(range(1, 1 + jnp.ndim(k))))  # (N - 1, *cases)
    return 2.0 * jnp.sqrt(k / m) * jnp.sin(modes * jnp.pi / (2.0 * n))


def _newton_2x2(residual: Callable[[Array], Array], p: Array) -> Array:
    """One Newton step on a 2-vector (the 2 x 2 Jacobian inverted in closed form)."""
    r = residual(p)
    J = jax.jacfwd(residual)(p)
    det = J[0, 0] * J[1, 1] - J[0, 1] * J[1, 0]
    dp = -jnp.stack([J[1, 1] * r[0] - J[0, 1] * r[1], -J[1, 0] * r[0] + J[0, 0] * r[1]]) / det
    return p + dp.at[0].set(jnp.clip(dp[0], -1.0, 1.0))


def _rk4_amplification(z: Array) -> Array:
    return jnp.abs(1.0 + z + z**2 / 2.0 + z**3 / 6.0 + z**4 / 24.0)


@eqx.filter_jit
def stable_time_step(line: ElasticLine, safety: float = 0.5, relative_speed: ArrayLike = 0.0) -> Array:
    """A fixed RK4 step [s] that is stable for the linearised line: ``safety`` times the largest step
    whose RK4 amplification |R(h lambda)| <= 1 for the fastest axial eigenvalue lambda and, when
    ``relative_speed`` |u| [m/s] is given, for the drag's linearised rate -rho Cdn d l |u| / m_n.

    The fastest axial mode, with the damping matrix proportional to the stiffness matrix
    (BA / EA times it): kappa = omega_max^2, lambda = -c kappa / 2 +- sqrt((c kappa / 2)^2 - kappa),
    c = BA / EA; the RK4 boundary along lambda's ray is found by bisection (60 halvings). For
    N = 1 (no interior node) the line has no dynamics and the step is infinite. The safety factor
    covers the nonlinear terms (stretch-dependent transverse stiffness, drag, the slack/taut switch).
    """
    n = line.n_elements
    if n < 2:
        return jnp.asarray(jnp.inf)
    kappa = axial_frequencies(line)[-1] ** 2
    c = segment_damping(line) / line.axial_stiffness
    re = -0.5 * c * kappa
    disc = (0.5 * c * kappa) ** 2 - kappa
    lam = jnp.where(disc < 0, re + 1j * jnp.sqrt(jnp.maximum(-disc, 0.0)), re - jnp.sqrt(jnp.maximum(disc, 0.0)))
    lam = lam.astype(complex)

    def largest(lam: Array) -> Array:
        hi0 = 3.0 / jnp.maximum(jnp.abs(lam), 1e-300)

        def body(_: int, lohi: tuple[Array, Array]) -> tuple[Array, Array]:
            lo, hi = lohi
            mid = 0.5 * (lo + hi)
            ok = _rk4_amplification(mid * lam) <= 1.0
            return jnp.where(ok, mid, lo), jnp.where(ok, hi, mid)

        return jax.lax.fori_loop(0, 60, body, (jnp.zeros_like(hi0), hi0))[0]

    h = largest(lam)
    l0 = line.element_length
    m_n = line.mass_per_length * l0 + line.water_density * jnp.pi / 4.0 * line.diameter**2 * l0 * line.normal_added_mass
    drag_rate = line.water_density * line.normal_drag * line.diameter * l0 * jnp.asarray(relative_speed) / m_n
    h_drag = jnp.where(drag_rate > 0, 2.785 / jnp.maximum(drag_rate, 1e-300), jnp.inf)
    return safety * jnp.minimum(h, h_drag)


def simulate_prescribed_ends(
    line: ElasticLine,
    node_position: Array,
    node_velocity: Array,
    end_motion: Callable[[Array], tuple[Array, Array, Array, Array]],
    dt: float,
    n_steps: int,
    *,
    current_velocity: ArrayLike | Callable[[Array], Array] = 0.0,
    every: int = 1,
    parted: ArrayLike = False,
) -> tuple[Array, Array, Array, Array]:
    """The line alone with prescribed end motions: fixed-step classical RK4 (``lax.scan``).

    ``end_motion(t) -> (end_a_position, end_a_velocity, end_b_position, end_b_velocity)``, each (3,);
    ``dt`` [s] (e.g. ``stable_time_step``), ``n_steps`` steps (static), a sample every ``every``
    steps. Returns (times (S,), tensions (S, N), final node positions and velocities (N - 1, 3)),
    S = n_steps // every, the first sample after ``every`` steps.
    """

    def rates(t: Array, x: Array, v: Array) -> LineRates:
        ra, va, rb, vb = end_motion(t)
        return line_derivatives(line, x, v, ra, va, rb, vb, current_velocity, parted)

    def rk4(carry: tuple[Array, Array, Array], _: Any) -> tuple[tuple[Array, Array, Array], None]:
        t, x, v = carry
        k1 = rates(t, x, v)
        k2 = rates(t + dt / 2, x + dt / 2 * k1.node_position_dot, v + dt / 2 * k1.node_velocity_dot)
        k3 = rates(t + dt / 2, x + dt / 2 * k2.node_position_dot, v + dt / 2 * k2.node_velocity_dot)
        k4 = rates(t + dt, x + dt * k3.node_position_dot, v + dt * k3.node_velocity_dot)
        x = x + dt / 6 * (
            k1.node_position_dot + 2 * k2.node_position_dot + 2 * k3.node_position_dot + k4.node_position_dot
        )
        v = v + dt / 6 * (
            k1.node_velocity_dot + 2 * k2.node_velocity_dot + 2 * k3.node_velocity_dot + k4.node_velocity_dot
        )
        return (t + dt, x, v), None

    def sample(carry: tuple[Array, Array, Array], _: Any) -> tuple[tuple[Array, Array, Array], tuple[Array, Array]]:
        carry = rk4(carry, None)[0] if every == 1 else jax.lax.scan(rk4, carry, None, length=every)[0]
        t, x, v = carry
        return carry, (t, rates(t, x, v).tension)

    t0 = jnp.zeros((), dtype=jnp.result_type(float))
    (t, x, v), (times, tension) = jax.lax.scan(
        sample, (t0, jnp.asarray(node_position), jnp.asarray(node_velocity)), None, length=n_steps // every
    )
    return times, tension, x, v


# ---------------------------------------------------------------------------------------------
# breaking load


def breaking_state(line: ElasticLine, tension: Array, parted: ArrayLike = False) -> Array:
    """The latched "parted" flag after a step: ``parted`` or any tension (N,) [N] above the
    breaking load. Use it in a system's discrete update so the run goes on with the line parted."""
    return jnp.logical_or(jnp.asarray(parted, dtype=bool), jnp.any(tension > line.breaking_load, axis=-1))


def first_break(line: ElasticLine, times: Array, tension: Array) -> tuple[Array, Array, Array, Array]:
    """Where a tension history first exceeds the breaking load, per case.

    ``times`` (T,) [s], ``tension`` (..., T, N) [N] (any leading case axes). Returns
    (exceeded (...,) bool, time [s] of the first exceedance (NaN if none), element index
    (0 = end a; -1 if none), the peak tension [N] over the history and the elements).
    """
    over = tension > line.breaking_load  # (..., T, N)
    any_t = jnp.any(over, axis=-1)  # (..., T)
    exceeded = jnp.any(any_t, axis=-1)
    k = jnp.argmax(any_t, axis=-1)
    t_first = jnp.where(exceeded, jnp.asarray(times)[k], jnp.nan)
    row = jnp.take_along_axis(over, k[..., None, None], axis=-2)[..., 0, :]
    element = jnp.where(exceeded, jnp.argmax(row, axis=-1), -1)
    return exceeded, t_first, element, jnp.max(tension, axis=(-2, -1))


# ---------------------------------------------------------------------------------------------
# input checks


def _show(arr: Any) -> str:
    return repr(float(arr)) if arr.size == 1 else repr(arr.tolist())


def validate_line(
    line: ElasticLine | dict[str, Any],
    path: str = "towline",
    end_a_position: ArrayLike | None = None,
    end_b_position: ArrayLike | None = None,
) -> list[tuple[str, str]]:
    """Every problem of a line's parameters as (dotted path, message) pairs, before any compiling:
    n_elements >= 1 (an integer), positive length, stiffness, diameters, mass per length, breaking
    load, water density and gravity; non-negative damping ratio and hydrodynamic coefficients;
    every value finite; with both end positions, an unstretched length shorter than their distance
    (the line would start stretched beyond its chord). Accepts an ``ElasticLine`` (concrete leaves)
    or a dict of its fields."""
    get = (lambda k: line.get(k)) if isinstance(line, dict) else (lambda k: getattr(line, k, None))
    errors: list[tuple[str, str]] = []
    n = get("n_elements")
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        errors.append((f"{path}.n_elements", f"must be an integer >= 1, got {n!r}"))
    positive = [
        "unstretched_length",
        "axial_stiffness",
        "diameter",
        "mass_per_length",
        "volume_diameter",
        "water_density",
        "gravity",
        "breaking_load",
    ]
    non_negative = ["damping_ratio", "normal_drag", "tangential_drag", "normal_added_mass", "tangential_added_mass"]
    for key in positive + non_negative:
        value = get(key)
        if value is None:
            if key in ("unstretched_length", "axial_stiffness", "diameter", "mass_per_length"):
                errors.append((f"{path}.{key}", "is required"))
            continue
        try:
            import numpy as np

            arr = np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            errors.append((f"{path}.{key}", f"must be a number, got {value!r}"))
            continue
        if not np.all(np.isfinite(arr)):
            errors.append((f"{path}.{key}", f"must be finite, got {_show(arr)}"))
        elif key in positive and not np.all(arr > 0):
            errors.append((f"{path}.{key}", f"must be > 0, got {_show(arr)}"))
        elif key in non_negative and not np.all(arr >= 0):
            errors.append((f"{path}.{key}", f"must be >= 0, got {_show(arr)}"))
    length = get("unstretched_length")
    if end_a_position is not None and end_b_position is not None and length is not None:
        import numpy as np

        span = np.linalg.norm(np.asarray(end_b_position, dtype=float) - np.asarray(end_a_position, dtype=float), axis=0)
        if not any(p == f"{path}.unstretched_length" for p, _ in errors) and np.any(np.asarray(length) < span):
            errors.append(
                (
                    f"{path}.unstretched_length",
                    f"{_show(np.asarray(length, dtype=float))} m is shorter than the "
                    f"distance between the end points at the start, {_show(np.asarray(span))} m",
                )
            )
    return errors


class LineError(ValueError):
    """An invalid elastic line; ``errors`` lists every (dotted path, message) found."""

    def __init__(self, errors: list[tuple[str, str]]):
        self.errors = errors
        super().__init__("invalid towline:\n" + "\n".join(f"  {p}: {m}" for p, m in errors))


def check_line(
    line: ElasticLine | dict[str, Any],
    path: str = "towline",
    end_a_position: ArrayLike | None = None,
    end_b_position: ArrayLike | None = None,
) -> None:
    """Raise ``LineError`` with every problem ``validate_line`` finds (a system's schema turns
    the same (path, message) pairs into its ``ConfigError``)."""
    errors = validate_line(line, path, end_a_position, end_b_position)
    if errors:
        raise LineError(errors)
