"""Tug (6 DOF) + elastic multi-element towline + barge (3 DOF) of Yoon & Kim (2012), seed 001.

Frames (the project's): earth X north, Y east, Z down (surface Z = 0); ship x forward, y
starboard, z down, origin at the waterline amidships on the centreline (the seed's body origin,
and the hydrodynamic databases' reference point, where the centre of gravity is taken to be).
Heading psi from X clockwise; roll phi positive starboard down; pitch theta positive bow up.

Tug (subscript 1), eq. (2) of the seed, split into the manoeuvring plane and a linear
seakeeping part (assumption: "unified" model, the heave/roll/pitch motions small):

    (m + m_x) u_dot - (m + m_y) v r = X_H + X_P + X_R + X_line + X_wave
    (m + m_y) v_dot + (m + m_x) u r = Y_H + Y_R + Y_line + Y_wave
    (I_z + J_z) r_dot               = N_H + N_R + N_line + N_wave
    (M + A_inf) [w, p, q]_dot + [0, A_42 v_dot, 0] + mu + C [z, phi, theta] = f_wave + f_line + K_man + K_visc

X_H, Y_H, N_H of ``physics.hull_kijima`` (Kijima et al. 1990) at the velocity through the water
(current, ``physics.current``); X_P, X_R, Y_R, N_R of ``physics.propeller`` and
``physics.rudder``; the wave excitation f_wave of ``physics.wave_excitation`` from the tug's
database ``tug_yoon_kim`` (all six DOFs); the radiation memory mu of heave, roll and pitch from
its state-space fit (``physics.radiation``, Cummins' equation), C its hydrostatic stiffness
(``physics.hydrostatics``); K_man the roll moment of the manoeuvring forces, K = -z_H Y_H -
z_R Y_R (hull force at half draught, rudder force at its centre of effort below the waterline:
the rudder heels the tug inward when a turn starts, the hull force outward in the steady turn);
K_visc a linear viscous roll damping (a ratio of critical, assumption). A_42 couples sway and roll
through the added mass (issue 26): the water's reaction to the sway acceleration, -m_y v_dot, has
the roll moment -A_42 v_dot about the origin (Son & Nomoto 1981's -m_y l_y v_dot, with m_y l_y =
-A_42); A_42 is the database's at its lowest frequency,
as m_y (2.11e4 kg m for the tug: -A_42 / m_y = 0.82 m, the roll moment of a force 0.82 m above the
waterline, which capytaine gives this broad, shallow Wigley hull: B/d 4.2; the sway-roll "lever" of
a box of its size is 0.14 m above, of B/d 2 0.36 m below). The coupling is one way: its
reciprocal in sway, -A_42 p_dot, is left out, as are the roll's other effects on the plane motion;
it changes the course change's roll by less than 0.001 deg, and with it the fixed-step run is no
longer smooth in its parameters (the autopilot gain's forward-mode derivative of the overshoot
and a central difference differ by 1.7e-3 with it, 1e-10 without: the tug's effective lateral
mass at the tow point falls, against the line's stiff end). The Munk part of the same added mass in
roll (Son & Nomoto's m_x l_x u r) is left out: with m_x = 1.4 t it is below 0.1 kN m for any
lever within the draught (the database's A_51 / A_11 = -25.6 m is the free surface's pitch moment
of surge, not a centre of pressure). The line acts at the tow point (x_T, 0, -z_T) as force and
moment r_T x F in all six DOFs.

Barge (subscript 2), eq. (3): the same MMG equations in 3 DOF with Kijima's hull forces (or, with
``barge.hull_model = "crossflow"``, Kijima's linear derivatives and the cross-flow drag of
``physics.hull_crossflow``: the barge lies outside the range of Kijima's nonlinear terms; with
``"captive_2Bs"`` / ``"captive_2B"`` the MMG derivatives of seed 000's barge from captive model
tests, ``physics.hull_mmg.hull_forces`` on this barge's dimensions), current,
the line force at its tow point (x_B, 0, -z_B) (roll, pitch and heave left out; no waves, as in
the seed).

Line: ``physics.towline_elastic`` between the two tow points (3-D), current on every node.

Manoeuvres (static ``manoeuvre``; ``manoeuvre_sign`` +1 starboard / -1 port, a leaf):
``straight`` (autopilot holding psi = 0), ``course_change`` (the PD autopilot's target steps to
sign * ``heading_change`` at ``start_time``), ``zigzag`` (rudder +-``rudder_order`` switched when
the heading passes +-``heading_change`` after ``start_time``; the switch is checked at the sample
instants), ``turning`` (rudder sign * ``rudder_order`` from ``start_time``). Before
``start_time`` the autopilot holds psi = 0 in every manoeuvre (Table 3: 300 s straight running).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import equinox as eqx
import jax.numpy as jnp
import numpy as np
from jax import Array

import towjax.systems.yoon_kim_2012.tables as tables
from towjax.core.system import System
from towjax.hydro.database import HydroDatabase
from towjax.physics import towline_elastic
from towjax.physics.bridle import Bridle, bridle_loads, rigid_apex, solve_apex
from towjax.physics.current import Current, current_velocity, relative_velocity_ship
from towjax.physics.hull_crossflow import CrossflowDrag, kijima_hull_forces
from towjax.physics.hull_kijima import KijimaHull, hull_forces
from towjax.physics.hull_mmg import Hull
from towjax.physics.hull_mmg import hull_forces as mmg_hull_forces
from towjax.physics.hydrostatics import restoring_force
from towjax.physics.propeller import Propeller, precompute_open_water, propeller_surge_force
from towjax.physics.radiation import RadiationStateSpace, memory_derivative, memory_force
from towjax.physics.rigid_body_6dof import body_to_inertial
from towjax.physics.rudder import Rudder, rudder_forces
from towjax.physics.towline_spring import SpringLine
from towjax.physics.wave_excitation import wave_excitation_force
from towjax.physics.wave_kinematics import WaveComponents

MANOEUVRES: tuple[str, ...] = ("straight", "course_change", "zigzag", "turning")
VERTICAL = (2, 3, 4)  # heave, roll, pitch
GRAVITY = 9.80665


class YKState(eqx.Module):
    """State of the coupled system.

    ``tug_position`` (6,): X, Y, Z [m] (Z heave, down), phi, theta, psi [rad];
    ``tug_velocity`` (6,): u, v, w [m/s], p, q, r [rad/s] (body axes);
    ``tug_memory`` (n,): radiation memory states of heave, roll, pitch;
    ``barge`` (6,): X2, Y2 [m], psi2 [rad], u2, v2 [m/s], r2 [rad/s];
    ``node_position``, ``node_velocity`` (n_elements - 1, 3): interior line nodes, earth frame [m, m/s];
    ``rudder_angle`` () [rad]; ``zigzag_sign`` () +-1, the side the zig-zag rudder is on;
    ``node_acceleration`` (n_elements - 1, 3) [m/s^2] the line's algorithmic acceleration, only
    with ``integrator = "implicit"`` (None, no leaf, with RK4; ``implicit_step``).
    """

    tug_position: Array
    tug_velocity: Array
    tug_memory: Array
    barge: Array
    node_position: Array
    node_velocity: Array
    rudder_angle: Array
    zigzag_sign: Array
    node_acceleration: Array | None = None  # (n_elements - 1, 3): generalised-alpha's, integrator "implicit"


class Manoeuvre(eqx.Module):
    """The manoeuvre's leaves (module docstring): ``start_time`` [s], ``heading_change`` [rad],
    ``rudder_order`` [rad], ``sign`` (+1 starboard, -1 port), autopilot gains ``G1`` [-], ``G2`` [s]."""

    start_time: Array
    heading_change: Array
    rudder_order: Array
    sign: Array
    G1: Array
    G2: Array


class Tug(eqx.Module):
    """The tug's parameters: Kijima hull, rigid-body and added masses [kg, kg m^2], tow point
    (x_T forward, z_T up) [m], lever arms of the lateral forces below the waterline [m], the
    sway-roll added mass A_42 [kg m] (the roll moment -A_42 v_dot of the water's reaction to the
    manoeuvring sway acceleration)."""

    hull: KijimaHull
    mass: Array
    inertia_z: Array
    added_mass_surge: Array
    added_mass_sway: Array
    added_inertia_yaw: Array
    vertical_mass: Array  # (3, 3) rigid-body mass of heave, roll, pitch about the origin
    roll_damping: Array  # [N m s / rad]
    vertical_stiffness: Array  # (3, 3) hydrostatic stiffness of heave, roll, pitch [N/m, N m/rad]
    tow_point_x: Array
    tow_point_z: Array
    hull_force_depth: Array
    rudder_depth: Array
    sway_roll_added_mass: Array  # A_42 [kg m]: roll moment per sway acceleration (low frequency, the database's)


class Barge(eqx.Module):
    """The barge's parameters (as ``Tug``, 3 DOF); ``crossflow`` None (Kijima's hull forces,
    ``barge.hull_model = "kijima"``) or the ``CrossflowDrag`` of ``barge.hull_model = "crossflow"``
    (Kijima's linear derivatives, the sections' cross-flow drag for the nonlinear part:
    ``physics.hull_crossflow.kijima_hull_forces``); ``captive`` None or, with ``barge.hull_model =
    "captive_2Bs"`` / ``"captive_2B"``, the MMG ``Hull`` whose forces the barge then has
    (``physics.hull_mmg.hull_forces``: seed 000's captive-test derivatives on this barge's L, d and
    resistance; ``hull`` still carries the dimensions and X'_uu)."""

    hull: KijimaHull
    mass: Array
    inertia_z: Array
    added_mass_surge: Array
    added_mass_sway: Array
    added_inertia_yaw: Array
    tow_point_x: Array
    tow_point_z: Array
    crossflow: CrossflowDrag | None = None
    captive: Hull | None = None


class YoonKimTow(System):
    """The coupled tow of seed 001 (module docstring)."""

    rho: Array
    tug: Tug
    barge: Barge
    propeller: Propeller
    rudder: Rudder
    line: towline_elastic.ElasticLine
    manoeuvre_params: Manoeuvre
    current: Current
    waves: WaveComponents
    tug_db: HydroDatabase
    radiation: RadiationStateSpace
    time_step: Array  # the fixed RK4 step the case runs at [s] (recorded; the engine's step is the options')
    bridle: Bridle | None = None
    manoeuvre: str = eqx.field(static=True, default="straight")
    period: float = eqx.field(static=True, default=0.5)
    integrator: str = eqx.field(static=True, default="rk4")  # "rk4" | "implicit" (``implicit_step``)

    channels = tables.CHANNELS
    metric_columns = tables.METRIC_COLUMNS
    metric_units = tables.METRIC_UNITS
    derived_columns = tables.DERIVED_COLUMNS

    def vector_field(self, t: Array, y: YKState) -> YKState:
        return vector_field(self, t, y)

    def outputs(self, t: Array, y: YKState) -> dict[str, Array]:
        return outputs(self, t, y)

    def precomputed(self) -> YoonKimTow:
        """The tow with its propeller's open-water tables collapsed once for a run
        (``core.System.precomputed``)."""
        return eqx.tree_at(lambda s: s.propeller, self, precompute_open_water(self.propeller))

    def diverged(self, channels: Mapping[str, Array]) -> Array:
        """A speed above 50 m/s, a tug roll above 60 deg, a line longer than twice its length or
        a line node deeper than the line is long, anywhere in the run (or non-finite values)."""
        speed = jnp.max(jnp.abs(jnp.stack([channels[k] for k in ("u1", "v1", "u2", "v2")])), axis=(0, 1))
        roll = jnp.max(jnp.abs(channels["phi1"]), axis=0)
        chord = jnp.max(channels["tow_point_distance"], axis=0)
        depth = jnp.max(jnp.abs(channels["line_max_depth"]), axis=0)
        length = self.line.unstretched_length
        finite = jnp.all(jnp.isfinite(jnp.stack([channels[k] for k in ("X1", "X2", "tension_tug")])), axis=(0, 1))
        bad = (speed > tables.DIVERGENCE_SPEED) | (roll > jnp.deg2rad(60.0)) | (chord > 2.0 * length) | (depth > length)
        return bad | ~finite

    @property
    def sample_period(self) -> float:
        return self.period

    @property
    def fixed_step_method(self) -> Any:
        """None with ``integrator = "rk4"`` (the engine's RK4 of ``vector_field``, the reference);
        ``implicit_step`` with ``"implicit"``."""
        if self.integrator == "rk4":
            return None
        return lambda t, y, dt: implicit_step(self, t, y, dt)

    def discrete_update(self, t: Array, y: YKState) -> YKState:
        """The zig-zag switch: after ``start_time`` the rudder side flips when the heading passes
        +-``heading_change`` on the side the rudder drives it to."""
        m = self.manoeuvre_params
        psi = y.tug_position[5]
        side = y.zigzag_sign
        flip = (t >= m.start_time) & (side * psi >= m.heading_change)
        return eqx.tree_at(lambda s: s.zigzag_sign, y, jnp.where(flip, -side, side))

    def metrics(self, ts: Array, channels: Mapping[str, Array], window_start: Array | float) -> dict[str, Array]:
        from towjax.systems.yoon_kim_2012.metrics import manoeuvre_metrics

        return manoeuvre_metrics(self, ts, dict(channels))

    def metric_table(self, raw: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
        """Display columns of ``tables.METRIC_CONVERSIONS`` (degrees, kN)."""
        return {col: np.asarray(raw[key], dtype=float) * factor for col, (_, key, factor) in
                tables.METRIC_CONVERSIONS.items()}  # fmt: skip

    def derived_inputs(self, y0: YKState | None) -> dict[str, Any]:
        """``tables.DERIVED_COLUMNS`` of a batch (numpy leaves with a leading case axis)."""
        return {
            "line_length_m": np.asarray(self.line.unstretched_length, dtype=float),
            "pitch_factor_used": np.asarray(self.propeller.pitch_factor, dtype=float),
            "significant_wave_height_m": 4.0 * np.sqrt(0.5 * np.sum(np.asarray(self.waves.amplitude) ** 2, axis=-1)),
            "time_step_s": np.asarray(self.time_step, dtype=float),
        }


# ---- kinematics ------------------------------------------------------------------------------------


def rotation(phi: Array, theta: Array, psi: Array) -> Array:
    """R (3, 3) from body to earth axes, ZYX Euler angles (Fossen 2011, eq. 2.18):
    ``physics.rigid_body_6dof.body_to_inertial``."""
    return body_to_inertial(jnp.stack([phi, theta, psi]))


def tug_tow_point(system: YoonKimTow, y: YKState) -> tuple[Array, Array, Array]:
    """(position (3,), velocity (3,) earth, R) of the tug's tow point."""
    x, v = y.tug_position, y.tug_velocity
    R = rotation(x[3], x[4], x[5])
    r_t = jnp.stack([system.tug.tow_point_x, 0.0 * system.tug.tow_point_x, -system.tug.tow_point_z])
    pos = x[:3] + R @ r_t
    vel = R @ (v[:3] + jnp.cross(v[3:], r_t))
    return pos, vel, R


def barge_tow_point(system: YoonKimTow, y: YKState) -> tuple[Array, Array]:
    """(position (3,), velocity (3,)) of the barge's end of the line, earth frame (the barge stays
    level): its tow point, or with a bridle the apex (``bridle_apex``)."""
    if system.bridle is not None:
        apex, vel, _ = bridle_apex(system, y)
        return apex, vel
    X2, Y2, psi2, u2, v2, r2 = (y.barge[i] for i in range(6))
    c, s = jnp.cos(psi2), jnp.sin(psi2)
    xb, zb = system.barge.tow_point_x, system.barge.tow_point_z
    pos = jnp.stack([X2 + xb * c, Y2 + xb * s, -zb])
    Xd, Yd = u2 * c - v2 * s, u2 * s + v2 * c
    vel = jnp.stack([Xd - xb * s * r2, Yd + xb * c * r2, 0.0 * Xd])
    return pos, vel


def _bridle_geometry(system: YoonKimTow, y: YKState) -> tuple[Array, Array, SpringLine, Array]:
    """(bow points (2, 3) and the rigid apex (3,) in earth axes, the last element as a spring, the
    barge's origin (3,)) of ``bridle_apex``."""
    X2, Y2, psi2 = y.barge[0], y.barge[1], y.barge[2]
    c, s = jnp.cos(psi2), jnp.sin(psi2)
    R = jnp.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    origin = jnp.stack([X2, Y2, 0.0 * X2])
    bow = origin + system.bridle.bow_points @ R.T
    guess = origin + R @ rigid_apex(system.bridle)
    line = system.line
    le = line.unstretched_length / line.n_elements
    last = SpringLine(stiffness=line.axial_stiffness / le, length=le, damping=0.0 * le)
    return bow, guess, last, origin


def bridle_apex(system: YoonKimTow, y: YKState) -> tuple[Array, Array, Array]:
    """(apex (3,), its velocity (3,), its position relative to the barge's origin in body axes
    (3,)) of the bridle, earth frame.

    The apex is the line's end node, massless: it sits where the line's last element (a spring of
    the line's EA over its unstretched element length, from the last interior node) and the two
    legs balance (``physics.bridle.solve_apex``; the element's material damping is left out of
    this balance). Its velocity, for the last element's damping and drag, is the barge's velocity
    at that point: exact while both legs are taut (the apex then moves with the barge), leaving
    out the apex's swing about the taut leg's bow point while the other is slack. The line's pull
    at the apex is the barge's load, applied there: both legs' lines of action pass through the
    apex, so their moment about the barge's origin is that of their resultant at the apex.
    """
    bow, guess, last, origin = _bridle_geometry(system, y)
    apex = solve_apex(system.bridle, last, y.node_position[-1], bow, guess)
    psi2, u2, v2, r2 = y.barge[2], y.barge[3], y.barge[4], y.barge[5]
    c, s = jnp.cos(psi2), jnp.sin(psi2)
    rel = apex - origin
    Xd, Yd = u2 * c - v2 * s, u2 * s + v2 * c
    vel = jnp.stack([Xd - r2 * rel[1], Yd + r2 * rel[0], 0.0 * Xd])
    body = jnp.stack([c * rel[0] + s * rel[1], -s * rel[0] + c * rel[1], rel[2]])
    return apex, vel, body


def bridle_leg_tensions(system: YoonKimTow, y: YKState) -> tuple[Array, Array]:
    """(port, starboard) leg tensions [N] at the solved apex (``physics.bridle.bridle_loads``)."""
    bow, guess, last, _ = _bridle_geometry(system, y)
    loads = bridle_loads(system.bridle, last, y.node_position[-1], bow, guess)
    return loads.leg_tensions[0], loads.leg_tensions[1]


def water_velocity(system: YoonKimTow) -> Array:
    """(3,) earth velocity of the (uniform-in-plane) surface current [m/s]."""
    c = current_velocity(system.current, 0.0)
    return jnp.stack([c[0], c[1], 0.0 * c[0]])


def line_rates(system: YoonKimTow, y: YKState) -> towline_elastic.LineRates:
    pa, va, _ = tug_tow_point(system, y)
    pb, vb = barge_tow_point(system, y)
    return towline_elastic.line_derivatives(system.line, y.node_position, y.node_velocity, pa, va, pb, vb,
                                            water_velocity(system))  # fmt: skip


# ---- control ---------------------------------------------------------------------------------------


def rudder_command(system: YoonKimTow, t: Array, y: YKState) -> Array:
    """delta_cmd [rad] of the manoeuvre (module docstring)."""
    m = system.manoeuvre_params
    psi, r = y.tug_position[5], y.tug_velocity[5]
    started = t >= m.start_time
    target = jnp.where(started & (system.manoeuvre == "course_change"), m.sign * m.heading_change, 0.0)
    autopilot = -m.G1 * (psi - target) - m.G2 * r
    if system.manoeuvre == "zigzag":
        return jnp.where(started, y.zigzag_sign * m.rudder_order, autopilot)
    if system.manoeuvre == "turning":
        return jnp.where(started, m.sign * m.rudder_order, autopilot)
    return autopilot


def steering_rate(rudder: Rudder, delta: Array, command: Array) -> Array:
    target = jnp.clip(command, -rudder.max_angle, rudder.max_angle)
    return jnp.clip((target - delta) / rudder.time_constant, -rudder.max_rate, rudder.max_rate)


# ---- forces and the vector field ----------------------------------------------------------------------


def tug_forces(system: YoonKimTow, t: Array, y: YKState, f_line: Array) -> tuple[Array, Array]:
    """(6,) external forces on the tug in body axes and (3,) its manoeuvring forces (X, Y, N)
    without the line, for the line force ``f_line`` (3,) earth on the tow point."""
    tug, x, v = system.tug, y.tug_position, y.tug_velocity
    psi = x[5]
    u_r, v_r = relative_velocity_ship(v[0], v[1], psi, system.current)
    r = v[5]
    XH, YH, NH = hull_forces(tug.hull, system.rho, u_r, v_r, r)
    XP = propeller_surge_force(system.propeller, system.rho, u_r)
    # at rest (u_r = v_r = 0) the rudder's drift angle atan2(-v, u) has no derivative: the rudder sees
    # u = 1e-6 m/s there instead (its force is nil either way), so gradients stay finite from rest
    moving = u_r * u_r + v_r * v_r > 1e-12
    u_rudder = jnp.where(moving, u_r, 1e-6)
    XR, YR, NR = rudder_forces(system.rudder, system.propeller, system.rho, tug.hull.length, u_rudder, v_r, r,
                               y.rudder_angle)  # fmt: skip
    _, _, R = tug_tow_point(system, y)
    fb = R.T @ f_line
    xt, zt = tug.tow_point_x, tug.tow_point_z
    line_moment = jnp.stack([zt * fb[1], -zt * fb[0] - xt * fb[2], xt * fb[1]])  # r_T x F, r_T = (x_T, 0, -z_T)
    Xd, Yd = v[0] * jnp.cos(psi) - v[1] * jnp.sin(psi), v[0] * jnp.sin(psi) + v[1] * jnp.cos(psi)
    wave = wave_excitation_force(system.tug_db, system.waves, t, x[0], x[1], psi, Xd, Yd)
    roll_man = -tug.hull_force_depth * YH - tug.rudder_depth * YR
    force = jnp.stack([XH + XP + XR, YH + YR, 0.0 * XH, roll_man, 0.0 * XH, NH + NR])
    force = force + jnp.concatenate([fb, line_moment]) + wave
    return force, jnp.stack([XH + XP + XR, YH + YR, NH + NR])


def vector_field(system: YoonKimTow, t: Array, y: YKState) -> YKState:
    """dy/dt of the coupled system (module docstring)."""
    tug, barge = system.tug, system.barge
    rates = line_rates(system, y)
    force, _ = tug_forces(system, t, y, rates.force_on_end_a)
    x, v = y.tug_position, y.tug_velocity
    u, vv, r = v[0], v[1], v[5]
    Mx, My, Iz = tug.mass + tug.added_mass_surge, tug.mass + tug.added_mass_sway, tug.inertia_z + tug.added_inertia_yaw
    u_dot = (force[0] + My * vv * r) / Mx
    v_dot = (force[1] - Mx * u * r) / My
    r_dot = force[5] / Iz
    # heave, roll, pitch: Cummins' equation with hydrostatics, the viscous roll damping and the roll
    # moment -A_42 v_dot of the water's reaction to the sway acceleration (one way: module docstring)
    eta = x[jnp.asarray(VERTICAL)]
    nu = v[jnp.asarray(VERTICAL)]
    c = tug.vertical_stiffness
    k_added = -tug.sway_roll_added_mass * v_dot
    f_v = (force[jnp.asarray(VERTICAL)] + restoring_force(c, eta) - memory_force(system.radiation, y.tug_memory)
           + jnp.stack([0.0 * k_added, k_added - tug.roll_damping * nu[1], 0.0 * k_added]))  # fmt: skip
    # weight and buoyancy balance at rest (the database's reference state); the line's vertical pull is in f_v
    acc_v = jnp.linalg.solve(tug.vertical_mass + system.radiation.added_mass_inf, f_v)
    psi = x[5]
    # small heave, roll and pitch: their rates are w, p, q (module docstring)
    pos_dot = jnp.stack([
        u * jnp.cos(psi) - vv * jnp.sin(psi), u * jnp.sin(psi) + vv * jnp.cos(psi), v[2],
        v[3], v[4], r,
    ])  # fmt: skip
    vel_dot = jnp.stack([u_dot, v_dot, acc_v[0], acc_v[1], acc_v[2], r_dot])
    mem_dot = memory_derivative(system.radiation, y.tug_memory, nu)
    # barge, 3 DOF
    X2, Y2, psi2, u2, v2, r2 = (y.barge[i] for i in range(6))
    ur2, vr2 = relative_velocity_ship(u2, v2, psi2, system.current)
    XH2, YH2, NH2 = barge_hull_forces(barge, system.rho, ur2, vr2, r2)
    fb = rates.force_on_end_b
    c2, s2 = jnp.cos(psi2), jnp.sin(psi2)
    fx2, fy2 = c2 * fb[0] + s2 * fb[1], -s2 * fb[0] + c2 * fb[1]
    Mx2, My2 = barge.mass + barge.added_mass_surge, barge.mass + barge.added_mass_sway
    Iz2 = barge.inertia_z + barge.added_inertia_yaw
    barge_dot = jnp.stack([
        u2 * c2 - v2 * s2, u2 * s2 + v2 * c2, r2,
        (XH2 + fx2 + My2 * v2 * r2) / Mx2,
        (YH2 + fy2 - Mx2 * u2 * r2) / My2,
        (NH2 + _barge_moment_arm(system, y, fx2, fy2)) / Iz2,
    ])  # fmt: skip
    delta_dot = steering_rate(system.rudder, y.rudder_angle, rudder_command(system, t, y))
    return YKState(
        tug_position=pos_dot, tug_velocity=vel_dot, tug_memory=mem_dot, barge=barge_dot,
        node_position=rates.node_position_dot, node_velocity=rates.node_velocity_dot,
        rudder_angle=delta_dot, zigzag_sign=jnp.zeros_like(y.zigzag_sign),
    )  # fmt: skip


def barge_hull_forces(barge: Barge, rho: Array, u: Array, v: Array, r: Array) -> tuple[Array, Array, Array]:
    """(X, Y, N) [N, N, N m] of the barge's hull at the velocity (``u``, ``v``) [m/s] through the
    water and yaw rate ``r`` [rad/s]: the captive-test MMG hull's (``barge.captive``), else Kijima's
    (``barge.crossflow`` None) or the cross-flow model's."""
    if barge.captive is not None:
        return mmg_hull_forces(barge.captive, rho, u, v, r)
    if barge.crossflow is None:
        return hull_forces(barge.hull, rho, u, v, r)
    return kijima_hull_forces(barge.hull, barge.crossflow, rho, u, v, r)


def _barge_moment_arm(system: YoonKimTow, y: YKState, fx: Array, fy: Array) -> Array:
    """Yaw moment [N m] of the line's pull (fx, fy) (barge axes) at its end: the tow point x_B on the
    centreline, or a bridle's apex (``bridle_apex``)."""
    if system.bridle is None:
        return system.barge.tow_point_x * fy
    _, _, body = bridle_apex(system, y)
    return body[0] * fy - body[1] * fx


def outputs(system: YoonKimTow, t: Array, y: YKState) -> dict[str, Array]:
    """The saved channels (``tables.CHANNELS``), SI and radians."""
    rates = line_rates(system, y)
    pa, _, _ = tug_tow_point(system, y)
    pb, _ = barge_tow_point(system, y)
    x, v, b = y.tug_position, y.tug_velocity, y.barge
    return {
        "X1": x[0], "Y1": x[1], "Z1": x[2], "phi1": x[3], "theta1": x[4], "psi1": x[5],
        "u1": v[0], "v1": v[1], "r1": v[5], "delta1": y.rudder_angle,
        "X2": b[0], "Y2": b[1], "psi2": b[2], "u2": b[3], "v2": b[4], "r2": b[5],
        "tension_tug": _norm(rates.force_on_end_a),
        "tension_barge": _norm(rates.force_on_end_b),
        "tension_max": jnp.max(rates.tension),
        "tow_point_distance": _norm(pa - pb),
        "line_max_depth": jnp.max(y.node_position[:, 2]),
        "line_mid_X": y.node_position[(system.line.n_elements - 1) // 2, 0],
        "line_mid_Y": y.node_position[(system.line.n_elements - 1) // 2, 1],
        "line_mid_Z": y.node_position[(system.line.n_elements - 1) // 2, 2],
        "zigzag_sign": y.zigzag_sign,
        **_leg_channels(system, y),
    }  # fmt: skip


def _leg_channels(system: YoonKimTow, y: YKState) -> dict[str, Array]:
    """leg_tension_port, leg_tension_starboard [N] (0 without a bridle)."""
    if system.bridle is None:
        zero = jnp.zeros_like(y.rudder_angle)
        return {"leg_tension_port": zero, "leg_tension_starboard": zero}
    port, starboard = bridle_leg_tensions(system, y)
    return {"leg_tension_port": port, "leg_tension_starboard": starboard}


def _norm(x: Array) -> Array:
    """|x| with a zero (not NaN) derivative at x = 0."""
    s = jnp.sum(x * x)
    return jnp.where(s > 0, jnp.sqrt(jnp.where(s > 0, s, 1.0)), 0.0)


def initial_state(system: YoonKimTow, tow_point_distance: Array | float) -> YKState:
    """Everything at rest, headings 0: the tug's origin at X = 0, the barge astern with its tow
    point ``tow_point_distance`` [m] (horizontal) behind the tug's; the line nodes from
    ``towline_elastic.initial_nodes`` (Table 3: the tug accelerates from rest)."""
    xt, zt = system.tug.tow_point_x, system.tug.tow_point_z
    xb, zb = system.barge.tow_point_x, system.barge.tow_point_z
    d = jnp.asarray(tow_point_distance, dtype=float)
    pa = jnp.stack([xt, 0.0 * xt, -zt])
    X2 = xt - d - xb
    pb = jnp.stack([X2 + xb, 0.0 * xb, -zb])
    if system.bridle is not None:  # the line starts at the rigid apex (both legs at their lengths)
        pb = jnp.stack([X2, 0.0 * X2, 0.0 * X2]) + rigid_apex(system.bridle)
    nodes, node_vel = towline_elastic.initial_nodes(system.line, pa, pb)
    z6 = jnp.zeros(6)
    barge = z6.at[0].set(X2)
    return YKState(
        tug_position=z6, tug_velocity=z6, tug_memory=jnp.zeros(system.radiation.order), barge=barge,
        node_position=nodes, node_velocity=node_vel, rudder_angle=jnp.zeros(()), zigzag_sign=jnp.ones(()),
    )  # fmt: skip


# ---- the implicit line (``integrator = "implicit"``, issue 31) -----------------------------------------

IMPLICIT_RHO_INF = 0.5  # generalised-alpha's spectral radius at infinity (towline_implicit)
IMPLICIT_NEWTON_ITERATIONS = 2


def _rk4(field: Any, t: Array, y: YKState, h: Array | float) -> YKState:
    """One classical RK4 step of ``field(t, y)`` (the bodies' states; the nodes' rates as given)."""
    import jax

    def add(u: YKState, k: YKState, c: Array | float) -> YKState:
        return jax.tree.map(lambda a, b: a + c * b, u, k)

    k1 = field(t, y)
    k2 = field(t + h / 2, add(y, k1, h / 2))
    k3 = field(t + h / 2, add(y, k2, h / 2))
    k4 = field(t + h, add(y, k3, h))
    return jax.tree.map(lambda a, b1, b2, b3, b4: a + h / 6 * (b1 + 2 * b2 + 2 * b3 + b4), y, k1, k2, k3, k4)


def implicit_step(system: YoonKimTow, t: Array, y: YKState, h: Array | float) -> YKState:
    """One step of size ``h`` [s] with the line implicit (``towline_implicit``, generalised-alpha
    with a block-tridiagonal Newton solve) and the bodies explicit (RK4), staggered:

    1. predictor: the bodies by RK4 over the step with the interior nodes held at x_n, v_n (the
       end segments still stretch with the tow points' motion, so the line's pull follows them);
    2. the line by one generalised-alpha step, its ends prescribed: the tow points of y_n and of
       the predicted bodies (interpolated to t_{n+1-alpha_f} as the method does);
    3. corrector: the bodies again by RK4 from y_n, the nodes now moving linearly from (x_n, v_n)
       to the line step's (x_{n+1}, v_{n+1}), so the tow points feel the line's new state.

    Per step: 8 right-hand sides of the coupled field and one implicit line step. The bodies'
    modes are slow (the line's pull on the tug and barge masses: below 1 rad/s), so RK4 at the
    implicit step (0.025-0.05 s) follows them; the line's fast axial modes are the implicit part.
    """
    from dataclasses import replace

    from towjax.physics.towline_implicit import EndStates, implicit_line_step

    base = replace(y, node_acceleration=None)
    zero = jnp.zeros_like(y.node_position)

    def held(s: Array, u: YKState) -> YKState:
        return replace(vector_field(system, s, u), node_position=zero, node_velocity=zero)

    def ends(u: YKState) -> EndStates:
        pa, va, _ = tug_tow_point(system, u)
        pb, vb = barge_tow_point(system, u)
        return EndStates(pa, va, pb, vb)

    predicted = _rk4(held, t, base, h)
    x1, v1, a1 = implicit_line_step(
        system.line, y.node_position, y.node_velocity, y.node_acceleration, ends(y), ends(predicted), h,
        current_velocity=water_velocity(system), rho_inf=IMPLICIT_RHO_INF, newton_iterations=IMPLICIT_NEWTON_ITERATIONS,
    )  # fmt: skip
    dx, dv = (x1 - y.node_position) / h, (v1 - y.node_velocity) / h

    def moving(s: Array, u: YKState) -> YKState:
        return replace(vector_field(system, s, u), node_position=dx, node_velocity=dv)

    corrected = _rk4(moving, t, base, h)
    return replace(corrected, node_position=x1, node_velocity=v1, node_acceleration=a1)
