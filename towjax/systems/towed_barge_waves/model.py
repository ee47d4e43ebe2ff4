"""A barge towed in regular waves by a tug moving at constant velocity, on a single elastic towline
or a bridle (seeds 002 and 003: Fitriadhy et al., CFD of a towed barge in head waves).

Frames and state. Earth axes NED (X north, Y east, Z down); the tug's tow point moves north at
the constant speed U [m/s] (the seeds' prescribed "sphere"), p_tug(t) = p_tug(0) + (U t, 0, 0).
The barge's motions are the seakeeping perturbations eta = (x, y, z, phi, theta, psi) [m, rad]
of its reference point (waterline amidships, the database's; centre of gravity there) from a
frame moving north at U: its position is r(t) = (X_0 + U t + x, y, z), its attitude the ZYX Euler
angles (phi roll, theta pitch bow up, psi yaw to starboard), body axes x forward, y starboard,
z down. State ``{"eta": (6,), "nu": (6,) = d eta/dt, "x": (n,) radiation memory}``; DOFs that
are not ``free`` stay zero (seed 002's CFD frees surge, heave and pitch only).

Equation of motion (Cummins 1962, with the fitted memory model of ``physics.radiation``) over the
free DOFs f:

    (M + A_inf)_ff nu_dot_f + mu_f = f_hs + f_wave + f_hull + f_line,   mu = C_r x,  x_dot = A_r x + B_r nu_f

- f_hs = -C eta: linear hydrostatics of the database (``physics.hydrostatics``);
- f_wave: first-order excitation of the database at the encounter frequency, the phase taken at
  the barge's actual position (``physics.wave_excitation``), ramped in over ``ramp`` seconds
  (a half cosine) so that the start is smooth;
- f_hull: the calm-water manoeuvring forces of the MMG hull (``physics.hull_mmg``, seed 000's
  derivatives) at the body velocities u_b = (U + x_dot) cos psi + y_dot sin psi,
  v_b = -(U + x_dot) sin psi + y_dot cos psi, r = psi_dot, turned into earth axes; in surge this is
  the resistance X'uu that the mean towline tension balances (or, with ``resistance``, the
  ITTC-1957 viscous resistance of ``physics.ship_resistance`` in its place), in sway and yaw the
  lift and Munk moment that make a towed barge slew. The MMG sway equation (m + m_y) v_dot + (m + m_x) u r = Y_H,
  written in earth axes with the database's added mass, leaves (m_y - m_x) u_b r on the right;
- f_line: the main towline as the seeds' spring (``physics.towline_spring``) from the tug's tow
  point to the barge's tow point, or to the apex of a bridle (``physics.bridle``) whose legs pull
  on two bow points; forces at body points r + R p give moments (R p) x F about the reference.
  With ``line_weight`` w_s [N/m] the main line (single, or to the bridle's apex) hangs as a
  quasi-static elastic catenary (``towline_spring.catenary_force``, EA = k l_0): its sag pulls
  the bow down and tilts the pull, by amounts that change with the line's length and the tow
  points' heights.

The database and the MMG hull are scaled together (Froude, ``hydro``): a model-scale case runs
in model units end to end. Forward speed enters the wave loads through the encounter frequency
(the zero-speed radiation and diffraction coefficients at w_e: the usual low-speed approximation)
and, with ``speed_memory`` (``barge.forward_speed = "stf"``), through the forward-speed terms of
the vertical-plane radiation of Salvesen, Tuck & Faltinsen (1970, "Ship motions and sea loads",
SNAME Trans. 78; strip theory without the transom terms). A section at x (forward) of a hull
moving at U with heave z (down) and pitch theta (bow up) moves through the water, which passes
it at -U, with the vertical velocity w = z_dot - x theta_dot + U theta, and feels
-(d/dt - U d/dx)[m(x) w] with m the section's complex added mass. Integrated over the length
(the ends' terms dropped), in the time domain and with the 3-D database in place of the strips:

    heave-column input of the memory:  nu_eff = nu + U theta e_heave
    radiation force:                   -A_inf nu_eff_dot - C_r x,   x_dot = A_r x + B_r nu_eff
    pitch moment, in addition:         + U P_heave,   P = A_inf nu_eff + C_r A_r^-1 x

P is the heave row of the fluid's momentum m nu_eff (K(s) / s has the realisation C_r A_r^-1
because every block's static gain is removed, ``radiation.fit_radiation(zero_dc=True)``). In the
frequency domain this is STF's A35 - U B33 / w^2, B35 + U A33, A53 + U B33 / w^2, B53 - U A33,
A55 + U^2 A33 / w^2, B55 + U^2 B33 / w^2 (``linear.speed_corrected``). Sway, roll and yaw keep
their zero-speed radiation: their speed terms (the Munk moment, the sway-yaw lift) are the MMG
hull's, measured at speed, and would count twice. With ``speed_diffraction`` (``"stf"``; not
``"stf_radiation"``) the excitation gets STF's speed term too: the diffraction pitch moment gains
-U / (i w_e) F_D,3, -U times the time integral of the heave diffraction force
(``physics.wave_excitation.diffraction_speed_moment``; F_D = F - F_FK from the database's
Froude-Krylov table); the Froude-Krylov part has none. See docs/towed_barge_waves.md for every
assumption.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jax import Array

from towjax.analysis.metrics import half_range, masked_max, masked_mean, window_mask
from towjax.core import Column, System
from towjax.core.system import angle, si
from towjax.hydro.database import HydroDatabase
from towjax.physics.bridle import Bridle, bridle_loads, rigid_apex
from towjax.physics.hull_mmg import Hull, hull_forces
from towjax.physics.hydrostatics import restoring_force
from towjax.physics.radiation import RadiationStateSpace, memory_derivative, memory_force
from towjax.physics.rigid_body_6dof import body_to_inertial
from towjax.physics.ship_resistance import ViscousResistance, viscous_resistance
from towjax.physics.towline_spring import SpringLine, catenary_force, spring_force
from towjax.physics.wave_excitation import diffraction_speed_moment, wave_excitation_force
from towjax.physics.wave_kinematics import WaveComponents

DOF_NAMES: tuple[str, ...] = ("surge", "sway", "heave", "roll", "pitch", "yaw")
DEG = 180.0 / np.pi


def rotation(phi: Array, theta: Array, psi: Array) -> Array:
    """R (3, 3) from body to earth axes, ZYX Euler angles (Fossen 2011, eq. 2.18):
    ``physics.rigid_body_6dof.body_to_inertial``."""
    return body_to_inertial(jnp.stack([phi, theta, psi]))


class TowedBargeWaves(System):
    """Parameters of one case (module docstring). Every number is an array leaf; ``free`` (the
    indices of the free DOFs into surge..yaw) and the presence of ``bridle`` are structure."""

    db: HydroDatabase  # scaled to the case's scale
    radiation: RadiationStateSpace  # over the free DOFs
    waves: WaveComponents  # one regular component (or more)
    hull: Hull  # MMG derivatives (primed) and the scaled dimensions
    mass: Array  # (6, 6) rigid-body mass matrix about the reference point [kg, kg m^2]
    speed: Array  # U [m/s], the tug's constant speed north
    main: SpringLine  # the main towline
    tow_point: Array  # (3,) body-frame tow point of a single line [m]
    tug_point0: Array  # (3,) earth-fixed tug tow point at t = 0 [m]
    origin_x: Array  # X_0 [m]: the barge reference point's north position at t = 0 for x = 0
    ramp: Array  # [s] wave ramp duration
    bridle: Bridle | None
    free: tuple[int, ...] = eqx.field(static=True)
    # None: the MMG hull's constant X'uu; a curve: the ITTC-1957 viscous resistance in its place
    resistance: ViscousResistance | None = None
    # None: the seeds' massless spring; w_s [N/m]: the single line hung as an elastic catenary
    line_weight: Array | None = None
    # None: zero-speed radiation at w_e; C_r A_r^-1 (m, n): the STF forward-speed terms (docstring)
    speed_memory: Array | None = None
    # True: STF's forward-speed term of the diffraction pitch moment too (needs speed_memory's DOFs)
    speed_diffraction: bool = eqx.field(static=True, default=False)

    channels = {
        "surge": si("m", "surge_m", "surge x of the reference point from the frame moving at U"),
        "sway": si("m", "sway_m", "sway y (east, starboard), earth axes"),
        "heave": si("m", "heave_m", "heave z, positive DOWN (database axes)"),
        "roll": angle("roll_deg", "roll phi, starboard down"),
        "pitch": angle("pitch_deg", "pitch theta, bow up"),
        "yaw": angle("yaw_deg", "yaw psi, bow to starboard"),
        "tension": si("N", "tension_N", "main towline tension (at the barge's end)"),
        "leg_tension_port": si("N", "leg_tension_port_N", "port bridle leg tension (0 for a single line)"),
        "leg_tension_starboard": si("N", "leg_tension_starboard_N", "starboard bridle leg tension (0 single line)"),
        "apex_offset": si("m", "apex_offset_m", "distance of the bridle apex from its rigid body-fixed position"),
    }
    metric_columns = {
        "heave_amplitude_m": Column("m", "half the peak-to-peak heave in the window"),
        "pitch_amplitude_deg": Column("deg", "half the peak-to-peak pitch in the window"),
        "sway_amplitude_m": Column("m", "half the peak-to-peak sway in the window"),
        "yaw_amplitude_deg": Column("deg", "half the peak-to-peak yaw in the window"),
        "surge_amplitude_m": Column("m", "half the peak-to-peak surge in the window"),
        "yaw_mean_deg": Column("deg", "mean yaw in the window"),
        "sway_mean_m": Column("m", "mean sway in the window"),
        "tension_max_N": Column("N", "largest main towline tension in the window"),
        "tension_mean_N": Column("N", "mean main towline tension in the window"),
        "tension_amplitude_N": Column("N", "half the peak-to-peak main towline tension in the window"),
        "heave_over_wave_amplitude": Column("-", "heave amplitude / wave amplitude (the heave RAO)"),
        "pitch_over_wave_slope": Column("-", "pitch amplitude / (k a) (the pitch RAO)"),
        "encounter_frequency_rad_per_s": Column("rad/s", "w_e = w - k U cos(mu) of the first wave component"),
    }
    metric_units = {
        "heave_amplitude": "m", "pitch_amplitude": "rad", "sway_amplitude": "m", "yaw_amplitude": "rad",
        "surge_amplitude": "m", "yaw_mean": "rad", "sway_mean": "m", "tension_max": "N", "tension_mean": "N",
        "tension_amplitude": "N",
    }  # fmt: skip

    # ---- kinematics and loads -------------------------------------------------------------------

    def reference_position(self, t: Array, eta: Array) -> Array:
        """r(t) (3,) [m], earth-fixed position of the reference point."""
        return jnp.stack([self.origin_x + self.speed * t + eta[0], eta[1], eta[2]])

    def tug_position(self, t: Array) -> Array:
        """The tug's tow point (3,) [m] at time ``t``."""
        return self.tug_point0 + jnp.stack([self.speed * t, 0.0 * t, 0.0 * t])

    def line_loads(self, t: Array, eta: Array, nu: Array) -> tuple[Array, dict[str, Array]]:
        """The towline's generalised force (6,) [N, N m] about the reference point (earth axes)
        and its channels (tensions, apex offset)."""
        rot = rotation(eta[3], eta[4], eta[5])
        r = self.reference_position(t, eta)
        tug = self.tug_position(t)
        omega = nu[3:]  # small-angle body rates (earth axes)
        if self.bridle is None:
            arm = rot @ self.tow_point
            v_att = jnp.stack([self.speed + nu[0], nu[1], nu[2]]) + jnp.cross(omega, arm)
            v_tug = jnp.stack([self.speed, 0.0, 0.0])
            if self.line_weight is None:
                force, tension = spring_force(self.main, tug, r + arm, v_tug, v_att)
            else:
                force, tension = catenary_force(self.main, self.line_weight, tug, r + arm, v_tug, v_att)
            gen = jnp.concatenate([force, jnp.cross(arm, force)])
            zero = jnp.zeros_like(tension)
            return gen, {"tension": tension, "leg_tension_port": zero, "leg_tension_starboard": zero,
                         "apex_offset": zero}  # fmt: skip
        arms = self.bridle.bow_points @ rot.T  # (2, 3)
        guess = r + rot @ rigid_apex(self.bridle)
        loads = bridle_loads(self.bridle, self.main, tug, r + arms, guess, self.line_weight)
        force = jnp.sum(loads.leg_forces, axis=0)
        moment = jnp.sum(jnp.cross(arms, loads.leg_forces), axis=0)
        offset = jnp.sqrt(jnp.sum((loads.apex - guess) ** 2))
        return jnp.concatenate([force, moment]), {
            "tension": loads.main_tension, "leg_tension_port": loads.leg_tensions[0],
            "leg_tension_starboard": loads.leg_tensions[1], "apex_offset": offset,
        }  # fmt: skip

    def hull_loads(self, eta: Array, nu: Array) -> Array:
        """The MMG calm-water forces (6,) in earth axes (surge, sway, yaw; module docstring)."""
        psi = eta[5]
        c, s = jnp.cos(psi), jnp.sin(psi)
        xd = self.speed + nu[0]
        u_b, v_b, r = xd * c + nu[1] * s, -xd * s + nu[1] * c, nu[5]
        rho = self.db.water_density
        if self.resistance is None:
            x_h, y_h, n_h = hull_forces(self.hull, rho, u_b, v_b, r)
        else:  # the resistance curve replaces the X'uu u|u| term (the drift and yaw terms stay)
            x_h, y_h, n_h = hull_forces(eqx.tree_at(lambda h: h.Xuu, self.hull, 0.0 * self.hull.Xuu), rho, u_b, v_b, r)
            x_h = x_h - viscous_resistance(self.resistance, rho, u_b)
        mass_scale = 0.5 * rho * self.hull.length**2 * self.hull.draft
        y_h = y_h + (self.hull.my - self.hull.mx) * mass_scale * u_b * r
        z = jnp.zeros_like(x_h)
        return jnp.stack([x_h * c - y_h * s, x_h * s + y_h * c, z, z, z, n_h])

    def wave_loads(self, t: Array, eta: Array) -> Array:
        """First-order wave excitation (6,) [N, N m], ramped in over ``ramp`` seconds."""
        r = self.reference_position(t, eta)
        f = wave_excitation_force(self.db, self.waves, t, x=r[0], y=r[1], heading=eta[5],
                                  velocity_north=self.speed, velocity_east=0.0)  # fmt: skip
        if self.speed_diffraction:
            f = f + diffraction_speed_moment(self.db, self.waves, t, self.speed, x=r[0], y=r[1], heading=eta[5],
                                             velocity_north=self.speed, velocity_east=0.0)  # fmt: skip
        ramp = jnp.where(t < self.ramp, 0.5 * (1.0 - jnp.cos(jnp.pi * t / jnp.maximum(self.ramp, 1e-9))), 1.0)
        return ramp * f

    def static_loads(self, t: Array, eta: Array, nu: Array) -> Array:
        """Everything but the waves and the radiation memory: hydrostatics, hull, towline (6,)."""
        line, _ = self.line_loads(t, eta, nu)
        return restoring_force(self.db.hydrostatic_stiffness, eta) + self.hull_loads(eta, nu) + line

    # ---- the System interface ---------------------------------------------------------------------

    def radiation_speed_terms(self, eta: Array, nu: Array, x: Array) -> tuple[Array, Array]:
        """(nu_eff (m,), the speed terms' force (m,)) over the free DOFs: the memory's input and the
        forward-speed part of the radiation force, -U A_inf[:, heave] theta_dot + U P_heave e_pitch
        (module docstring). Needs ``speed_memory``; ``vector_field`` calls it only then."""
        nu_f = nu[jnp.asarray(self.free)]
        h, p = self.free.index(2), self.free.index(4)
        u = self.speed
        a_inf = self.radiation.added_mass_inf
        nu_eff = nu_f.at[h].add(u * eta[4])
        momentum = a_inf[h] @ nu_eff + self.speed_memory[h] @ x
        return nu_eff, (-u * nu[4]) * a_inf[:, h] + jnp.zeros_like(nu_f).at[p].set(u * momentum)

    def vector_field(self, t, y):
        eta, nu, x = y["eta"], y["nu"], y["x"]
        f = jnp.asarray(self.free)
        force = self.static_loads(t, eta, nu) + self.wave_loads(t, eta)
        inertia = self.mass[f][:, f] + self.radiation.added_mass_inf
        rhs = force[f] - memory_force(self.radiation, x)
        if self.speed_memory is None:  # the zero-speed radiation: nothing added (the default's program)
            nu_eff = nu[f]
        else:
            nu_eff, speed_force = self.radiation_speed_terms(eta, nu, x)
            rhs = rhs + speed_force
        acc = jnp.linalg.solve(inertia, rhs)
        return {"eta": nu, "nu": jnp.zeros(6).at[f].set(acc), "x": memory_derivative(self.radiation, x, nu_eff)}

    def outputs(self, t, y):
        eta = y["eta"]
        _, line = self.line_loads(t, eta, y["nu"])
        return {**{name: eta[i] for i, name in enumerate(DOF_NAMES)}, **line}

    def diverged(self, channels):
        big = (jnp.max(jnp.abs(channels["heave"]), axis=0) > self.hull.length) | (
            jnp.max(jnp.abs(channels["pitch"]), axis=0) > 1.0
        )
        return big | (jnp.max(jnp.abs(channels["yaw"]), axis=0) > 1.5)

    def metrics(self, ts, channels, window_start):
        m = window_mask(ts, window_start)
        amp = {f"{k}_amplitude": half_range(channels[k], m) for k in ("heave", "pitch", "sway", "yaw", "surge")}
        return {
            **amp, "yaw_mean": masked_mean(channels["yaw"], m), "sway_mean": masked_mean(channels["sway"], m),
            "tension_max": masked_max(channels["tension"], m), "tension_mean": masked_mean(channels["tension"], m),
            "tension_amplitude": half_range(channels["tension"], m),
        }  # fmt: skip

    def metric_table(self, raw):
        a = np.asarray(self.waves.amplitude)[..., 0]
        k = np.asarray(self.waves.wavenumber)[..., 0]
        w = np.asarray(self.waves.frequency)[..., 0]
        mu = np.asarray(self.waves.direction)[..., 0]
        out = {
            "heave_amplitude_m": np.asarray(raw["heave_amplitude"]),
            "pitch_amplitude_deg": np.asarray(raw["pitch_amplitude"]) * DEG,
            "sway_amplitude_m": np.asarray(raw["sway_amplitude"]),
            "yaw_amplitude_deg": np.asarray(raw["yaw_amplitude"]) * DEG,
            "surge_amplitude_m": np.asarray(raw["surge_amplitude"]),
            "yaw_mean_deg": np.asarray(raw["yaw_mean"]) * DEG,
            "sway_mean_m": np.asarray(raw["sway_mean"]),
            "tension_max_N": np.asarray(raw["tension_max"]),
            "tension_mean_N": np.asarray(raw["tension_mean"]),
            "tension_amplitude_N": np.asarray(raw["tension_amplitude"]),
            "heave_over_wave_amplitude": np.asarray(raw["heave_amplitude"]) / a,
            "pitch_over_wave_slope": np.asarray(raw["pitch_amplitude"]) / (k * a),
            "encounter_frequency_rad_per_s": np.abs(w - k * np.asarray(self.speed) * np.cos(mu)),
        }
        return out

    def initial_state(self, trim: float | Array = 0.0, yaw: float | Array = 0.0) -> dict[str, Array]:
        """Rest in the moving frame, pitched by ``trim`` [rad] (bow up) and yawed by ``yaw`` [rad]
        (bow to starboard) where those DOFs are free."""
        eta = jnp.zeros(6)
        if 4 in self.free:
            eta = eta.at[4].set(trim)
        if 5 in self.free:
            eta = eta.at[5].set(yaw)
        return {"eta": eta, "nu": jnp.zeros(6), "x": jnp.zeros(self.radiation.order)}

    def equilibrium(self):
        """The steady tow in calm water: Newton on the static loads of the free DOFs (8 steps from
        rest, ``static_jacobians``), the tug at its t = 0 position. Concrete parameters only."""
        return _equilibrium(self)


@eqx.filter_jit
def static_jacobians(system: TowedBargeWaves, eta: Array, nu: Array) -> tuple[Array, Array, Array]:
    """(f_static (6,), d f_static / d eta (6, 6), d f_static / d nu (6, 6)) at t = 0 (jitted once per
    structure): the Newton steps of ``equilibrium`` and the linear model (``linear``) use it."""
    t0 = jnp.asarray(0.0)
    k = jax.jacfwd(lambda e: system.static_loads(t0, e, nu))(eta)
    b = jax.jacfwd(lambda n: system.static_loads(t0, eta, n))(nu)
    return system.static_loads(t0, eta, nu), k, b


def _equilibrium(system: TowedBargeWaves) -> dict[str, Array]:
    f = np.asarray(system.free)
    eta, nu = np.zeros(6), jnp.zeros(6)
    for _ in range(8):
        force, k, _ = static_jacobians(system, jnp.asarray(eta), nu)
        eta[f] -= np.linalg.solve(np.asarray(k)[np.ix_(f, f)], np.asarray(force)[f])
    return {"eta": jnp.asarray(eta), "nu": nu, "x": jnp.zeros(system.radiation.order)}
