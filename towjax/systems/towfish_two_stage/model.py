"""The two-stage towfish of seed 004: a 6-DOF towfish with two PID-controlled stern planes on a
pigtail (a linear spring-damper, the paper's model, or as an option the elastic lumped-mass line
of ``towjax.physics.towline_elastic``) behind a depressor on the main catenary (a translating
spherical pendulum whose pivot follows the sea surface).

Frames: inertial NED (x north = tow direction, z down); towfish body frame at its centre of
buoyancy, x forward, y starboard, z down (``towjax.physics.rigid_body_6dof``). The water is at
rest; the ship moves north at the tow speed U and heaves and surges with the surface (the
waves' ``heading`` is the direction they travel TO: 180 deg = head seas).

State (a dict pytree, SI and radians):

- ``fish``: ``position`` (3,) [m] NED of the CB, ``euler`` (3,) [rad] roll, pitch, yaw,
  ``velocity`` (3,) [m/s] body u, v, w, ``omega`` (3,) [rad/s] body p, q, r;
- ``depressor``: ``position`` (3,) [m], ``velocity`` (3,) [m/s], NED;
- ``planes`` (2,) [rad]: the stern planes' deflections (starboard, port), trailing edge down positive;
- ``pid``: ``command`` (2,) [rad] the held plane commands, ``integral`` (2,) [rad s] (pitch,
  roll), ``previous`` (2,) [rad] the last dead-zoned errors (pitch, roll);
- ``pigtail`` (only with ``pigtail_model = "elastic"``): ``position``, ``velocity`` (N - 1, 3)
  [m, m/s] NED, the elastic pigtail's interior nodes (node 0 at the depressor, node N at the
  towfish's nose).

Pigtail (static ``pigtail_model``): ``"spring"`` the paper's linear spring-damper along the chord
from the nose to the depressor with the cable's normal drag lumped half at each end
(``towjax.physics.pigtail_spring_damper``; issue 24); ``"elastic"`` the
3-D lumped-mass elastic line (``towjax.physics.towline_elastic``, MoorDyn's equations): end a is
the depressor, end b the nose, both end kinematics in, both end forces out (each end force
includes the weight, buoyancy and drag of the half element lumped on the end node); its drag is
from the line's motion through the still water.

Controller (``towjax.physics.pid_digital``): channel errors e = 0 - (theta, phi); outputs u_pitch,
u_roll; elevator delta_e = -u_pitch, aileron delta_a = -u_roll (a nose-up pitch needs trailing
edges down; a starboard-down roll needs the starboard plane down), mixed as delta_s = delta_e +
delta_a, delta_p = delta_e - delta_a, added to the static commands (the operator's trim), each
limited to +-delta_max and quantised to the shaft encoder; zero-order hold at ``sample_period``
(``discrete_update``). ``mode = "continuous"`` runs the same PID in continuous time (no holds,
no quantisers, no dead zone), the limit of the digital one as T_s -> 0.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jax import Array

from towjax.analysis.metrics import masked_max, masked_mean, window_mask
from towjax.core import Column, System
from towjax.core.system import DEG, angle, si
from towjax.physics.foils import fin_force, hull_viscous_wrench
from towjax.physics.pendulum_tow import constrained_acceleration, link_drag, surface_pivot_motion
from towjax.physics.pid_digital import pid_update, quantise, rate_limited_servo, saturate
from towjax.physics.pigtail_spring_damper import cable_spring_force, spring_damper_force
from towjax.physics.rigid_body_6dof import (
    body_to_inertial,
    euler_rates_matrix,
    generalised_inertia,
    gravity_wrench,
    kirchhoff_accelerations,
)
from towjax.physics.towline_elastic import ElasticLine, LineRates, line_derivatives
from towjax.physics.wave_kinematics import WaveComponents

HALF_DEG = 0.5 / DEG
ONE_DEG = 1.0 / DEG


class Hull(eqx.Module):
    """Rigid body and hull hydrodynamics: ``mass`` [kg], ``weight`` W and ``buoyancy`` B [N],
    ``r_cg`` (3,) [m], ``inertia_cb`` (3, 3) [kg m^2] about the CB, ``added_mass`` (6, 6) (hull and
    fins), ``area`` S [m^2] and ``length`` L [m] of the hull coefficients ``cd0``, ``cd_alpha``,
    ``cl_alpha``, ``cm_alpha`` (``towjax.physics.foils.hull_viscous_wrench``), ``tow_point`` (3,) [m] body."""

    mass: Array
    weight: Array
    buoyancy: Array
    r_cg: Array
    inertia_cb: Array
    added_mass: Array
    area: Array
    length: Array
    cd0: Array
    cd_alpha: Array
    cl_alpha: Array
    cm_alpha: Array
    tow_point: Array


class Fins(eqx.Module):
    """Four fins (starboard plane, port plane, upper and lower vertical fin): ``position`` (4, 3)
    [m] body (centres of pressure), ``normal`` (4, 3), ``area`` [m^2], ``cl_alpha`` [1/rad],
    ``aspect_ratio`` [-] (effective, with the hull as reflection plane), ``span_efficiency``,
    ``cd0``, ``stall_angle`` [rad] (``towjax.physics.foils.fin_force``)."""

    position: Array
    normal: Array
    area: Array
    cl_alpha: Array
    aspect_ratio: Array
    span_efficiency: Array
    cd0: Array
    stall_angle: Array


class Actuator(eqx.Module):
    """Stern-plane servos: ``limit`` [rad], ``rate_limit`` [rad/s] (at the plane), ``time_constant``
    [s], ``encoder_resolution`` [rad] (at the plane)."""

    limit: Array
    rate_limit: Array
    time_constant: Array
    encoder_resolution: Array


class PIDGains(eqx.Module):
    """Eq. (1): ``gain`` Kc [-], ``integral_time`` Ti [s], ``derivative_time`` Td [s]."""

    gain: Array
    integral_time: Array
    derivative_time: Array


class Controller(eqx.Module):
    """``pitch``, ``roll`` gains; ``feedback`` 1.0 (closed loop) or 0.0 (static commands only);
    ``sensor_resolution`` [rad] (vertical gyro), ``dead_zone`` [rad] (half width),
    ``static_elevator``, ``static_aileron`` [rad] (the operator's trim)."""

    pitch: PIDGains
    roll: PIDGains
    feedback: Array
    sensor_resolution: Array
    dead_zone: Array
    static_elevator: Array
    static_aileron: Array


class Tow(eqx.Module):
    """``speed`` U [m/s]; main catenary ``link_length`` [m], lumped normal ``link_drag_area`` [m^2];
    depressor ``depressor_mass`` [kg] (added mass included), ``depressor_wet_weight`` [N],
    ``depressor_drag_area`` [m^2]; pigtail ``stiffness`` [N/m], ``damping`` [N s/m], ``rest_length``
    [m], ``pigtail_drag_area`` [m^2] (C_dn d l / 2: the spring pigtail's normal drag lumped at
    each end, ``towjax.physics.pigtail_spring_damper``); Baumgarte constants ``baumgarte`` (2,) [1/s];
    the cable law's (``TowfishSystem.pigtail_law = "cable"``) ``pigtail_length`` l [m],
    ``pigtail_axial_stiffness`` EA [N], ``damping_ratio`` zeta [-] and ``surge_mass`` m [kg] (the
    towfish's, with its surge added mass)."""

    speed: Array
    link_length: Array
    link_drag_area: Array
    depressor_mass: Array
    depressor_wet_weight: Array
    depressor_drag_area: Array
    stiffness: Array
    damping: Array
    rest_length: Array
    pigtail_drag_area: Array
    baumgarte: Array
    pigtail_length: Array
    pigtail_axial_stiffness: Array
    damping_ratio: Array
    surge_mass: Array


class WorkingRange(eqx.Module):
    """The instrument's working range: ``roll``, ``pitch`` [rad] (|angle| beyond either anywhere in a
    run: status ``out_of_range``, ``TowfishSystem.out_of_range``)."""

    roll: Array
    pitch: Array


IMPLICIT_RHO_INF = 0.5  # generalised-alpha's spectral radius at infinity (towline_implicit), as seed 001's
IMPLICIT_NEWTON_ITERATIONS = 2
IMPLICIT_DT = 0.02  # s, the default implicit step: the angle metrics within 0.02 deg of RK4 (docs/towline_elastic.md)


def implicit_step(system: TowfishSystem, t: Array, y: Any, h: Array | float) -> Any:
    """One step of size ``h`` [s] with the elastic pigtail implicit (``towline_implicit``,
    generalised-alpha with a block-tridiagonal Newton solve) and the towfish, depressor, planes and
    PID explicit (RK4), staggered (``analysis.fixed_step.staggered_line_step``):
    (1) predictor, the bodies by RK4 over the step with the pigtail's interior nodes coasting at
    their velocity; (2) one generalised-alpha step of the pigtail with its ends (the depressor and
    the nose) at y_n and at the predicted bodies; (3) corrector, the bodies again by RK4 from y_n with
    the nodes moving linearly to the line step's result. The state's ``pigtail`` carries
    ``acceleration`` (N - 1, 3) [m/s^2], the algorithmic one."""
    from towjax.analysis.fixed_step import staggered_line_step
    from towjax.physics.towline_implicit import EndStates

    pig = y["pigtail"]
    base = {**y, "pigtail": {"position": pig["position"], "velocity": pig["velocity"]}}

    def ends(u: Any) -> EndStates:
        nose, nose_vel = system.nose(u)
        return EndStates(u["depressor"]["position"], u["depressor"]["velocity"], nose, nose_vel)

    corrected, x1, v1, a1 = staggered_line_step(
        system.vector_field, lambda k, xd, vd: {**k, "pigtail": {"position": xd, "velocity": vd}}, ends,
        system.pigtail_line, (pig["position"], pig["velocity"], pig["acceleration"]), t, base, h,
        rho_inf=IMPLICIT_RHO_INF, newton_iterations=IMPLICIT_NEWTON_ITERATIONS,
    )  # fmt: skip
    return {**corrected, "pigtail": {"position": x1, "velocity": v1, "acceleration": a1}}


def _mix(system: TowfishSystem, u_pitch: Array, u_roll: Array) -> Array:
    c = system.controller
    de = c.static_elevator - c.feedback * u_pitch
    da = c.static_aileron - c.feedback * u_roll
    return jnp.stack([de + da, de - da])


class TowfishSystem(System):
    """Parameters of the two-stage towfish (module docstring). Static: ``period`` (the sample
    period [s], None in continuous mode), ``mode`` ("digital" | "continuous"), ``nonlinearity``
    ("exact" | "smooth" | "ste", ``towjax.physics.pid_digital``), ``pigtail_model`` ("spring" |
    "elastic"), ``pigtail_law`` (the spring pigtail's: "linear" the paper's spring-damper, "cable"
    the elastic parabolic cable's chord-tension relation under its own normal drag,
    ``towjax.physics.pigtail_spring_damper``); ``pigtail_line`` the elastic pigtail's
    ``ElasticLine`` (None with the spring); ``integrator`` "rk4" (the engine's RK4 of
    ``vector_field``) or, with the elastic pigtail, "implicit" (``implicit_step``, issue 31)."""

    hull: Hull
    fins: Fins
    actuator: Actuator
    controller: Controller
    tow: Tow
    waves: WaveComponents
    density: Array
    gravity: Array
    working_range: WorkingRange
    pigtail_line: ElasticLine | None = None
    period: float | None = eqx.field(static=True, default=0.1)
    mode: str = eqx.field(static=True, default="digital")
    nonlinearity: str = eqx.field(static=True, default="exact")
    pigtail_model: str = eqx.field(static=True, default="spring")
    pigtail_law: str = eqx.field(static=True, default="linear")
    integrator: str = eqx.field(static=True, default="rk4")

    channels = {
        "roll": angle("roll_deg", "towfish roll phi, starboard down positive"),
        "pitch": angle("pitch_deg", "towfish pitch theta, nose up positive"),
        "yaw": angle("yaw_deg", "towfish yaw psi from north"),
        "depth": si("m", "depth_m", "towfish depth (CB below the mean surface)"),
        "plane_starboard": angle("plane_starboard_deg", "starboard stern plane, trailing edge down positive"),
        "plane_port": angle("plane_port_deg", "port stern plane, trailing edge down positive"),
        "pigtail_tension": si("N", "pigtail_tension_N", "pigtail pull on the towfish's nose"),
        "catenary_tension": si("N", "catenary_tension_N", "main catenary (pendulum link) tension"),
        "depressor_depth": si("m", "depressor_depth_m", "depressor depth"),
        "surge_speed": si("m/s", "surge_speed_mps", "towfish body surge velocity u"),
    }
    metric_units = {
        "roll_mean": "rad", "pitch_mean": "rad", "roll_max_abs": "rad", "pitch_max_abs": "rad",
        "roll_std": "rad", "pitch_std": "rad", "rms_tilt": "rad", "pitch_outside_half_deg": "-",
        "roll_outside_half_deg": "-", "outside_one_deg": "-", "pitch_excursions_per_100s": "1/(100 s)",
        "roll_excursions_per_100s": "1/(100 s)", "spec_met": "-", "plane_rms": "rad",
    }  # fmt: skip
    metric_columns = {
        "roll_mean_deg": Column("deg", "mean roll in the window"),
        "pitch_mean_deg": Column("deg", "mean pitch in the window"),
        "roll_max_abs_deg": Column("deg", "largest |roll| in the window"),
        "pitch_max_abs_deg": Column("deg", "largest |pitch| in the window"),
        "roll_std_deg": Column("deg", "standard deviation of roll (the fluctuation about the bias)"),
        "pitch_std_deg": Column("deg", "standard deviation of pitch"),
        "rms_tilt_deg": Column("deg", "RMS of sqrt(roll^2 + pitch^2)"),
        "pitch_outside_half_deg": Column("-", "fraction of the window with |pitch| > 0.5 deg"),
        "roll_outside_half_deg": Column("-", "fraction of the window with |roll| > 0.5 deg"),
        "outside_one_deg": Column("-", "fraction of the window with |roll| or |pitch| > 1 deg"),
        "pitch_excursions_per_100s": Column("1/(100 s)", "up-crossings of |pitch| = 0.5 deg per 100 s (Fig. 14)"),
        "roll_excursions_per_100s": Column("1/(100 s)", "up-crossings of |roll| = 0.5 deg per 100 s"),
        "spec_met": Column("bool", "|roll| and |pitch| within 1 deg throughout the window"),
        "plane_rms_deg": Column("deg", "RMS stern-plane deflection"),
    }

    # -- dynamics -----------------------------------------------------------------------------
    def pigtail_forces(self, y: Any, nose: Array, nose_vel: Array) -> tuple[Array, Array, Array, LineRates | None]:
        """(force on the towfish (3,) NED [N], force on the depressor (3,) NED [N], the pull on the
        nose [N] (|force on the towfish|: the spring's tension with the half of the cable's normal
        drag lumped on the nose; the elastic line's, which includes the loads of the half element
        lumped on the end node), the elastic line's rates or None) of
        the pigtail between the depressor and the towfish's nose (``nose``, ``nose_vel`` (3,) NED
        [m, m/s])."""
        dep = y["depressor"]
        if self.pigtail_model == "elastic":
            rates = line_derivatives(self.pigtail_line, y["pigtail"]["position"], y["pigtail"]["velocity"],
                                     dep["position"], dep["velocity"], nose, nose_vel, 0.0)  # fmt: skip
            pull = rates.force_on_end_b
            return pull, rates.force_on_end_a, jnp.sqrt(pull @ pull), rates
        d = dep["position"] - nose
        # the cable's normal drag, half of it at each end (pigtail_spring_damper's module docstring)
        drag_nose = link_drag(d, nose_vel, self.density, self.tow.pigtail_drag_area)
        drag_dep = link_drag(d, dep["velocity"], self.density, self.tow.pigtail_drag_area)
        tw = self.tow
        if self.pigtail_law == "cable":  # the normal load q = (|f_a| + |f_b|) / l: the same drag
            q = (jnp.sqrt(drag_nose @ drag_nose) + jnp.sqrt(drag_dep @ drag_dep)) / tw.pigtail_length
            axial = cable_spring_force(nose, nose_vel, dep["position"], dep["velocity"], tw.pigtail_length, q,
                                       tw.pigtail_axial_stiffness, tw.damping_ratio, tw.surge_mass)  # fmt: skip
        else:
            axial = spring_damper_force(nose, nose_vel, dep["position"], dep["velocity"], tw.stiffness,
                                        tw.damping, tw.rest_length)  # fmt: skip
        pull = axial + drag_nose
        on_depressor = -axial + drag_dep
        return pull, on_depressor, jnp.sqrt(pull @ pull), None

    def fish_wrench(self, t: Array, y: Any) -> tuple[Array, Array, Array, Array, LineRates | None]:
        """(force, moment about the CB) in the body frame on the towfish, the pigtail force on
        the depressor (NED), its tension at the nose [N] and the elastic line's rates (or None)."""
        h, f = self.hull, self.fins
        fish = y["fish"]
        R = body_to_inertial(fish["euler"])
        v, w = fish["velocity"], fish["omega"]
        force, moment = hull_viscous_wrench(v, self.density, h.area, h.length, h.cd0, h.cd_alpha, h.cl_alpha,
                                            h.cm_alpha)  # fmt: skip
        deflection = jnp.concatenate([y["planes"], jnp.zeros(2)])

        def one_fin(pos: Array, normal: Array, delta: Array) -> Array:
            return fin_force(v + jnp.cross(w, pos), normal, delta, self.density, f.area, f.cl_alpha, f.aspect_ratio,
                             f.span_efficiency, f.cd0, f.stall_angle)  # fmt: skip

        fin_forces = jax.vmap(one_fin)(f.position, f.normal, deflection)
        force = force + jnp.sum(fin_forces, axis=0)
        moment = moment + jnp.sum(jnp.cross(f.position, fin_forces), axis=0)
        fg, mg = gravity_wrench(fish["euler"], h.weight, h.buoyancy, h.r_cg)
        nose, nose_vel = self.nose(y)
        pull, on_depressor, tension, rates = self.pigtail_forces(y, nose, nose_vel)
        pull_body = R.T @ pull
        return (force + fg + pull_body, moment + mg + jnp.cross(h.tow_point, pull_body), on_depressor, tension, rates)

    def depressor_acceleration(self, t: Array, y: Any, pigtail_force: Array) -> tuple[Array, Array]:
        """(acceleration (3,) NED [m/s^2], catenary tension [N]) of the depressor."""
        tw = self.tow
        dep = y["depressor"]
        pivot, pivot_vel, pivot_acc = surface_pivot_motion(self.waves, tw.speed, t)
        vel = dep["velocity"]
        d = dep["position"] - pivot
        force = (jnp.stack([0.0 * tw.speed, 0.0 * tw.speed, tw.depressor_wet_weight])
                 - 0.5 * self.density * tw.depressor_drag_area * jnp.sqrt(vel @ vel + 1e-12) * vel
                 + link_drag(d, vel, self.density, tw.link_drag_area) + pigtail_force)  # fmt: skip
        return constrained_acceleration(dep["position"], vel, pivot, pivot_vel, pivot_acc, tw.depressor_mass, force,
                                        tw.link_length, tw.baumgarte[0], tw.baumgarte[1])  # fmt: skip

    def continuous_command(self, y: Any) -> tuple[Array, Array]:
        """(plane commands (2,), d(integral)/dt (2,)) of the continuous-time PID."""
        c, fish = self.controller, y["fish"]
        e = -jnp.stack([fish["euler"][1], fish["euler"][0]])
        rates = euler_rates_matrix(fish["euler"]) @ fish["omega"]
        e_dot = -jnp.stack([rates[1], rates[0]])
        gains = [c.pitch, c.roll]
        kc = jnp.stack([g.gain for g in gains])
        ti = jnp.stack([g.integral_time for g in gains])
        td = jnp.stack([g.derivative_time for g in gains])
        u = kc * (e + y["pid"]["integral"] / ti + td * e_dot)
        cmd = saturate(_mix(self, u[0], u[1]), self.actuator.limit, self.nonlinearity)
        return cmd, c.feedback * e

    def vector_field(self, t: Array, y: Any) -> Any:
        fish = y["fish"]
        R = body_to_inertial(fish["euler"])
        force, moment, on_depressor, _, rates = self.fish_wrench(t, y)
        inertia = generalised_inertia(self.hull.mass, self.hull.inertia_cb, self.hull.r_cg, self.hull.added_mass)
        v_dot, w_dot = kirchhoff_accelerations(inertia, fish["velocity"], fish["omega"], force, moment)
        dep_acc, _ = self.depressor_acceleration(t, y, on_depressor)
        if self.mode == "continuous":
            command, integral_dot = self.continuous_command(y)
        else:
            command, integral_dot = y["pid"]["command"], jnp.zeros(2)
        a = self.actuator
        planes_dot = rate_limited_servo(y["planes"], command, a.time_constant, a.rate_limit, self.nonlinearity)
        out = {
            "fish": {"position": R @ fish["velocity"], "euler": euler_rates_matrix(fish["euler"]) @ fish["omega"],
                     "velocity": v_dot, "omega": w_dot},
            "depressor": {"position": y["depressor"]["velocity"], "velocity": dep_acc},
            "planes": planes_dot,
            "pid": {"command": jnp.zeros(2), "integral": integral_dot, "previous": jnp.zeros(2)},
        }  # fmt: skip
        if rates is not None:
            out["pigtail"] = {"position": rates.node_position_dot, "velocity": rates.node_velocity_dot}
        return out

    @property
    def sample_period(self) -> float | None:
        return self.period if self.mode == "digital" else None

    @property
    def fixed_step_method(self) -> Any:
        """None (the engine's RK4) but for ``integrator = "implicit"``: ``implicit_step``."""
        if self.integrator != "implicit":
            return None
        return lambda t, y, dt: implicit_step(self, t, y, dt)

    def nose(self, y: Any) -> tuple[Array, Array]:
        """(position, velocity) (3,) NED of the towfish's nose, the pigtail's end b."""
        fish = y["fish"]
        R = body_to_inertial(fish["euler"])
        point = self.hull.tow_point
        return fish["position"] + R @ point, R @ (fish["velocity"] + jnp.cross(fish["omega"], point))

    def discrete_update(self, t: Array, y: Any) -> Any:
        """One controller sample (module docstring of ``towjax.physics.pid_digital``)."""
        c, a, m = self.controller, self.actuator, self.nonlinearity
        euler = y["fish"]["euler"]
        e = -jnp.stack([euler[1], euler[0]])  # (pitch, roll)
        gains = [c.pitch, c.roll]
        kc = jnp.stack([g.gain for g in gains])
        ti = jnp.stack([g.integral_time for g in gains])
        td = jnp.stack([g.derivative_time for g in gains])
        u, integral, e_d = pid_update(e, y["pid"]["integral"], y["pid"]["previous"], kc, ti, td, self.period,
                                      c.sensor_resolution, c.dead_zone, a.limit, m)  # fmt: skip
        integral = jnp.where(c.feedback > 0, integral, y["pid"]["integral"])
        command = quantise(saturate(_mix(self, u[0], u[1]), a.limit, m), a.encoder_resolution, m)
        return {**y, "pid": {"command": command, "integral": integral, "previous": e_d}}

    def consistent_initial_state(self, y0: Any) -> Any:
        """``y0`` with the PID integrators holding its plane angles for this system's gains (the
        start of ``build.initial_state``): per channel integral = u Ti / Kc, u = static command -
        the state's elevator (aileron), delta_e = (delta_s + delta_p) / 2, delta_a = (delta_s -
        delta_p) / 2; unchanged without feedback (the integrators then stay as built, at zero).
        The tuner calls it for each trial of the gains, so a trial starts from the trim held by
        its own integrators, as a case built with those gains does. The trim itself (positions,
        attitude, plane angles) depends on the hull, fin, tow and pigtail leaves but on no leaf of
        the controller, and is kept: a tuned physical leaf would need the static solve
        (``build.static_equilibrium``) inside the objective, which this does not do."""
        c = self.controller
        planes = y0["planes"]
        de, da = (planes[0] + planes[1]) / 2.0, (planes[0] - planes[1]) / 2.0
        u = jnp.stack([c.static_elevator - de, c.static_aileron - da])
        ti = jnp.stack([c.pitch.integral_time, c.roll.integral_time])
        kc = jnp.maximum(jnp.stack([c.pitch.gain, c.roll.gain]), 1e-12)
        integral = jnp.where(c.feedback > 0, u * ti / kc, y0["pid"]["integral"])
        return {**y0, "pid": {**y0["pid"], "integral": integral}}

    def outputs(self, t: Array, y: Any) -> dict[str, Array]:
        _, _, on_depressor, tension, _ = self.fish_wrench(t, y)
        _, link_tension = self.depressor_acceleration(t, y, on_depressor)
        e = y["fish"]["euler"]
        return {
            "roll": e[0], "pitch": e[1], "yaw": e[2], "depth": y["fish"]["position"][2],
            "plane_starboard": y["planes"][0], "plane_port": y["planes"][1], "pigtail_tension": tension,
            "catenary_tension": link_tension, "depressor_depth": y["depressor"]["position"][2],
            "surge_speed": y["fish"]["velocity"][0],
        }  # fmt: skip

    def diverged(self, channels: Any) -> Array:
        """The numerical divergence test: roll beyond 1.5 rad or pitch beyond 1.2 rad (the Euler
        angles' singularity at 90 deg of pitch near; the state no longer means a towed body)."""
        big = (jnp.max(jnp.abs(channels["roll"]), axis=0) > 1.5) | (jnp.max(jnp.abs(channels["pitch"]), axis=0) > 1.2)
        return big

    def out_of_range(self, channels: Any) -> Array:
        """The instrument's working range (``working_range``, 15 deg of roll and 20 deg of pitch by
        default): a run whose |roll| or |pitch| exceeds it anywhere is flagged ``out_of_range``, its
        metrics kept (a tumbling towfish, or the passive tow's -22.6 deg roll bias)."""
        w = self.working_range
        roll = jnp.max(jnp.abs(channels["roll"]), axis=0) > w.roll
        return roll | (jnp.max(jnp.abs(channels["pitch"]), axis=0) > w.pitch)

    # -- metrics ------------------------------------------------------------------------------
    def metrics(self, ts: Array, channels: Any, window_start: Array | float) -> dict[str, Array]:
        return tilt_metrics(ts, channels, window_start)

    def metric_table(self, raw: Any) -> dict[str, np.ndarray]:
        out = {}
        for name, unit in self.metric_units.items():
            value = np.asarray(raw[name])
            if unit == "rad":
                out[f"{name}_deg"] = value * DEG
            elif name == "spec_met":
                out[name] = value > 0.5
            else:
                out[name] = value
        return out


def tilt_metrics(ts: Array, channels: Any, window_start: Array | float) -> dict[str, Array]:
    """The spec's reductions of one run (SI, radians) over t >= ``window_start`` (module tables)."""
    m = window_mask(ts, window_start)
    roll, pitch = channels["roll"], channels["pitch"]
    # the window's length: its n samples span n - 1 save intervals (the up-crossings are counted over
    # those intervals), 150 s from 50 to 200 s, not n dt = 150.2 s
    duration = jnp.maximum((jnp.sum(m) - 1) * (ts[1] - ts[0]), 1e-9)

    def std(x: Array) -> Array:
        mean = masked_mean(x, m)
        return jnp.sqrt(masked_mean((x - mean) ** 2, m))

    def excursions(x: Array) -> Array:
        out = jnp.abs(x) > HALF_DEG
        up = out[1:] & ~out[:-1] & m[1:] & m[:-1]
        return 100.0 * jnp.sum(up) / duration

    outside_one = (jnp.abs(roll) > ONE_DEG) | (jnp.abs(pitch) > ONE_DEG)
    planes = jnp.stack([channels["plane_starboard"], channels["plane_port"]])
    return {
        "roll_mean": masked_mean(roll, m), "pitch_mean": masked_mean(pitch, m),
        "roll_max_abs": masked_max(jnp.abs(roll), m), "pitch_max_abs": masked_max(jnp.abs(pitch), m),
        "roll_std": std(roll), "pitch_std": std(pitch),
        "rms_tilt": jnp.sqrt(masked_mean(roll**2 + pitch**2, m)),
        "pitch_outside_half_deg": masked_mean((jnp.abs(pitch) > HALF_DEG).astype(float), m),
        "roll_outside_half_deg": masked_mean((jnp.abs(roll) > HALF_DEG).astype(float), m),
        "outside_one_deg": masked_mean(outside_one.astype(float), m),
        "pitch_excursions_per_100s": excursions(pitch), "roll_excursions_per_100s": excursions(roll),
        "spec_met": (masked_mean(outside_one.astype(float), m) == 0).astype(float),
        "plane_rms": jnp.sqrt(masked_mean(jnp.mean(planes**2, axis=0), m)),
    }  # fmt: skip


def with_nonlinearity(system: TowfishSystem, nonlinearity: str) -> TowfishSystem:
    """The same system with another static nonlinearity mode (``towjax.physics.pid_digital.MODES``)."""
    return dataclasses.replace(system, nonlinearity=nonlinearity)


__all__ = ["Actuator", "Controller", "Fins", "Hull", "PIDGains", "Tow", "TowfishSystem", "WorkingRange",
           "tilt_metrics", "with_nonlinearity"]  # fmt: skip
