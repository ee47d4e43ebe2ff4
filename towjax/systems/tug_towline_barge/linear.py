"""Linear course stability of a tug, towline and towed ship: section 3 of Fitriadhy & Yasukawa (2011).

Three ways to the same question, from the same parameter pytree (``model.TowingSystem``) that the
nonlinear simulation uses; all are pure JAX (jit, vmap, grad).

1. The towed ship alone (section 3.1, ``towed_ship_coefficients``): the tug's tow point moves
   straight at U (with surge acceleration X0''), the towline is straight and inextensible of
   length l, the towed ship has a tow point l_B ahead of its CG. Non-dimensional (primes, with
   L2, d2 and U; time by L2 / U): l' = l / L2, l'_B = l_B / L2, m'2 = volume / ((1/2) L2^2 d2),
   M'x = m'2 + m'x, M'y = m'2 + m'y, I'z = m'2 (kzz / L2)^2 + J'z, and the primed surge
   acceleration X0''' = X0'' L2 / U^2.
   Eqs. (28)-(29) with theta_1, psi_2 ~ e^(lambda t') give the quartic (31)
   D0 l^4 + D1 l^3 + D2 l^2 + D3 l + D4 = 0 with, writing Xt = X'uu - M'x X0''' (the tension
   coefficient: the line pulls with T' = M'x X0''' - X'uu),

       D0 = l' M'y I'z                                                         (32)
       D1 = -l' (M'y N'r + I'z Y'v)     (our copy prints no minus sign)        (33)
       D2 = l' [(M'x - Y'r) N'v + Y'v N'r] - Xt [l'_B M'y (l' + l'_B) + I'z]   (34)
       D3 = Xt [N'r - l'_B (Y'r - M'x + M'y) + (l' + l'_B)(l'_B Y'v - N'v)] - l' N'v M'y X0'''   (35)
       D4 = Xt (l'_B Y'v - N'v - l'_B M'y X0''')                               (36)

   (derived here from (28)-(29); with X0''' = 0 they are the paper's (39), (40), (42)). Stable
   when D0..D4 > 0 (37) and the Hurwitz determinant D = D1 D2 D3 - D1^2 D4 - D0 D3^2 > 0 (38).

2. Tug + towline + towed ship (section 3.2, ``eq50_matrix``): the 7 x 7 system (50),
   x = [v1, r1, theta1_dot, r2, psi1, theta1, psi2] (SI: m/s, rad/s, rad), dx/dt = A x, from
   eqs. (43)-(44) (towed ship, with Y0_dot = U psi1 + v1 + l_T r1) and (48)-(49) (tug with the
   line force F_Ty = Xuu2 U^2 (theta1 - psi1), eq. (47), and the autopilot delta = -G1 psi1 -
   G2 r1 acting through Y_delta1, N_delta1). Dimensional: Y_v = (1/2) rho L d U Y'v,
   Y_r = (1/2) rho L^2 d U Y'r, N_v = (1/2) rho L^2 d U N'v, N_r = (1/2) rho L^3 d U N'r,
   Xuu2 = (1/2) rho L2 d2 X'uu2 [N s^2/m^2], Y_delta = (1/2) rho L d U^2 Y'delta,
   N_delta = (1/2) rho L^2 d U^2 N'delta (Table 4). The coefficients E1..E22 are written out in
   ``eq50_coefficients``; the stability margin is the largest real part of the eigenvalues [1/s].

3. Autodiff (``linearise``): ``jax.jacfwd`` of the nonlinear vector field
   (``tug_towline_barge.vector_field``) about straight towing at the equilibrium speed, i.e. the
   lumped-mass line with N nodes, the MMG rudder and propeller, and the steering machine.

Neutral directions. The positions X1, Y1 never enter the forces (translation invariance): their
rows and columns are dropped. Without heading feedback (G1 * engaged = 0) a uniform rotation of
the whole straight tow is again a straight tow, which gives one exact zero eigenvalue in (50)
and in the Jacobian; it is removed exactly by taking the angles relative to psi1 (and, in the
Jacobian, Y1_dot - U psi1), in which psi1's column vanishes, and dropping psi1's eigenvalue.
The margin is the largest real part of what remains. In the Jacobian the N pairs of towline
modes are nearly undamped (quadratic drag has no linear part about a straight line);
``autodiff_modes`` separates them by their bending weight.

Rudder derivatives. Table 2 gives Y'delta = -0.05, N'delta = 0.025 for the tug, but the rudder
model of the nonlinear simulation (``physics/rudder.py``, eqs. (19)-(24) with Table 3, twin
rudders of 4 m^2 in the propeller race) gives 5-10 times more (9.5 with the default tow_7kn
reading, 5.5 with the tug-alone one; docs/tug_towline_barge.md, "Propulsion and rudder"), and it also adds
to the tug's sway and yaw derivatives (Y'v, N'v, N'r change by +26 %, -67 %, +107 % for the
SL 0.66 tug at the towing speed, first reading). ``rudder_derivatives="model"`` (the default) takes all of them
from ``jax.jacfwd`` of the rudder force at the straight-running state, so that eq. (50) is the
linearisation of the model that ``simulate`` integrates (and agrees with ``linearise``);
``rudder_derivatives="table2"`` is the paper's eq. (45)-(46): hull derivatives of Table 2 for
the tug and Y'delta, N'delta of Table 2.

Printed coefficients. The derived E's agree with the legible printed ones except E12 and E15,
where the printed signs contradict the paper's own eqs. (43)-(44) and the autodiff Jacobian (see
``eq50_coefficients`` and docs/stability.md).

Units: SI, radians; eigenvalues and margins in 1/s (``METRIC_UNITS``).
"""

from __future__ import annotations

from functools import partial
from typing import Any, Literal

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jax import Array

import towjax.systems.tug_towline_barge.model as ttb
from towjax.analysis.linear import envelope_rate
from towjax.analysis.simulate import simulate
from towjax.physics.rudder import rudder_forces
from towjax.systems.tug_towline_barge.model import TowingSystem, effective_tow_point_barge
from towjax.systems.tug_towline_barge.params import Hull

# Table 2 of Fitriadhy & Yasukawa (2011): the tug's linear rudder derivatives (non-dimensional by
# (1/2) rho L1 d1 U^2 and (1/2) rho L1^2 d1 U^2, Table 4). Not in the Hull pytree.
TABLE2_TUG_YDELTA = -0.05
TABLE2_TUG_NDELTA = 0.025

RudderDerivatives = Literal["model", "table2"]

LIGHT_LINE: tuple[str, ...] = (
    "towline.mass_per_length=1e-3",  # kg/m
    "towline.kF=0",  # added-mass coefficient normal to the line [-]
    "towline.CD=0",  # normal drag coefficient [-]
    "towline.CF=0",  # axial (friction) drag coefficient [-]
)
"""Scenario overrides that make the towline the paper's line of section 3 in the lumped-mass
model. Eqs. (28)-(29) and (50) take the line straight, inextensible and weightless, with no drag
and no added mass, so the Jacobian of the nonlinear model (``linearise``) meets eq. (50) only for
a line made light: 1e-3 kg/m (not zero: the schema's ``towline.mass_per_length`` is positive),
k_F = 0 and C_D = C_F = 0. The checks against eq. (50) add ``towline.nodes=2``; used by
tests/systems/tug_towline_barge/test_stability.py and docs/make_stability_tables.py."""

# Newton from 3 m/s reaches the straight-towing speed to rounding in < 8 iterations for every
# preset and l' from 0.1 to 10 (checked); 12 instead of the default 40 halves a diagram's cost.
_SPEED_ITERATIONS = 12
_straight_towing_speed_jit = jax.jit(partial(ttb.straight_towing_speed, iterations=_SPEED_ITERATIONS))


def _straight_towing_speed(system: TowingSystem) -> Array:
    """Straight-towing speed [m/s], one compiled program for every node count."""
    return _straight_towing_speed_jit(ttb.canonical_for_straight_towing(system))

METRIC_UNITS: dict[str, str] = {
    "speed": "m/s",
    "margin_eq50": "1/s",
    "stable_eq50": "bool",
    "margin_eq50_steering": "1/s",
    "D0": "-",
    "D1": "-",
    "D2": "-",
    "D3": "-",
    "D4": "-",
    "D_hurwitz": "-",
    "stable_towed_alone": "bool",
    "margin_autodiff": "1/s",
    "margin_autodiff_ships": "1/s",
}

EQ50_STATE = ("v1", "r1", "theta1_dot", "r2", "psi1", "theta1", "psi2")
EQ50_STATE_UNITS = ("m/s", "rad/s", "rad/s", "rad/s", "rad", "rad", "rad")


# ---------------------------------------------------------------------------------------------
# 3.1  The towed ship alone
# ---------------------------------------------------------------------------------------------


def towed_ship_primes(hull: Hull) -> dict[str, Array]:
    """Non-dimensional masses of the towed ship, Table 4: m' = volume / ((1/2) L^2 d),
    M'x = m' + m'x, M'y = m' + m'y, I'z = m' (kzz/L)^2 + J'z (the (1/2) rho L^4 d scaling)."""
    m = hull.volume / (0.5 * hull.length**2 * hull.draft)
    return {"m": m, "Mx": m + hull.mx, "My": m + hull.my, "Iz": m * hull.kzz_over_L**2 + hull.Jz}


def towed_ship_coefficients(
    hull: Hull, l_prime: Array | float, lB_prime: Array | float, X0_ddot_prime: Array | float = 0.0
) -> dict[str, Array]:
    """D0..D4 of the quartic (31), eqs. (32)-(36), and the Hurwitz determinant D of (38).

    ``hull`` the towed ship (primed derivatives), ``l_prime`` = l / L2, ``lB_prime`` = l_B / L2,
    ``X0_ddot_prime`` = X0'' L2 / U^2 the tow point's surge acceleration (positive accelerating).
    All outputs non-dimensional (time by L2 / U); formulas in the module docstring. They come
    from the 2 x 2 polynomial matrix of (28)-(29) in (theta_1, psi_2) (``towed_ship_matrix``).
    """
    p = towed_ship_primes(hull)
    Mx, My, Iz = p["Mx"], p["My"], p["Iz"]
    Yv, Yr, Nv, Nr = hull.Yv, hull.Yr, hull.Nv, hull.Nr
    lp, lB, a = jnp.asarray(l_prime), jnp.asarray(lB_prime), jnp.asarray(X0_ddot_prime)
    Xt = hull.Xuu - Mx * a
    D0 = lp * My * Iz
    D1 = -lp * (My * Nr + Iz * Yv)
    D2 = lp * ((Mx - Yr) * Nv + Yv * Nr) - Xt * (lB * My * (lp + lB) + Iz)
    D3 = Xt * (Nr - lB * (Yr - Mx + My) + (lp + lB) * (lB * Yv - Nv)) - lp * Nv * My * a
    D4 = Xt * (lB * Yv - Nv - lB * My * a)
    return {"D0": D0, "D1": D1, "D2": D2, "D3": D3, "D4": D4, "D_hurwitz": hurwitz_determinant(D0, D1, D2, D3, D4)}


def hurwitz_determinant(D0: Array, D1: Array, D2: Array, D3: Array, D4: Array) -> Array:
    """D = D1 D2 D3 - D1^2 D4 - D0 D3^2, eq. (38) (the third Hurwitz determinant of the quartic)."""
    return D1 * D2 * D3 - D1 * D1 * D4 - D0 * D3 * D3


def towed_ship_stable(coefficients: dict[str, Array]) -> Array:
    """Verdict of (37)-(38): all of D0..D4 > 0 and D > 0 (bool)."""
    c = coefficients
    return (c["D0"] > 0) & (c["D1"] > 0) & (c["D2"] > 0) & (c["D3"] > 0) & (c["D4"] > 0) & (c["D_hurwitz"] > 0)


def towed_ship_simplified(hull: Hull, l_prime: Array | float, lB_prime: Array | float) -> dict[str, Array]:
    """D2, D3, D4 for X0'' = 0 exactly as printed in eqs. (39), (40), (42), and the first term of
    (39), l' [(M'x - Y'r) N'v + Y'v N'r] (``D2_first``), which has the sign of the course-stability
    index C of Table 2."""
    p = towed_ship_primes(hull)
    Mx, My, Iz = p["Mx"], p["My"], p["Iz"]
    Yv, Yr, Nv, Nr, Xuu = hull.Yv, hull.Yr, hull.Nv, hull.Nr, hull.Xuu
    lp, lB = jnp.asarray(l_prime), jnp.asarray(lB_prime)
    first = lp * ((Mx - Yr) * Nv + Yv * Nr)
    return {
        "D2_first": first,
        "D2": first - Xuu * (lB * My * (lp + lB) + Iz),  # (39)
        "D3": Xuu * (Nr - lB * (Yr - Mx + My) + (lp + lB) * (lB * Yv - Nv)),  # (40)
        "D4": Xuu * (lB * Yv - Nv),  # (42)
    }


def towed_ship_matrix(
    hull: Hull, l_prime: Array | float, lB_prime: Array | float, X0_ddot_prime: Array | float = 0.0
) -> Array:
    """Coefficients of the 2 x 2 polynomial matrix P(lambda) of (28)-(29), shape (2, 2, 3).

    P(lambda) [theta_1, psi_2]^T = 0 with P_ij(lambda) = sum_k C[i, j, k] lambda^k, rows the sway
    equation (28) and the yaw equation (29) with every term on the left:

        (28): l' M'y th'' + l'_B M'y ps'' - Y'v l' th' - (Y'v l'_B - Y'r + M'x - M'y) ps'
              - Xt th + (Xt + M'y X0''' - Y'v) ps = 0
        (29): I'z ps'' + N'v l' th' - (N'r - N'v l'_B) ps' + l'_B Xt th + (N'v - l'_B Xt) ps = 0

    (Xt = X'uu - M'x X0'''). det P = D0 lambda^4 + ... + D4 (``towed_ship_coefficients``).
    """
    p = towed_ship_primes(hull)
    Mx, My, Iz = p["Mx"], p["My"], p["Iz"]
    Yv, Yr, Nv, Nr = hull.Yv, hull.Yr, hull.Nv, hull.Nr
    lp, lB, a = jnp.asarray(l_prime), jnp.asarray(lB_prime), jnp.asarray(X0_ddot_prime)
    Xt = hull.Xuu - Mx * a
    z = jnp.zeros_like(Xt * lp * lB)
    rows = [
        [[-Xt, -Yv * lp, lp * My], [Xt + My * a - Yv, -(Yv * lB - Yr + Mx - My), lB * My]],
        [[lB * Xt, Nv * lp, z], [Nv - lB * Xt, -(Nr - Nv * lB), Iz]],
    ]
    return jnp.stack([jnp.stack([jnp.stack([c + z for c in e]) for e in r]) for r in rows])


# ---------------------------------------------------------------------------------------------
# 3.2  Tug + towline + towed ship: eq. (50)
# ---------------------------------------------------------------------------------------------


class LinearTow(eqx.Module):
    """Dimensional linear coefficients of eqs. (43)-(49) at the towing speed U [m/s] (SI).

    Masses ``Mx1, My1, Iz1, Mx2, My2, Iz2`` [kg, kg, kg m^2] (rigid body + added, Table 4);
    ``Yv`` [N s/m], ``Yr`` [N s], ``Nv`` [N s], ``Nr`` [N m s]; ``Xuu2`` [N s^2/m^2];
    ``Ydelta1`` [N/rad], ``Ndelta1`` [N m/rad]; lengths ``l, lT, lB`` [m]; autopilot gains as
    they act (``G1`` [-], ``G2`` [s], already multiplied by ``engaged``); ``T_delta`` [s] the
    steering machine's time constant (used only by ``eq50_matrix(..., steering=True)``).
    """

    U: Array
    l: Array
    lT: Array
    lB: Array
    Mx1: Array
    My1: Array
    Iz1: Array
    Yv1: Array
    Yr1: Array
    Nv1: Array
    Nr1: Array
    Ydelta1: Array
    Ndelta1: Array
    G1: Array
    G2: Array
    T_delta: Array
    Mx2: Array
    My2: Array
    Iz2: Array
    Yv2: Array
    Yr2: Array
    Nv2: Array
    Nr2: Array
    Xuu2: Array


def _hull_linear(hull: Hull, rho: Array, U: Array) -> tuple[Array, Array, Array, Array]:
    """(Y_v, Y_r, N_v, N_r) dimensional at speed U, Table 4."""
    L, d = hull.length, hull.draft
    q = 0.5 * rho * d * U
    return q * L * hull.Yv, q * L**2 * hull.Yr, q * L**2 * hull.Nv, q * L**3 * hull.Nr


def rudder_linear_derivatives(system: TowingSystem, speed: Array | float) -> dict[str, Array]:
    """Linear derivatives of the tug's rudder force model (eqs. (19)-(24)) at straight running.

    ``jax.jacfwd`` of (Y_R, N_R) with respect to (v1, r1, delta1) at u1 = ``speed`` [m/s],
    v1 = r1 = delta1 = 0. Returns dimensional ``Yv, Yr, Nv, Nr, Ydelta, Ndelta`` (SI, per rad)
    and the primed ``Ydelta_prime``, ``Ndelta_prime`` (Table 4 scaling with L1, d1, U).
    """
    U = jnp.asarray(speed, dtype=float)
    tug = system.tug

    def force(x: Array) -> Array:
        _, Y, N = rudder_forces(system.rudder, system.propeller, system.rho, tug.length, U, x[0], x[1], x[2])
        return jnp.stack([Y, N])

    J = jax.jacfwd(force)(jnp.zeros(3))
    q = 0.5 * system.rho * tug.length * tug.draft * U * U
    return {
        "Yv": J[0, 0], "Yr": J[0, 1], "Ydelta": J[0, 2],
        "Nv": J[1, 0], "Nr": J[1, 1], "Ndelta": J[1, 2],
        "Ydelta_prime": J[0, 2] / q, "Ndelta_prime": J[1, 2] / (q * tug.length),
    }  # fmt: skip


def linear_tow(
    system: TowingSystem, speed: Array | float | None = None, rudder_derivatives: RudderDerivatives = "model"
) -> LinearTow:
    """The coefficients of eqs. (43)-(49) from the parameter pytree (see ``LinearTow``).

    ``speed`` [m/s] defaults to ``straight_towing_speed(system)``. ``rudder_derivatives``:
    "model" adds the rudder model's v1, r1 derivatives to the tug hull's and takes Y_delta1,
    N_delta1 from it (consistent with the nonlinear simulation; default); "table2" uses the
    tug's Table 2 hull derivatives and Y'delta = -0.05, N'delta = 0.025 (the paper's (45)-(46)).
    The line's tension is the towed ship's resistance, -Xuu2 U^2 (eq. (47)).
    """
    U = _straight_towing_speed(system) if speed is None else jnp.asarray(speed, dtype=float)
    tug, barge, rho = system.tug, system.barge, system.rho
    Mx1, My1, Iz1 = tug.virtual_masses(rho)
    Mx2, My2, Iz2 = barge.virtual_masses(rho)
    Yv1, Yr1, Nv1, Nr1 = _hull_linear(tug, rho, U)
    Yv2, Yr2, Nv2, Nr2 = _hull_linear(barge, rho, U)
    q1 = 0.5 * rho * tug.length * tug.draft * U * U
    if rudder_derivatives == "model":
        rd = rudder_linear_derivatives(system, U)
        Yv1, Yr1, Nv1, Nr1 = Yv1 + rd["Yv"], Yr1 + rd["Yr"], Nv1 + rd["Nv"], Nr1 + rd["Nr"]
        Yd, Nd = rd["Ydelta"], rd["Ndelta"]
    elif rudder_derivatives == "table2":
        Yd, Nd = q1 * TABLE2_TUG_YDELTA, q1 * tug.length * TABLE2_TUG_NDELTA
    else:
        raise ValueError(f"rudder_derivatives: expected 'model' or 'table2', got {rudder_derivatives!r}")
    ap = system.autopilot
    return LinearTow(
        U=U, l=system.towline.length, lT=system.tow_point_tug, lB=effective_tow_point_barge(system),
        Mx1=Mx1, My1=My1, Iz1=Iz1, Yv1=Yv1, Yr1=Yr1, Nv1=Nv1, Nr1=Nr1, Ydelta1=Yd, Ndelta1=Nd,
        G1=ap.engaged * ap.G1, G2=ap.engaged * ap.G2, T_delta=system.rudder.time_constant,
        Mx2=Mx2, My2=My2, Iz2=Iz2, Yv2=Yv2, Yr2=Yr2, Nv2=Nv2, Nr2=Nr2,
        Xuu2=0.5 * rho * barge.length * barge.draft * barge.Xuu,
    )  # fmt: skip


def eq50_coefficients(p: LinearTow, printed: bool = False) -> dict[str, Array]:
    """E1..E22 of eq. (50), derived from (43)-(44), (48)-(49) (SI; entries of A in 1/s^2, 1/s, ...).

    The equations, with XU = Xuu2 U^2 (< 0; minus the line tension) and ' = d/dt:

        (43) My2 (v1' + lT r1' - l theta1'' - lB r2') = -Yv2 l theta1' - (Yv2 lB - Yr2 - (My2 - Mx2) U) r2
             + (Yv2 lT - My2 U) r1 - XU (theta1 - psi2) + Yv2 (v1 + U (psi1 - psi2))
        (44) Iz2 r2' = -Nv2 l theta1' - (Nv2 lB - Nr2) r2 + Nv2 lT r1 - XU lB (theta1 - psi2)
             + Nv2 (v1 + U (psi1 - psi2))
        (48) My1 v1' = Yv1 v1 + (Yr1 - Mx1 U - Yd1 G2) r1 - (Yd1 G1 + XU) psi1 + XU theta1
        (49) Iz1 r1' = Nv1 v1 + (Nr1 - Nd1 G2) r1 - (Nd1 G1 + XU lT) psi1 + XU lT theta1

    (Yd1, Nd1 = Y_delta1, N_delta1). The tug rows are (48)-(49) divided by My1, Iz1:

        E1 = Yv1/My1   E2 = (Yr1 - Mx1 U - Yd1 G2)/My1   E3 = -(Yd1 G1 + XU)/My1   E4 = XU/My1
        E5 = Nv1/Iz1   E6 = (Nr1 - Nd1 G2)/Iz1           E7 = -(Nd1 G1 + XU lT)/Iz1 E8 = XU lT/Iz1

    the towed ship's yaw row is (44) divided by Iz2:

        E16 = Nv2/Iz2  E17 = Nv2 lT/Iz2  E18 = -Nv2 l/Iz2  E19 = (Nr2 - Nv2 lB)/Iz2
        E20 = Nv2 U/Iz2  E21 = -XU lB/Iz2  E22 = U (Xuu2 U lB - Nv2)/Iz2

    and the line row follows from (43) solved for theta1'': l theta1'' = v1' + lT r1' - lB r2'
    - RHS(43)/My2, i.e. E(9..15) = (row(v1') + lT row(r1') - lB row(r2') - row(43)/My2) / l:

        E9  = (E1 + lT E5 - lB E16 - Yv2/My2) / l
        E10 = (E2 + lT E6 - lB E17 - (Yv2 lT - My2 U)/My2) / l
        E11 = lB Nv2/Iz2 + Yv2/My2
        E12 = (-lB (Nr2 - Nv2 lB)/Iz2 + (Yv2 lB - Yr2 - (My2 - Mx2) U)/My2) / l
        E13 = (E3 + lT E7 - lB E20 - Yv2 U/My2) / l
        E14 = XU (1/My1 + 1/My2 + lT^2/Iz1 + lB^2/Iz2) / l
        E15 = (-lB U (Xuu2 U lB - Nv2)/Iz2 + U (Yv2 - Xuu2 U)/My2) / l

    ``printed=True`` returns E12 and E15 as printed in the paper instead,
    E12 = {-My2 lB (Nr2 + lB Nv2) - Iz2 [Yr2 - (My2 - Mx2) U - Yv2 lB]} / (l Iz2 My2) and
    E15 = {-lB My2 U (lB Xuu2 U + Nv2) + Iz2 U (Yv2 - Xuu2 U)} / (l Iz2 My2): the signs of
    lB Nv2 and (My2 - Mx2) U in E12 and of Nv2 in E15 differ from the derived forms, and they
    contradict the printed (43)-(44) and the printed E19, E22 (E12 must contain -lB E19 / l, E15
    must contain -lB E22 / l). The autodiff Jacobian of the nonlinear model agrees with the
    derived forms (tests/systems/tug_towline_barge/test_stability.py). The other printed E's, where legible in our copy,
    equal the derived ones (E20-E22 as extracted lack the factors U, U^2; see docs/stability.md).
    """
    U, l, lT, lB = p.U, p.l, p.lT, p.lB
    XU = p.Xuu2 * U * U
    E: dict[str, Array] = {}
    E["E1"] = p.Yv1 / p.My1
    E["E2"] = (p.Yr1 - p.Mx1 * U - p.Ydelta1 * p.G2) / p.My1
    E["E3"] = -(p.Ydelta1 * p.G1 + XU) / p.My1
    E["E4"] = XU / p.My1
    E["E5"] = p.Nv1 / p.Iz1
    E["E6"] = (p.Nr1 - p.Ndelta1 * p.G2) / p.Iz1
    E["E7"] = -(p.Ndelta1 * p.G1 + XU * lT) / p.Iz1
    E["E8"] = XU * lT / p.Iz1
    E["E16"] = p.Nv2 / p.Iz2
    E["E17"] = p.Nv2 * lT / p.Iz2
    E["E18"] = -p.Nv2 * l / p.Iz2
    E["E19"] = (p.Nr2 - p.Nv2 * lB) / p.Iz2
    E["E20"] = p.Nv2 * U / p.Iz2
    E["E21"] = -XU * lB / p.Iz2
    E["E22"] = U * (p.Xuu2 * U * lB - p.Nv2) / p.Iz2
    E["E9"] = (E["E1"] + lT * E["E5"] - lB * E["E16"] - p.Yv2 / p.My2) / l
    E["E10"] = (E["E2"] + lT * E["E6"] - lB * E["E17"] - (p.Yv2 * lT - p.My2 * U) / p.My2) / l
    E["E11"] = lB * p.Nv2 / p.Iz2 + p.Yv2 / p.My2
    E["E12"] = (-lB * (p.Nr2 - p.Nv2 * lB) / p.Iz2 + (p.Yv2 * lB - p.Yr2 - (p.My2 - p.Mx2) * U) / p.My2) / l
    E["E13"] = (E["E3"] + lT * E["E7"] - lB * E["E20"] - p.Yv2 * U / p.My2) / l
    E["E14"] = XU * (1.0 / p.My1 + 1.0 / p.My2 + lT * lT / p.Iz1 + lB * lB / p.Iz2) / l
    E["E15"] = (-lB * U * (p.Xuu2 * U * lB - p.Nv2) / p.Iz2 + U * (p.Yv2 - p.Xuu2 * U) / p.My2) / l
    if printed:
        den = l * p.Iz2 * p.My2
        E["E12"] = (-p.My2 * lB * (p.Nr2 + lB * p.Nv2) - p.Iz2 * (p.Yr2 - (p.My2 - p.Mx2) * U - p.Yv2 * lB)) / den
        E["E15"] = (-lB * p.My2 * U * (lB * p.Xuu2 * U + p.Nv2) + p.Iz2 * U * (p.Yv2 - p.Xuu2 * U)) / den
    return dict(sorted(E.items(), key=lambda kv: int(kv[0][1:])))


def eq50_assemble(E: dict[str, Array]) -> Array:
    """The 7 x 7 matrix of eq. (50) from E1..E22; state ``EQ50_STATE``."""
    z, o = jnp.zeros_like(E["E1"]), jnp.ones_like(E["E1"])
    rows = [
        [E["E1"], E["E2"], z, z, E["E3"], E["E4"], z],
        [E["E5"], E["E6"], z, z, E["E7"], E["E8"], z],
        [E[f"E{k}"] for k in range(9, 16)],
        [E[f"E{k}"] for k in range(16, 23)],
        [z, o, z, z, z, z, z],
        [z, z, o, z, z, z, z],
        [z, z, z, o, z, z, z],
    ]
    return jnp.stack([jnp.stack(r) for r in rows])


def eq50_matrix(
    system: TowingSystem,
    speed: Array | float | None = None,
    *,
    rudder_derivatives: RudderDerivatives = "model",
    steering: bool = False,
    printed: bool = False,
) -> Array:
    """A of eq. (50), dx/dt = A x, x = ``EQ50_STATE`` (7 x 7).

    ``steering=True`` replaces the instantaneous autopilot of (50) by the nonlinear model's
    steering machine linearised, delta' = (-G1 psi1 - G2 r1 - delta) / T_delta (the rate limit
    is inactive for small motions): an 8 x 8 matrix with delta1 [rad] appended to the state.
    ``printed=True`` uses the printed E12, E15 (``eq50_coefficients``).
    """
    p = linear_tow(system, speed, rudder_derivatives)
    if not steering:
        return eq50_assemble(eq50_coefficients(p, printed))
    # A(G) = A0 + b k^T: the gains enter only through delta = k . x; keep delta as a state.
    A0 = eq50_assemble(eq50_coefficients(eqx.tree_at(lambda t: (t.G1, t.G2), p, (p.G1 * 0, p.G2 * 0)), printed))
    b = _eq50_rudder_column(p)
    k = jnp.stack([0.0 * p.G1, -p.G2, 0.0 * p.G1, 0.0 * p.G1, -p.G1, 0.0 * p.G1, 0.0 * p.G1])
    top = jnp.concatenate([A0, b[:, None]], axis=1)
    bottom = jnp.concatenate([k, -jnp.ones((1,))]) / p.T_delta
    return jnp.concatenate([top, bottom[None, :]], axis=0)


def _eq50_rudder_column(p: LinearTow) -> Array:
    """d(dx/dt)/d(delta1) of eq. (50): the rudder force Y_delta1 delta on the tug (7,)."""
    a_v = p.Ydelta1 / p.My1
    a_r = p.Ndelta1 / p.Iz1
    z = 0.0 * a_v
    return jnp.stack([a_v, a_r, (a_v + p.lT * a_r) / p.l, z, z, z, z])


def heading_free(system: TowingSystem) -> Array:
    """True where there is no heading feedback (G1 * engaged == 0): a neutral heading mode."""
    return system.autopilot.engaged * system.autopilot.G1 == 0


def _relative_heading_transform(size: int, psi1: int, angles: list[int], extra: dict[int, Array]) -> Array:
    """T with z = T x: z_angle = x_angle - x_psi1 for ``angles``, z_i = x_i - c x_psi1 for ``extra``."""
    T = jnp.eye(size)
    for i in angles:
        T = T.at[i, psi1].set(-1.0)
    for i, c in extra.items():
        T = T.at[i, psi1].set(-c)
    return T


def _deflated_margin(A: Array, T: Array, psi1: int, free: Array) -> tuple[Array, Array]:
    """(margin, eigenvalues of A): max Re over the eigenvalues of A, without the neutral heading
    mode where ``free``.

    In z = T x (angles relative to psi1) the neutral mode is e_psi1 and psi1's column of
    Az = T A T^-1 vanishes. Where ``free``, psi1's row is replaced by -c e_psi1 (c = 1 + sum |Az|):
    the matrix is then block triangular, its eigenvalues are those of Az without psi1's row and
    column plus -c, which lies left of all of them, so one eigen-solve gives the margin.
    """
    Az = T @ A @ jnp.linalg.inv(T)
    c = 1.0 + jnp.sum(jnp.abs(Az))
    row = jnp.zeros(A.shape[0]).at[psi1].set(-c)
    Ad = jnp.where(free, Az.at[psi1].set(row), Az)
    margin = jnp.max(jnp.linalg.eigvals(Ad).real)
    return margin, jnp.linalg.eigvals(A)


def eq50_margin(
    system: TowingSystem,
    speed: Array | float | None = None,
    *,
    rudder_derivatives: RudderDerivatives = "model",
    steering: bool = False,
    printed: bool = False,
) -> tuple[Array, Array]:
    """(margin [1/s], eigenvalues [1/s] (7,) or (8,)) of eq. (50).

    The margin is the largest real part, the neutral heading mode excluded when
    ``heading_free(system)`` (module docstring). Eigenvalues are all of them (including that 0).
    """
    A = eq50_matrix(system, speed, rudder_derivatives=rudder_derivatives, steering=steering, printed=printed)
    n = A.shape[0]
    T = _relative_heading_transform(n, 4, [5, 6], {})
    return _deflated_margin(A, T, 4, heading_free(system))


# ---------------------------------------------------------------------------------------------
# Autodiff linearisation of the nonlinear model
# ---------------------------------------------------------------------------------------------


def _flat_vector_field(system: TowingSystem):
    n = ttb.n_coordinates(system)

    def f(y: Array) -> Array:
        state = ttb.TowState(q=y[:n], q_dot=y[n : 2 * n], rudder_angle=y[2 * n])
        d = ttb.vector_field(jnp.zeros(()), state, system)
        return jnp.concatenate([d.q, d.q_dot, jnp.reshape(d.rudder_angle, (1,))])

    return f


def reduced_state_labels(n_nodes: int) -> tuple[str, ...]:
    """Names of the reduced state of ``linearise`` (length 2 N + 9): the angles psi1,
    theta_1..theta_{N+1}, psi2 [rad], the rates X1_dot, Y1_dot [m/s], r1, theta_j_dot, r2
    [rad/s], and delta1 [rad]. X1 and Y1 are dropped (translation invariance)."""
    th = [f"theta{j}" for j in range(1, n_nodes + 2)]
    return ("psi1", *th, "psi2", "X1_dot", "Y1_dot", "r1", *[t + "_dot" for t in th], "r2", "delta1")


def linearise(system: TowingSystem, speed: Array | float | None = None) -> tuple[Array, Array]:
    """(A, y_eq): Jacobian of the nonlinear vector field about straight towing, reduced.

    ``y_eq`` is ``initial_state(system, U, 0.0)`` flattened as [q, q_dot, delta1] with
    U = ``speed`` or ``straight_towing_speed(system)`` [m/s]; ``A`` = jax.jacfwd of
    ``vector_field`` there, with the rows and columns of X1, Y1 removed (they are zero columns),
    shape (2 N + 9, 2 N + 9), state ``reduced_state_labels`` (SI, rad).
    """
    U = _straight_towing_speed(system) if speed is None else jnp.asarray(speed, dtype=float)
    y0 = ttb.initial_state(system, U, 0.0)
    y = jnp.concatenate([y0.q, y0.q_dot, jnp.reshape(y0.rudder_angle, (1,))])
    J = jax.jacfwd(_flat_vector_field(system))(y)
    n = ttb.n_coordinates(system)
    keep = np.concatenate([np.arange(2, n), np.arange(n, 2 * n + 1)])
    return J[keep][:, keep], y


def _autodiff_transform(system: TowingSystem, U: Array) -> tuple[Array, int]:
    N = system.towline.n_nodes
    size = 2 * N + 9
    angles = list(range(1, N + 3))  # theta_1..theta_{N+1}, psi2
    return _relative_heading_transform(size, 0, angles, {N + 4: U}), 0


def line_mode_weight(system: TowingSystem, eigenvectors: Array, speed: Array) -> Array:
    """Share of each eigenvector (columns of ``eigenvectors``, reduced state of ``linearise``)
    in the towline's own shape, in [0, 1].

    With the angles a = (psi1, theta_1..theta_{N+1}, psi2) [rad] and the tug's velocity
    (X1_dot, Y1_dot) / U: w = sum_j |theta_j - mean(theta)|^2 / (sum |a|^2 + |X1_dot/U|^2 +
    |Y1_dot/U|^2). Ship modes move the line as a straight rod (w ~ 0); the line's own modes
    bend it (w near 1).
    """
    N = system.towline.n_nodes
    v = eigenvectors
    th = v[1 : N + 2]
    bend = jnp.sum(jnp.abs(th - jnp.mean(th, axis=0, keepdims=True)) ** 2, axis=0)
    total = jnp.sum(jnp.abs(v[: N + 3]) ** 2, axis=0) + (jnp.abs(v[N + 3]) ** 2 + jnp.abs(v[N + 4]) ** 2) / speed**2
    return bend / total


def autodiff_modes(system: TowingSystem, speed: Array | float | None = None) -> dict[str, Array]:
    """Eigen-analysis of ``linearise``: eigenvalues [1/s], eigenvectors (reduced state, columns),
    the line-mode weight of each (``line_mode_weight``), the margin over all modes and over the
    ship modes (weight < 0.9), both with the neutral heading mode excluded when there is no
    heading feedback. The eigenvalues include the surge mode (real, negative), the N pairs of
    towline modes, the ship modes of eq. (50) and the steering machine (about -1/T_delta)."""
    U = _straight_towing_speed(system) if speed is None else jnp.asarray(speed, dtype=float)
    A, _ = linearise(system, U)
    T, psi1 = _autodiff_transform(system, U)
    free = heading_free(system)
    margin, lam = _deflated_margin(A, T, psi1, free)
    lam_e, vec = jnp.linalg.eig(A)
    w = line_mode_weight(system, vec, U)
    # ship-mode margin: drop line modes; drop the eigenvalue nearest 0 if the heading is free
    re = jnp.where(w < 0.9, lam_e.real, -jnp.inf)
    nearest_zero = jnp.argmin(jnp.abs(lam_e))
    re = jnp.where(free & (jnp.arange(lam_e.shape[0]) == nearest_zero), -jnp.inf, re)
    return {
        "eigenvalues": lam_e,
        "eigenvectors": vec,
        "line_weight": w,
        "margin": margin,
        "margin_ships": jnp.max(re),
        "speed": U,
    }


def perturbed_along_least_stable_mode(system: TowingSystem, amplitude: float = 1e-4) -> ttb.TowState:
    """Straight towing (``initial_state`` at the straight-towing speed) plus ``amplitude`` x the
    real part of the least stable ship mode's eigenvector (``autodiff_modes``, line-mode weight
    < 0.9), scaled so that its barge-heading part is ``amplitude`` [rad]: a start from which a
    nonlinear run shows that mode alone. Not traceable (numpy on the eigenvectors)."""
    m = autodiff_modes(system)
    U = m["speed"]
    lam, vec, w = (np.asarray(m[k]) for k in ("eigenvalues", "eigenvectors", "line_weight"))
    i = int(np.argmax(np.where(w < 0.9, lam.real, -np.inf)))
    N = system.towline.n_nodes
    v = np.real(vec[:, i] / vec[N + 2, i]) * amplitude  # reduced state: psi1, theta.., psi2, rates.., delta
    y0 = ttb.initial_state(system, U, 0.0)
    q = np.asarray(y0.q).copy()
    q[2:] += v[: N + 3]
    qd = np.asarray(y0.q_dot) + v[N + 3 : 2 * N + 8]
    return ttb.TowState(q=jnp.asarray(q), q_dot=jnp.asarray(qd), rudder_angle=jnp.asarray(v[-1]))


@jax.jit
def _perturbed_run(system: TowingSystem, y0: ttb.TowState) -> Any:
    return simulate(system, y0, t_end=600.0, save_dt=1.0, rtol=1e-9, atol=1e-12)


def nonlinear_growth_rate(system: TowingSystem, amplitude: float = 1e-4, skip_s: float = 20.0) -> dict[str, Any]:
    """The least stable ship mode's growth rate in the nonlinear model, to set beside the linear
    margins (``eq50_margin``, ``autodiff_modes``). The run starts from
    ``perturbed_along_least_stable_mode`` and lasts 600 s (adaptive Tsit5, rtol 1e-9, atol 1e-12,
    saved every 1 s); ``rate`` [1/s] is ``analysis.linear.envelope_rate`` of the barge heading
    psi2 after ``skip_s`` [s] (the other modes' transient), with ``peaks`` (extrema fitted),
    ``max_abs_psi2`` [rad] (the run stays linear when it is small) and ``status`` (0: ok).
    docs/stability.md's nonlinear rates are this function's."""
    traj = _perturbed_run(system, perturbed_along_least_stable_mode(system, amplitude))
    t, psi2 = np.asarray(traj.ts), np.asarray(traj.channels["psi2"])
    k = int(np.searchsorted(t, t[0] + skip_s))
    rate, peaks = envelope_rate(t[k:], psi2[k:])
    return {"rate": rate, "peaks": peaks, "max_abs_psi2": float(np.max(np.abs(psi2))), "status": int(traj.status)}


# ---------------------------------------------------------------------------------------------
# Metrics of one case (vmappable), and grids for the diagrams of Figs. 11 and 12
# ---------------------------------------------------------------------------------------------


def stability_metrics(
    system: TowingSystem, *, rudder_derivatives: RudderDerivatives = "model", autodiff: bool = False
) -> dict[str, Array]:
    """Scalars of one case, units in ``METRIC_UNITS``; vmap it over a batched system.

    ``speed`` straight-towing speed U [m/s]; ``margin_eq50`` [1/s] and ``stable_eq50`` (margin < 0)
    of eq. (50) (instantaneous autopilot, neutral heading mode excluded without heading feedback);
    ``margin_eq50_steering`` [1/s] the same with the 1st-order steering machine;
    ``D0``..``D4``, ``D_hurwitz`` [-] and ``stable_towed_alone`` of section 3.1 at
    l' = towline.length / L2, l'_B = the effective tow point / L2 (a bridle's apex), X0'' = 0.
    With ``autodiff=True`` also
    ``margin_autodiff`` and ``margin_autodiff_ships`` [1/s] of the Jacobian of the nonlinear
    model (``autodiff_modes``; costs an eigen-decomposition of a (2N+9)^2 matrix per case).
    """
    U = _straight_towing_speed(system)
    margin, _ = eq50_margin(system, U, rudder_derivatives=rudder_derivatives)
    margin_s, _ = eq50_margin(system, U, rudder_derivatives=rudder_derivatives, steering=True)
    L2 = system.barge.length
    D = towed_ship_coefficients(system.barge, system.towline.length / L2, effective_tow_point_barge(system) / L2)
    out = {"speed": U, "margin_eq50": margin, "stable_eq50": margin < 0, "margin_eq50_steering": margin_s}
    out.update(D)
    out["stable_towed_alone"] = towed_ship_stable(D)
    if autodiff:
        m = autodiff_modes(system, U)
        out["margin_autodiff"] = m["margin"]
        out["margin_autodiff_ships"] = m["margin_ships"]
    return out


# The planes of Figs. 11 and 12 and their default ranges. The paper's axis ranges are not in our
# copy of the text; l'_B runs past the bow (0.5) to 2.0 because section 6 reaches large l'_B
# with a bridle towline, and because 2B only becomes stable there (docs/stability.md).
PLANES: dict[str, dict[str, Any]] = {
    # Fig. 11: l' (towline length / L2) against l'_B (barge tow point / L2), at the case's l'_T
    "lprime-lB": {
        "x": ("towline_length_over_L2", (0.5, 4.0)),
        "y": ("tow_point_barge_over_L2", (0.0, 2.0)),
    },
    # Fig. 12: l'_T (tug tow point / L1, negative aft of its CG) against l'_B, at the case's l'
    "lT-lB": {
        "x": ("tow_point_tug_over_L1", (-0.5, 0.5)),
        "y": ("tow_point_barge_over_L2", (0.0, 2.0)),
    },
}


def _set_ratio(system: TowingSystem, name: str, values: Array) -> TowingSystem:
    if name == "towline_length_over_L2":
        return eqx.tree_at(lambda s: s.towline.length, system, values * system.barge.length)
    if name == "tow_point_barge_over_L2":
        return eqx.tree_at(lambda s: s.tow_point_barge, system, values * system.barge.length)
    if name == "tow_point_tug_over_L1":
        return eqx.tree_at(lambda s: s.tow_point_tug, system, values * system.tug.length)
    raise ValueError(f"unknown grid coordinate {name!r}")


def broadcast_system(system: TowingSystem, size: int) -> TowingSystem:
    """Every array leaf of ``system`` broadcast to a leading axis of ``size`` (static fields kept)."""
    return jax.tree.map(lambda x: jnp.broadcast_to(jnp.asarray(x), (size, *jnp.shape(x))), system)


def plane_grid(
    system: TowingSystem,
    plane: str,
    n: int,
    x_range: tuple[float, float] | None = None,
    y_range: tuple[float, float] | None = None,
) -> tuple[TowingSystem, dict[str, np.ndarray]]:
    """A batched system over an n x n grid of one of ``PLANES`` around ``system``.

    ``x_range``, ``y_range`` override the plane's default ranges (ratios). Returns (systems with
    every leaf of leading size n * n, coordinates): the coordinates dict has the plane's two
    ratio names, each a flat (n * n,) array in row-major (y, x) order (``reshape(n, n)`` gives
    [i_y, i_x], x fastest), plus the axes ``x`` and ``y`` (n,). Other leaves are the case's.
    """
    if plane not in PLANES:
        raise ValueError(f"plane: expected one of {sorted(PLANES)}, got {plane!r}")
    (xname, xr), (yname, yr) = PLANES[plane]["x"], PLANES[plane]["y"]
    x = np.linspace(*(x_range or xr), n)
    y = np.linspace(*(y_range or yr), n)
    YY, XX = np.meshgrid(y, x, indexing="ij")
    batched = broadcast_system(system, n * n)
    batched = _set_ratio(batched, xname, jnp.asarray(XX.ravel()))
    batched = _set_ratio(batched, yname, jnp.asarray(YY.ravel()))
    return batched, {xname: XX.ravel(), yname: YY.ravel(), "x": x, "y": y}


def stability_batch(
    systems: TowingSystem, *, rudder_derivatives: RudderDerivatives = "model", autodiff: bool = False
) -> dict[str, Array]:
    """``stability_metrics`` vmapped over the leading axis of every leaf of ``systems``."""
    return _stability_batch_jit(systems, rudder_derivatives, autodiff)


@eqx.filter_jit
def _stability_batch_jit(systems: TowingSystem, rudder_derivatives: str, autodiff: bool) -> dict[str, Array]:
    return jax.vmap(lambda s: stability_metrics(s, rudder_derivatives=rudder_derivatives, autodiff=autodiff))(systems)
