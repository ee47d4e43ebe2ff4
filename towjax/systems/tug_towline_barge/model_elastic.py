"""Tug + ELASTIC multi-element towline + barge: seed 000's ships on ``physics.towline_elastic``.

The selectable line model ``towline.model = "elastic"`` of the tug-towline-barge system (the
default ``"rigid"`` is the chain of ``model``): a component of the one ``model.TowingSystem``,
whose ``elastic`` field (an ``ElasticLink``) selects these equations; this module reads the
system's fields and imports neither ``model`` nor ``line_model`` (which builds it). Same ships and
forces as the rigid model (``ship_forces``), only the coupling differs:

- tug and barge are free 3-DOF MMG bodies, Fitriadhy & Yasukawa (2011) eqs. (6)-(8),

      M_x u_dot - M_y v r = X + F_x,   M_y v_dot + M_x u r = Y + F_y,   I_z r_dot = N + x_T F_y

  with (X, Y, N) exactly the rigid model's ``tug_hydrodynamic_forces`` (hull eq. (14), propeller,
  rudder) and ``barge_hydrodynamic_forces`` (hull), (M_x, M_y, I_z) the same virtual masses, and
  (F_x, F_y) the line's force at the tow point (x_T = l_T on the tug, l_B on the barge, on the
  centreline) in the ship's frame;
- the line is ``towline_elastic`` (MoorDyn's lumped-mass equations) between the two tow points,
  with N_e = N + 1 elements for the rigid line's N nodes, so the N interior nodes sit where the
  rigid line's nodes sit (element length l / (N + 1) = the rigid segment length).

Mapping of the rigid line (``physics.towline_lumped_mass``: node mass m_i = w l / N, normal added
mass k_F m_i, drags on S_i = d l / N with C_D normal and C_F axial, no weight, planar) onto the
elastic line, so that every interior node carries the rigid node's mass, added mass and drag
coefficients:

- mass per length w_e = w (N + 1) / N: the elastic line lumps half an element on each end node
  and does not pass that inertia on, so its N interior nodes carry w_e l / (N + 1) = w l / N each,
  the rigid node's mass; the line's dynamic mass is the rigid line's, w l;
- normal added mass C_an = k_F w_e / (rho pi d^2 / 4) (= k_F m_i on each interior node), axial
  C_at = 0 (the rigid nodes have no axial added mass);
- normal drag C_dn = C_D on the diameter d; tangential C_dt = C_F / pi (``towline_elastic``
  takes the tangential drag on the area pi d L_i, eq. (5) on d L_i); the whole line's drag area
  is the rigid line's (d l), but the elastic line puts half an element's share on each end body
  (its end nodes) where the rigid line spreads it over its N nodes: an O(1/N) difference, the same
  straight-towing resistance (``straight_towing_speed`` holds for both);
- no sag: the line's weight is balanced by its buoyancy (volume diameter d_b with
  rho pi d_b^2 / 4 = w_e, a neutrally buoyant line) and the whole line runs in the horizontal
  plane Z = ``line_depth`` (1 m, below the surface by much more than a diameter, so it is fully
  submerged): no vertical force acts and it stays planar, like the rigid line;
- axial stiffness EA = ``axial_stiffness`` [N] and material damping ratio ``damping_ratio``
  (BA = zeta l_e sqrt(EA w_e), MoorDyn's rule); tension only when taut (a rigid chain can also
  push: it never does in the Table 5 runs, whose tensions stay above 60 kN).

What else differs from the chain (all vanish as EA -> infinity and N grows): the line stretches by
T / EA; node i's axial and normal directions are those of the chord from node i - 1 to i + 1 (the
chain uses segment i's); the chain's rotating added-mass terms (the k_F m_i theta_dot and U_C V_C
terms of ``model.accelerations``) are left out, as MoorDyn leaves them out.

The state (``ElasticTowState``) holds each ship's (X, Y, psi, u, v, r), the interior nodes'
positions and velocities and the rudder angle; ``line_model.from_rigid_state`` maps a chain state onto it
(the same positions and velocities, each segment stretched by its chain tension / EA, so the line
starts at the chain's tension and the limit EA -> infinity starts from the chain's state).

Step size: the line is stiff; ``time_step`` picks the fixed RK4 step from
``towline_elastic.stable_time_step`` (the linearised line's fastest axial mode) as the seed 001
system does, and the entry runs elastic cases with the fixed-step "rk4" only, unless
``simulation.integrator = "implicit"`` (issue 31): then ``implicit_step`` takes steps of
``simulation.implicit_dt_s`` (``IMPLICIT_DT`` when left out) with the line by generalised-alpha
(``physics.towline_implicit``) and the ships by RK4, staggered as the seed 001 system does.
"""

from __future__ import annotations

import math
from typing import Any

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jax import Array

from towjax.physics import towline_elastic
from towjax.physics.controllers import autopilot_command, steering_rate
from towjax.physics.propeller import propeller_power
from towjax.physics.towline_implicit import EndStates
from towjax.systems.tug_towline_barge.ship_forces import barge_hydrodynamic_forces, tug_hydrodynamic_forces

LINE_DEPTH = 1.0  # m, depth of the (planar) line below the surface: fully submerged (d = 0.075 m)
GRAVITY = 9.80665  # m/s^2
RELATIVE_SPEED = 5.0  # m/s, the line's largest speed through the water the drag's step limit allows for
# the implicit integrator (issue 31): generalised-alpha's spectral radius at infinity and Newton
# iterations as the seed 001 system takes them, and the default step [s] (a divisor of the 1 s
# save interval): the ships' fastest modes (the tug's yaw under the autopilot, periods of 10 s and
# more) take 0.05 s steps of RK4 well; the agreement with the explicit reference is the tests'
IMPLICIT_RHO_INF = 0.5
IMPLICIT_NEWTON_ITERATIONS = 2
IMPLICIT_DT = 0.05


class ElasticTowState(eqx.Module):
    """State of the elastic-line tow (earth frame X north, Y east, Z down; ship frames as MMG).

    ``tug``, ``barge`` (6,): X, Y [m], psi [rad], u, v [m/s] (ship frame), r [rad/s];
    ``node_position``, ``node_velocity`` (N, 3): the N = ``towline.n_nodes`` interior line nodes
    [m, m/s] (node 1 next to the tug); ``rudder_angle`` () the tug's delta1 [rad];
    ``node_acceleration`` (N, 3) [m/s^2] the line's algorithmic acceleration, only with the
    implicit integrator (None, no leaf, with RK4).
    """

    tug: Array
    barge: Array
    node_position: Array
    node_velocity: Array
    rudder_angle: Array
    node_acceleration: Array | None = None  # (N, 3): generalised-alpha's, integrator "implicit" only

    def tug_surge_speed(self) -> Array:
        """u1 [m/s], the tug's surge speed (leading batch axes kept): ``TowState``'s call too."""
        return self.tug[..., 3]


class ElasticLink(eqx.Module):
    """The elastic line's own parameters, a component of ``model.TowingSystem`` (its ``elastic``
    field; None for the rigid chain): ``axial_stiffness`` EA [N], ``damping_ratio`` zeta [-]
    (axial material damping) and ``line_depth`` [m] (the plane of the line, Z down). The rigid
    line's ``towline`` parameters define the rest of the line (``elastic_line``). ``integrator``
    (static): "rk4" the engine's RK4 of ``vector_field`` (the reference) or "implicit"
    (``implicit_step``)."""

    axial_stiffness: Array
    damping_ratio: Array
    line_depth: Array
    integrator: str = eqx.field(static=True, default="rk4")


def elastic_line(system: Any) -> towline_elastic.ElasticLine:
    """The ``ElasticLine`` equivalent to the rigid line ``system.towline`` (module docstring):
    N + 1 elements, w_e = w (N + 1) / N, C_an = k_F w_e / (rho pi d^2 / 4), C_at = 0, C_dn = C_D,
    C_dt = C_F / pi, neutrally buoyant, EA = ``axial_stiffness``, zeta = ``damping_ratio``."""
    line = system.towline
    n = line.n_nodes
    w = line.mass_per_length * (n + 1) / n
    area = jnp.pi / 4.0 * line.diameter**2
    return towline_elastic.ElasticLine(
        n_elements=n + 1,
        unstretched_length=line.length,
        axial_stiffness=system.elastic.axial_stiffness,
        diameter=line.diameter,
        mass_per_length=w,
        volume_diameter=jnp.sqrt(w / (system.rho * jnp.pi / 4.0)),
        damping_ratio=system.elastic.damping_ratio,
        normal_drag=line.CD,
        tangential_drag=line.CF / jnp.pi,
        normal_added_mass=line.kF * w / (system.rho * area),
        tangential_added_mass=0.0,
        water_density=system.rho,
        gravity=GRAVITY,
        breaking_load=jnp.inf,  # not used: the seed 000 line does not part
    )


def _tow_point(ship: Array, arm: Array, depth: Array) -> tuple[Array, Array]:
    """Earth-frame position and velocity (3,) of the point ``arm`` [m] ahead of a ship's CG on its
    centreline, at depth ``depth``; ``ship`` = (X, Y, psi, u, v, r)."""
    X, Y, psi, u, v, r = ship
    c, s = jnp.cos(psi), jnp.sin(psi)
    pos = jnp.stack([X + arm * c, Y + arm * s, depth])
    vel = jnp.stack([u * c - v * s - arm * r * s, u * s + v * c + arm * r * c, jnp.zeros_like(X)])
    return pos, vel


def _ship_rates(masses: tuple[Array, Array, Array], forces: Array, ship: Array, arm: Array, line_force: Array) -> Array:
    """d/dt (X, Y, psi, u, v, r) of one ship: eqs. (6)-(8) with its own ``forces`` (X, Y, N) and the
    earth-frame ``line_force`` (3,) at its tow point (``arm`` ahead of the CG)."""
    X, Y, psi, u, v, r = ship
    Mx, My, Iz = masses
    c, s = jnp.cos(psi), jnp.sin(psi)
    fx = c * line_force[0] + s * line_force[1]
    fy = -s * line_force[0] + c * line_force[1]
    u_dot = (forces[0] + My * v * r + fx) / Mx
    v_dot = (forces[1] - Mx * u * r + fy) / My
    r_dot = (forces[2] + arm * fy) / Iz
    return jnp.stack([u * c - v * s, u * s + v * c, r, u_dot, v_dot, r_dot])


def line_rates(system: Any, state: ElasticTowState) -> towline_elastic.LineRates:
    """``towline_elastic.line_derivatives`` between the tug's (end a) and the barge's (end b) tow
    points (``line_ends``)."""
    return towline_elastic.line_derivatives(
        elastic_line(system), state.node_position, state.node_velocity, *line_ends(system, state)
    )


def vector_field(t: Array, state: ElasticTowState, system: Any) -> ElasticTowState:
    """diffrax vector field dy/dt = f(t, y, args) (args = system); autonomous."""
    del t
    lr = line_rates(system, state)
    u1, v1, r1 = state.tug[3], state.tug[4], state.tug[5]
    f1 = tug_hydrodynamic_forces(system, jnp.stack([u1, v1, r1]), state.rudder_angle)
    f2 = barge_hydrodynamic_forces(system, jnp.concatenate([jnp.zeros(3), state.barge[3:]]))
    tug_dot = _ship_rates(system.tug.virtual_masses(system.rho), f1, state.tug, system.tow_point_tug,
                          lr.force_on_end_a)  # fmt: skip
    barge_dot = _ship_rates(system.barge.virtual_masses(system.rho), f2, state.barge, system.tow_point_barge,
                            lr.force_on_end_b)  # fmt: skip
    command = autopilot_command(system.autopilot, state.tug[2], r1)
    return ElasticTowState(
        tug=tug_dot, barge=barge_dot, node_position=lr.node_position_dot, node_velocity=lr.node_velocity_dot,
        rudder_angle=steering_rate(system.rudder, state.rudder_angle, command),
    )  # fmt: skip


def line_ends(system: Any, state: ElasticTowState) -> EndStates:
    """The tow points (``towline_implicit.EndStates``: tug end a, barge end b) of ``state``."""
    ra, va = _tow_point(state.tug, system.tow_point_tug, system.elastic.line_depth)
    rb, vb = _tow_point(state.barge, system.tow_point_barge, system.elastic.line_depth)
    return EndStates(ra, va, rb, vb)


def implicit_step(system: Any, t: Array, y: ElasticTowState, h: Array | float) -> ElasticTowState:
    """One step of size ``h`` [s] with the line implicit (``towline_implicit.implicit_line_step``,
    generalised-alpha with a block-tridiagonal Newton solve) and the ships explicit (RK4),
    staggered (``analysis.fixed_step.staggered_line_step``):

    1. predictor: the ships by RK4 over the step with the interior nodes coasting at v_n (seed
       001's step holds them; with this stiff line a held node is spurious end-element stretch);
    2. the line by one generalised-alpha step, its ends prescribed: the tow points of y_n and of
       the predicted ships;
    3. corrector: the ships again by RK4 from y_n, the nodes now moving linearly from (x_n, v_n)
       to the line step's (x_{n+1}, v_{n+1}), so the tow points feel the line's new state.

    Per step: 8 right-hand sides of the coupled field and one implicit line step. The ships'
    modes are slow (below 1 rad/s), so RK4 at the implicit step follows them; the line's fast
    axial modes are the implicit part."""
    from towjax.analysis.fixed_step import staggered_line_step

    base = ElasticTowState(tug=y.tug, barge=y.barge, node_position=y.node_position, node_velocity=y.node_velocity,
                           rudder_angle=y.rudder_angle)  # fmt: skip

    def with_node_rates(k: ElasticTowState, x_dot: Array, v_dot: Array) -> ElasticTowState:
        return eqx.tree_at(lambda r: (r.node_position, r.node_velocity), k, (x_dot, v_dot))

    corrected, x1, v1, a1 = staggered_line_step(
        lambda s, u: vector_field(s, u, system), with_node_rates, lambda u: line_ends(system, u), elastic_line(system),
        (y.node_position, y.node_velocity, y.node_acceleration), t, base, h, rho_inf=IMPLICIT_RHO_INF,
        newton_iterations=IMPLICIT_NEWTON_ITERATIONS,
    )  # fmt: skip
    return ElasticTowState(tug=corrected.tug, barge=corrected.barge, node_position=x1, node_velocity=v1,
                           rudder_angle=corrected.rudder_angle, node_acceleration=a1)  # fmt: skip


def outputs(system: Any, state: ElasticTowState) -> dict[str, Array]:
    """The rigid model's channels (``model.outputs``): tension_tug, tension_barge [N] the first and
    last elements' tensions (>= 0: the elastic line cannot push)."""
    tension = line_rates(system, state).tension
    tug, barge = state.tug, state.barge
    zero = jnp.zeros_like(tension[0])
    return {
        "X1": tug[0], "Y1": tug[1], "psi1": tug[2], "u1": tug[3], "v1": tug[4], "r1": tug[5],
        "delta1": state.rudder_angle,
        "X2": barge[0], "Y2": barge[1], "psi2": barge[2], "u2": barge[3], "v2": barge[4], "r2": barge[5],
        "tension_tug": tension[0], "tension_barge": tension[-1],
        "propeller_power": propeller_power(system.propeller, system.rho, tug[3]),
        # no bridle on this line (line_model.check refuses one): the bridle's channels are 0
        "leg_tension_port": zero, "leg_tension_starboard": zero, "bridle_leg_slack": zero, "bridle_angle": zero,
    }  # fmt: skip


def stable_step(system: Any) -> float:
    """``towline_elastic.stable_time_step`` [s] of the line of one case (fastest axial mode, and
    the drag's rate at ``RELATIVE_SPEED``)."""
    line = jax.tree.map(np.asarray, elastic_line(system))
    return float(towline_elastic.stable_time_step(line, relative_speed=RELATIVE_SPEED))


def time_step(system: Any, save_dt: float, fraction: float = 1.0) -> float:
    """The fixed RK4 step [s]: save_dt / n, the largest not above ``fraction`` times the line's
    stable step (``stable_step``), as the seed 001 system chooses it."""
    n = max(1, math.ceil(save_dt / (fraction * stable_step(system)) - 1e-12))
    return save_dt / n
