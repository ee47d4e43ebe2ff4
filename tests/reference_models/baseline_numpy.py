"""Plain-NumPy baseline of the tug + lumped-mass towline + barge model (Fitriadhy & Yasukawa 2011).

Written from the paper's equations and the "Assumptions" table of docs/tug_towline_barge.md, independently of the
towjax code path (it imports nothing from towjax), so that it serves two purposes: the baseline
a user would write today (``simulate_solve_ivp``: SciPy's RK45 on one case) and a vectorised
NumPy batch (``rhs_batch`` + ``simulate_rk4_batch``: one array over all cases, fixed-step RK4),
and an independent cross-check of towjax's physics.

Model (SI units, radians; earth X north, Y east; ship x forward, y starboard; psi from X to Y):

- Tug (1): MMG eqs. (6)-(8), M_x u_dot - M_y v r = X + F_Tx, M_y v_dot + M_x u r = Y + F_Ty,
  I_z r_dot = N + M_Tz, with X, Y, N = hull (15)-(17) + propeller (18) + twin rudders (19)-(24);
  the towline force acts at the tow point (l_T, 0), eqs. (9)-(11).
- Barge (2): the same MMG equations with hull forces only and the line force at (l_B, 0).
- Towline: N lumped masses m = mu l / N joined by N + 1 rigid segments of l_s = l / (N + 1);
  node i belongs to segment i (eq. (1): P_i = P_{i-1} - l_s e_i, e_i = (cos th_i, sin th_i),
  P_0 the tug's tow point, P_{N+1} the barge's); drag (5) with S = diameter l / N; kinetic energy
  (1/2) m (U_C^2 + (1 + k_F) V_C^2) with U_C = V.e_i, V_C = V.n_i, n_i = (-sin th_i, cos th_i).
- Propeller: X_P = (1 - t1) n_P rho n^2 D^4 K_T(J), K_T = 0.2931 - 0.2753 x - 0.1359 x^2,
  x = J / p, J = u (1 - w_p) / (n D), w_p = 0.25, t1 = 0.2; p such that the tug alone holds
  7 kn at 300 rpm.
- Rudders (x2): F_N = (1/2) rho A_R U_R^2 f_alpha sin(alpha_R), alpha_R = delta - atan(v_R / u_R),
  v_R = U gamma_R beta_R, beta_R = beta - l'_R r', beta = -atan(v / u), u_R from eq. (24)
  (Yoshimura) with slip s = 1 - J / J0, J0 the zero-thrust advance ratio; x'_R = -0.5.
- Steering machine: d delta/dt = clip((clip(delta_cmd, +-35 deg) - delta) / 1 s, +-2 deg/s);
  autopilot (25) delta_cmd = -G1 (psi1 - psi_T) - G2 r1.

Formulation (ours, not the paper's hand-split Lagrangian): Newton-Euler in the generalised
coordinates q = [X1, Y1, psi1, theta_1..theta_{N+1}, psi2] (n = N + 5). The segment tensions
T_1..T_{N+1} are the unknowns of the rigid-link constraints, differentiated twice,
e_j . (a_{j-1} - a_j) = -l_s theta_dot_j^2, a symmetric tridiagonal system (the accelerations
of each point are affine in the two tensions that act on it). The added mass k_F m normal to a
turning segment brings the velocity terms of the paper's eq. (4): node i's momentum is
M_i V_i with M_i = m (I + k_F n_i n_i^T), so M_i a_i = F_i - (dM_i/dt) V_i, and the explicit
dependence of the kinetic energy on theta_i, dT/dtheta_i = -m k_F U_C V_C, is a generalised
force on theta_i alone, i.e. a force pair +h n_i at node i and -h n_i at point i - 1 with
h = m k_F U_C V_C / l_s (derivation in ``_line_inertial_forces``).

State vector y = [q (n), q_dot (n), delta] (length 2 n + 1), the layout of towjax's TowState
flattened, so the two can be compared. Batches put the case axis LAST (shape (2 n + 1, B)): the
tridiagonal sweep runs over the node axis and then reads contiguous rows of B numbers.

The numbers below are copied from the paper's Tables 1-3 and sections 4.1-4.4 (nothing is read
from outside this file at run time). ``evaluate`` takes an array namespace ``xp`` (NumPy by
default); the suite also runs it with jax.numpy to compare layouts under XLA.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

RHO = 1025.0  # kg/m^3, sea water (docs/tug_towline_barge.md assumption)

# Table 1 (principal dimensions; SL = L1/L2) and Table 2 (derivatives; one set for all tugs)
TUG_DIMENSIONS = {
    "SL_1_0": dict(L=60.96, B=13.72, d=3.35, volume=1751.1, kzz_over_L=0.25),
    "SL_0_66": dict(L=40.0, B=9.0, d=2.2, volume=494.7, kzz_over_L=0.25),
    "SL_0_5": dict(L=30.0, B=6.75, d=1.65, volume=208.7, kzz_over_L=0.25),
}
BARGE_DIMENSIONS = dict(L=60.96, B=21.34, d=2.74, volume=3292.4, kzz_over_L=0.252)
_NAMES = "Xuu Xvv Xvr Xrr Yv Yr Yvvv Yvvr Yvrr Yrrr Nv Nr Nvvv Nvvr Nvrr Nrrr mx my Jz".split()
DERIVATIVES = {
    "tug": dict(zip(_NAMES, [-0.0330, -0.0491, -0.1201, -0.0509, -0.3579, 0.127, -0.2509, 0.1352, 0.0, 0.0,
                             -0.0698, -0.0435, -0.0588, -0.0367, 0.0, 0.0, 0.0187, 0.1554, 0.0056], strict=True)),
    "2B": dict(zip(_NAMES, [-0.0635, -0.0188, -0.0085, -0.0272, -0.4027, 0.0568, -0.2159, 0.4840, 0.495, -0.8469,
                            -0.1160, -0.0237, 0.0458, -0.0578, 0.2099, -0.0982, 0.0391, 0.2180, 0.0124], strict=True)),
    "2Bs": dict(zip(_NAMES, [-0.0641, -0.1152, -0.1086, -0.1311, -0.4373, 0.1355, -0.7265, 0.3263, -0.2424,
                             -0.4167, -0.0491, -0.0742, -0.0067, -0.2486, 0.0360, 0.0, 0.0391, 0.2180, 0.0124],
                    strict=True)),
}  # fmt: skip
# Table 3 (rudder) + docs/tug_towline_barge.md assumptions (x'_R, hard-over angle, steering lag)
RUDDER = dict(tR=0.02, aH=0.2, xH_prime=-0.45, epsilon=1.25, gammaR=0.4, lR_prime=-1.0, f_alpha=1.89,
              area=2.0 * 2.0, count=2, eta=1.8 / 2.0, xR_prime=-0.5, max_angle=math.radians(35.0),
              max_rate=math.radians(2.0), time_constant=1.0)  # fmt: skip
RUDDER["kappa"] = 0.6 / RUDDER["epsilon"]
# Section 4.1 + docs/tug_towline_barge.md assumptions (K_T curve, w_p, t1)
PROPELLER = dict(D=1.8, rpm=300.0, count=2, kt=(0.2931, -0.2753, -0.1359), wp=0.25, t1=0.20,
                 design_speed=7.0 * 1852.0 / 3600.0)  # fmt: skip
AUTOPILOT = dict(G1=5.0, G2=10.0, psi_target=0.0)  # section 4.3
TOWLINE = dict(CD=1.0, CF=0.01, kF=1.0, diameter=0.075, mass_per_length=225.0)  # section 4.4
TOW_POINTS = dict(tug_over_L1=-0.44, barge_over_L2=0.5)  # section 5 default
INITIAL_LINE_ANGLE = math.radians(10.0)  # section 4.4

CHANNELS = ("X1", "Y1", "psi1", "u1", "v1", "r1", "delta1", "X2", "Y2", "psi2", "u2", "v2", "r2",
            "tension_tug", "tension_barge")  # fmt: skip


# ------------------------------------------------------------------------------------------
# Parameters: a flat dict of floats (one case) or of arrays of shape (B,) (a batch); n_nodes int.
# ------------------------------------------------------------------------------------------


def _virtual_masses(dims: dict, der: dict, rho: float) -> tuple[float, float, float]:
    """M_x = m + m_x, M_y = m + m_y, I_z = m (k_zz L)^2 + J_z with Table 4's dimensionalisation."""
    L, d = dims["L"], dims["d"]
    m = rho * dims["volume"]
    half = 0.5 * rho * L * L * d
    return m + der["mx"] * half, m + der["my"] * half, m * (dims["kzz_over_L"] * L) ** 2 + der["Jz"] * half * L * L


def kt_standard(x):
    """MMG-standard open-water thrust curve K_T(x) (docs/tug_towline_barge.md assumption), x = J / p."""
    k0, k1, k2 = PROPELLER["kt"]
    return k0 + k1 * x + k2 * x * x


def _kt_inverse(kt: float) -> float:
    """Positive root x of K_T(x) = kt."""
    k0, k1, k2 = PROPELLER["kt"]
    a, b, c = k2, k1, k0 - kt
    return (-b - math.sqrt(b * b - 4 * a * c)) / (2 * a)


def make_params(
    length_over_L2: float = 2.0, n_nodes: int = 30, tug: str = "SL_0_66", barge: str = "2B", **changes: float
) -> dict[str, Any]:
    """Parameters of one case; ``changes`` override any entry by name (e.g. G1=1.0).

    Derived numbers: the pitch factor p (tug alone at the design speed: thrust = -X_H), the
    zero-thrust advance ratio J0 = p x0, the straight-towing speed is ``equilibrium_speed``.
    """
    td, bd = TUG_DIMENSIONS[tug], BARGE_DIMENSIONS
    p: dict[str, Any] = {"n_nodes": int(n_nodes), "rho": RHO}
    for pre, dims, der in (("t_", td, DERIVATIVES["tug"]), ("b_", bd, DERIVATIVES[barge])):
        p[pre + "L"], p[pre + "d"] = dims["L"], dims["d"]
        p[pre + "Mx"], p[pre + "My"], p[pre + "Iz"] = _virtual_masses(dims, der, RHO)
        for k in _NAMES[:16]:
            p[pre + k] = der[k]
    p.update({k: v for k, v in RUDDER.items() if k != "count"})
    p["xR"] = RUDDER["xR_prime"] * td["L"]
    p["xH"] = RUDDER["xH_prime"] * td["L"]
    p["n_rudders"] = float(RUDDER["count"])
    p["D"], p["n_rps"], p["n_props"] = PROPELLER["D"], PROPELLER["rpm"] / 60.0, float(PROPELLER["count"])
    p["wp"], p["t1"] = PROPELLER["wp"], PROPELLER["t1"]
    p.update(AUTOPILOT)
    line_length = length_over_L2 * bd["L"]
    p["line_length"] = line_length
    p["ls"] = line_length / (n_nodes + 1)
    p["m_node"] = TOWLINE["mass_per_length"] * line_length / n_nodes
    p["S_node"] = TOWLINE["diameter"] * line_length / n_nodes
    p["CD"], p["CF"], p["kF"] = TOWLINE["CD"], TOWLINE["CF"], TOWLINE["kF"]
    p["lT"] = TOW_POINTS["tug_over_L1"] * td["L"]
    p["lB"] = TOW_POINTS["barge_over_L2"] * bd["L"]
    p.update(changes)
    if "pitch" not in changes:
        p["pitch"] = calibrate_pitch(p)
    x0 = _kt_inverse(0.0)
    p["J0"] = p["pitch"] * x0
    return p


def calibrate_pitch(p: dict) -> float:
    """p with (1 - t1) n_P rho n^2 D^4 K_T(J/p) = -X_H(U) for the tug alone at the design speed."""
    U = PROPELLER["design_speed"]
    resistance = -0.5 * p["rho"] * p["t_L"] * p["t_d"] * p["t_Xuu"] * U * U
    kt = resistance / ((1 - p["t1"]) * p["n_props"] * p["rho"] * p["n_rps"] ** 2 * p["D"] ** 4)
    J = U * (1 - p["wp"]) / (p["n_rps"] * p["D"])
    return J / _kt_inverse(kt)


def stack_params(cases: list[dict]) -> dict[str, Any]:
    """One batch dict from several single-case dicts (same n_nodes): leaves of shape (B,)."""
    N = cases[0]["n_nodes"]
    assert all(c["n_nodes"] == N for c in cases), "a batch shares its node count"
    return {k: (N if k == "n_nodes" else np.array([c[k] for c in cases], dtype=float)) for k in cases[0]}


def cast_params(p: dict, dtype) -> dict[str, Any]:
    """Every float leaf as ``dtype`` (so a float32 batch stays float32)."""
    return {k: (v if k == "n_nodes" else np.asarray(v, dtype=dtype)) for k, v in p.items()}


# ------------------------------------------------------------------------------------------
# Forces (all work elementwise on scalars or arrays of any shape)
# ------------------------------------------------------------------------------------------


def hull_forces(p: dict, pre: str, u, v, r, xp=np):
    """MMG hull forces eqs. (15)-(17) [N, N, N m], dimensional (multiplied out by U^2).

    X_H = q (X'uu u^2 + X'vv v^2 + X'vr v rL + X'rr (rL)^2),
    Y_H = q ((Y'v v + Y'r rL) U + (Y'vvv v^3 + Y'vvr v^2 rL + Y'vrr v (rL)^2 + Y'rrr (rL)^3) / U),
    N_H = q L (same with the N' derivatives),  q = (1/2) rho L d, rL = r L, U = sqrt(u^2 + v^2).
    """
    L = p[pre + "L"]
    q = 0.5 * p["rho"] * L * p[pre + "d"]
    U = xp.sqrt(u * u + v * v)
    rl = r * L
    v2, rl2 = v * v, rl * rl
    X = q * (p[pre + "Xuu"] * u * u + p[pre + "Xvv"] * v2 + p[pre + "Xvr"] * v * rl + p[pre + "Xrr"] * rl2)
    g = p[pre + "Yvvv"] * v2 * v + p[pre + "Yvvr"] * v2 * rl + p[pre + "Yvrr"] * v * rl2 + p[pre + "Yrrr"] * rl2 * rl
    Y = q * ((p[pre + "Yv"] * v + p[pre + "Yr"] * rl) * U + g / U)
    h = p[pre + "Nvvv"] * v2 * v + p[pre + "Nvvr"] * v2 * rl + p[pre + "Nvrr"] * v * rl2 + p[pre + "Nrrr"] * rl2 * rl
    N = q * L * ((p[pre + "Nv"] * v + p[pre + "Nr"] * rl) * U + h / U)
    return X, Y, N


def propeller_thrust(p: dict, u):
    """Eq. (18): X_P = (1 - t1) n_P rho n^2 D^4 K_T(J / p), J = u (1 - w_p) / (n D)."""
    J = u * (1 - p["wp"]) / (p["n_rps"] * p["D"])
    return (1 - p["t1"]) * p["n_props"] * p["rho"] * p["n_rps"] ** 2 * p["D"] ** 4 * kt_standard(J / p["pitch"])


def rudder_forces(p: dict, u, v, r, delta, xp=np):
    """Twin-rudder forces eqs. (19)-(24) [N, N, N m] with Yoshimura's inflow (24).

    u_R = eps u (1 - w_p) sqrt(1 - 2 (1 - eta kappa) s + (1 - eta kappa (2 - kappa)) s^2) / (1 - s),
    s = 1 - J / J0; since u (1 - w_p) / (1 - s) = n D J0 this is evaluated as eps n D J0 sqrt(...),
    the same number, finite at J = 0.
    """
    U = xp.sqrt(u * u + v * v)
    J = u * (1 - p["wp"]) / (p["n_rps"] * p["D"])
    s = 1.0 - J / p["J0"]
    ek = p["eta"] * p["kappa"]
    root = xp.sqrt(1.0 - 2.0 * (1.0 - ek) * s + (1.0 - ek * (2.0 - p["kappa"])) * s * s)
    uR = p["epsilon"] * p["n_rps"] * p["D"] * p["J0"] * root
    beta = -xp.arctan(v / u)
    r_prime = r * p["t_L"] / U
    vR = U * p["gammaR"] * (beta - p["lR_prime"] * r_prime)
    alphaR = delta - xp.arctan(vR / uR)
    FN = p["n_rudders"] * 0.5 * p["rho"] * p["area"] * (uR * uR + vR * vR) * p["f_alpha"] * xp.sin(alphaR)
    cd, sd = xp.cos(delta), xp.sin(delta)
    return -(1 - p["tR"]) * FN * sd, -(1 + p["aH"]) * FN * cd, -(p["xR"] + p["aH"] * p["xH"]) * FN * cd


def steering_rate(p: dict, delta, psi1, r1, xp=np):
    """Autopilot (25) through the steering machine: first-order lag, rate and angle limits."""
    cmd = -p["G1"] * (psi1 - p["psi_target"]) - p["G2"] * r1
    cmd = xp.clip(cmd, -p["max_angle"], p["max_angle"])
    return xp.clip((cmd - delta) / p["time_constant"], -p["max_rate"], p["max_rate"])


# ------------------------------------------------------------------------------------------
# Equations of motion
# ------------------------------------------------------------------------------------------


def _tow_point_acceleration(Mx, My, Iz, X, Y, N, u, v, r, arm, cpsi, spsi, gx, gy):
    """Earth-frame acceleration of the point (arm, 0) of a ship obeying MMG eqs. (6)-(8).

    gx, gy: an extra earth-frame force applied at that point. Returns (ax, ay, udot, vdot, rdot).
    a_CG = (u_dot - r v) x_hat + (v_dot + r u) y_hat; a_point = a_CG + arm (r_dot y_hat - r^2 x_hat).
    """
    fx = gx * cpsi + gy * spsi
    fy = -gx * spsi + gy * cpsi
    udot = (X + My * v * r + fx) / Mx
    vdot = (Y - Mx * u * r + fy) / My
    rdot = (N + arm * fy) / Iz
    ax_s = udot - r * v - arm * r * r
    ay_s = vdot + r * u + arm * rdot
    return ax_s * cpsi - ay_s * spsi, ax_s * spsi + ay_s * cpsi, udot, vdot, rdot


def _unit_response(Mx, My, Iz, arm, cpsi, spsi, ex, ey):
    """Tow-point acceleration per unit force along (ex, ey) applied at (arm, 0)."""
    fx = ex * cpsi + ey * spsi
    fy = -ex * spsi + ey * cpsi
    ax_s = fx / Mx
    ay_s = fy * (1.0 / My + arm * arm / Iz)
    return ax_s * cpsi - ay_s * spsi, ax_s * spsi + ay_s * cpsi


def _solve_tridiagonal(lower, diag, upper, rhs, xp=np):
    """Solve rows j: lower_j x_{j-1} + diag_j x_j + upper_j x_{j+1} = rhs_j along axis 0.

    One NumPy case (1-D arrays): LAPACK through scipy.linalg.solve_banded. A batch (trailing
    case axis), or any array namespace ``xp``: Thomas' algorithm, row by row, vectorised over the
    cases (the system is diagonally dominant, |diag_j| >= |lower_j| + |upper_j|, so no pivoting
    is needed).
    """
    n = diag.shape[0]
    if diag.ndim == 1 and xp is np:
        from scipy.linalg import solve_banded

        ab = np.zeros((3, n), dtype=diag.dtype)
        ab[0, 1:] = upper[:-1]
        ab[1] = diag
        ab[2, :-1] = lower[1:]
        return solve_banded((1, 1), ab, rhs, check_finite=False)
    cp = [upper[0] / diag[0]]
    dp = [rhs[0] / diag[0]]
    for i in range(1, n):
        den = diag[i] - lower[i] * cp[i - 1]
        cp.append(upper[i] / den)
        dp.append((rhs[i] - lower[i] * dp[i - 1]) / den)
    x = [dp[n - 1]]
    for i in range(n - 2, -1, -1):
        x.append(dp[i] - cp[i] * x[-1])
    return xp.stack(x[::-1])


def _line_inertial_forces(p, thd, UC, VC, ex, ey, nx, ny, xp=np):
    """Velocity-dependent inertial forces of the nodes' turning added mass (the eq. (4) terms).

    Node i (segment i) has momentum M_i V_i, M_i = m (I + k_F n_i n_i^T). Lagrange's equation for
    coordinate q_k reads sum_b (d/dt p_b) . dP_b/dq_k - (1/2) V^T (dM/dq_k) V = Q_k, so:
      * Newton with a changing inertia: M_i a_i = F_i - (dM_i/dt) V_i, and since
        dn_i/dt = -theta_dot_i e_i, -(dM_i/dt) V_i = m k_F theta_dot_i (V_C e_i + U_C n_i);
      * the explicit dependence dT/dtheta_i = -m k_F U_C V_C is a generalised force on
        theta_i only; a pair +h n_i on P_i, -h n_i on P_{i-1} (dP_i/dtheta_i - dP_{i-1}/dtheta_i
        = -l_s n_i) does exactly that for h = m k_F U_C V_C / l_s.
    Returns (Fx, Fy) on the N nodes and (gx, gy), the force on the tug's tow point.
    """
    mk = p["m_node"] * p["kF"]
    Fx = mk * thd * (VC * ex + UC * nx)
    Fy = mk * thd * (VC * ey + UC * ny)
    h = mk * UC * VC / p["ls"]
    zero = xp.zeros_like(h[:1])
    Fx = Fx + h * nx - xp.concatenate([h[1:] * nx[1:], zero])
    Fy = Fy + h * ny - xp.concatenate([h[1:] * ny[1:], zero])
    return Fx, Fy, -h[0] * nx[0], -h[0] * ny[0]


def evaluate(y, p: dict, xp=np) -> dict[str, Any]:
    """Right-hand side and derived quantities at state(s) ``y`` (shape (2n+1,) or (2n+1, B)).

    Returns dict with ``dy`` (same shape as y), ``tension`` (N+1, ...) [N], and the channels.
    ``xp`` the array namespace (NumPy; the same code also runs with jax.numpy, which the
    benchmark suite uses to measure a batch-last layout under XLA).
    """
    N = p["n_nodes"]
    n = N + 5
    q, qd, delta = y[:n], y[n : 2 * n], y[2 * n]
    X1, Y1, psi1, theta, psi2 = q[0], q[1], q[2], q[3 : 4 + N], q[4 + N]
    Xd1, Yd1, r1, thd, r2 = qd[0], qd[1], qd[2], qd[3 : 4 + N], qd[4 + N]
    ls, m, kF, lT, lB = p["ls"], p["m_node"], p["kF"], p["lT"], p["lB"]
    c1, s1 = xp.cos(psi1), xp.sin(psi1)
    c2, s2 = xp.cos(psi2), xp.sin(psi2)
    ex, ey = xp.cos(theta), xp.sin(theta)  # e_j, j = 1..N+1: from P_j towards P_{j-1}
    nx, ny = -ey, ex

    # velocities: tug, tow point, chain (V_j = V_{j-1} - l_s theta_dot_j n_j), barge
    u1 = Xd1 * c1 + Yd1 * s1
    v1 = -Xd1 * s1 + Yd1 * c1
    V0x = Xd1 - lT * s1 * r1
    V0y = Yd1 + lT * c1 * r1
    Vx = V0x - ls * xp.cumsum(thd * nx, axis=0)
    Vy = V0y - ls * xp.cumsum(thd * ny, axis=0)
    V2x = Vx[N] + lB * r2 * s2
    V2y = Vy[N] - lB * r2 * c2
    u2 = V2x * c2 + V2y * s2
    v2 = -V2x * s2 + V2y * c2
    ex_n, ey_n, nx_n, ny_n = ex[:N], ey[:N], nx[:N], ny[:N]
    UC = Vx[:N] * ex_n + Vy[:N] * ey_n
    VC = Vx[:N] * nx_n + Vy[:N] * ny_n

    # forces: tug (hull + propeller + rudders), barge (hull), line drag (5) + inertial terms
    XH, YH, NH = hull_forces(p, "t_", u1, v1, r1, xp)
    XR, YR, NR = rudder_forces(p, u1, v1, r1, delta, xp)
    Xt, Yt, Nt = XH + propeller_thrust(p, u1) + XR, YH + YR, NH + NR
    Xb, Yb, Nb = hull_forces(p, "b_", u2, v2, r2, xp)
    half_rho_S = 0.5 * p["rho"] * p["S_node"]
    RC = -half_rho_S * p["CD"] * xp.abs(VC) * VC
    FC = -half_rho_S * p["CF"] * xp.abs(UC) * UC
    Fix, Fiy, gx, gy = _line_inertial_forces(p, thd[:N], UC, VC, ex_n, ey_n, nx_n, ny_n, xp)
    Fx = FC * ex_n + RC * nx_n + Fix
    Fy = FC * ey_n + RC * ny_n + Fiy

    # tow points: a_0 = A0 + T_1 B0 (line force -T_1 e_1 on the tug), a_{N+1} = AB + T_{N+1} BB
    A0x, A0y, *_ = _tow_point_acceleration(p["t_Mx"], p["t_My"], p["t_Iz"], Xt, Yt, Nt, u1, v1, r1, lT, c1, s1, gx, gy)
    B0x, B0y = _unit_response(p["t_Mx"], p["t_My"], p["t_Iz"], lT, c1, s1, -ex[0], -ey[0])
    zero = 0.0 * u2
    ABx, ABy, *_ = _tow_point_acceleration(
        p["b_Mx"], p["b_My"], p["b_Iz"], Xb, Yb, Nb, u2, v2, r2, lB, c2, s2, zero, zero
    )
    BBx, BBy = _unit_response(p["b_Mx"], p["b_My"], p["b_Iz"], lB, c2, s2, ex[N], ey[N])

    # node i: a_i = W_i (T_i e_i - T_{i+1} e_{i+1} + F_i), W_i = (I - c n_i n_i^T) / m
    c = kF / (1.0 + kF)
    nF = nx_n * Fx + ny_n * Fy
    WFx = (Fx - c * nF * nx_n) / m
    WFy = (Fy - c * nF * ny_n) / m

    # constraint rows j = 1..N+1: e_j . (a_{j-1} - a_j) = -l_s theta_dot_j^2
    ee = ex[1:] * ex[:-1] + ey[1:] * ey[:-1]  # e_j . e_{j-1}, j = 2..N+1
    ne = nx_n * ex[1:] + ny_n * ey[1:]  # n_{j-1} . e_j
    one = xp.ones_like(ee[:1])
    off = ee / m
    lower = xp.concatenate([0.0 * one, off])
    upper = xp.concatenate([off, 0.0 * one])
    inner = -(1.0 - c * ne * ne) / m  # rows 2..N+1, from e_j . a_{j-1}
    diag = xp.concatenate([
        ((ex[0] * B0x + ey[0] * B0y) - 1.0 / m)[None],
        inner[:-1] - 1.0 / m,
        (inner[-1] - (ex[N] * BBx + ey[N] * BBy))[None],
    ])  # fmt: skip
    rhs = -ls * thd * thd
    rhs = rhs - xp.concatenate([(ex[0] * A0x + ey[0] * A0y)[None], ex[1:] * WFx + ey[1:] * WFy])
    rhs = rhs + xp.concatenate([ex_n * WFx + ey_n * WFy, (ex[N] * ABx + ey[N] * ABy)[None]])
    T = _solve_tridiagonal(lower, diag, upper, rhs, xp)

    # accelerations of all points, then theta_ddot_j = n_j . (a_{j-1} - a_j) / l_s
    fnx = T[:N] * ex_n - T[1:] * ex[1:] + Fx
    fny = T[:N] * ey_n - T[1:] * ey[1:] + Fy
    nf = nx_n * fnx + ny_n * fny
    ax = xp.concatenate([(A0x + T[0] * B0x)[None], (fnx - c * nf * nx_n) / m, (ABx + T[N] * BBx)[None]])
    ay = xp.concatenate([(A0y + T[0] * B0y)[None], (fny - c * nf * ny_n) / m, (ABy + T[N] * BBy)[None]])
    thdd = (nx * (ax[:-1] - ax[1:]) + ny * (ay[:-1] - ay[1:])) / ls

    # ships with the line force at their tow points
    _, _, ud1, vd1, rd1 = _tow_point_acceleration(
        p["t_Mx"], p["t_My"], p["t_Iz"], Xt, Yt, Nt, u1, v1, r1, lT, c1, s1, gx - T[0] * ex[0], gy - T[0] * ey[0]
    )
    _, _, _, _, rd2 = _tow_point_acceleration(
        p["b_Mx"], p["b_My"], p["b_Iz"], Xb, Yb, Nb, u2, v2, r2, lB, c2, s2, T[N] * ex[N], T[N] * ey[N]
    )
    ax1 = ud1 - r1 * v1
    ay1 = vd1 + r1 * u1
    qdd = xp.concatenate([(ax1 * c1 - ay1 * s1)[None], (ax1 * s1 + ay1 * c1)[None], rd1[None], thdd, rd2[None]])
    ddelta = steering_rate(p, delta, psi1, r1, xp)
    dy = xp.concatenate([qd, qdd, ddelta[None]])

    X0, Y0 = X1 + lT * c1, Y1 + lT * s1
    XN1 = X0 - ls * xp.sum(ex, axis=0)
    YN1 = Y0 - ls * xp.sum(ey, axis=0)
    channels = dict(
        X1=X1, Y1=Y1, psi1=psi1, u1=u1, v1=v1, r1=r1, delta1=delta,
        X2=XN1 - lB * c2, Y2=YN1 - lB * s2, psi2=psi2, u2=u2, v2=v2, r2=r2,
        tension_tug=T[0], tension_barge=T[N],
    )  # fmt: skip
    return {"dy": dy, "tension": T, "channels": channels}


def rhs(t: float, y: np.ndarray, params: dict) -> np.ndarray:
    """dy/dt of one case (y shape (2n+1,)), the ``fun`` of scipy.integrate.solve_ivp."""
    return evaluate(y, params)["dy"]


def rhs_batch(t: float, Y: np.ndarray, params_batch: dict) -> np.ndarray:
    """dy/dt of a batch, Y shape (2n+1, B) (case axis last), params leaves of shape (B,)."""
    return evaluate(Y, params_batch)["dy"]


# ------------------------------------------------------------------------------------------
# Initial condition, straight-towing equilibrium
# ------------------------------------------------------------------------------------------


def straight_towing_surplus(p: dict, U: float) -> float:
    """Net surge force [N] of the whole tow in steady straight towing at U (line along X)."""
    XH1, _, _ = hull_forces(p, "t_", U, 0.0, 0.0)
    XH2, _, _ = hull_forces(p, "b_", U, 0.0, 0.0)
    FC = -0.5 * p["rho"] * p["S_node"] * p["CF"] * U * U
    return float(propeller_thrust(p, U) + XH1 + XH2 + p["n_nodes"] * FC)


def equilibrium_speed(p: dict) -> float:
    """U [m/s] with thrust = total resistance (tug + barge hull, line axial drag), rudder 0."""
    from scipy.optimize import brentq

    return brentq(lambda U: straight_towing_surplus(p, U), 0.1, 10.0, xtol=1e-13, rtol=1e-14)


def initial_state(p: dict, speed: float | None = None, line_angle: float = INITIAL_LINE_ANGLE) -> np.ndarray:
    """Tug at the origin heading 0, every segment at ``line_angle``, all bodies at ``speed`` along X."""
    N = p["n_nodes"]
    n = N + 5
    U = equilibrium_speed(p) if speed is None else speed
    y = np.zeros(2 * n + 1)
    y[3 : 4 + N] = line_angle
    y[n] = U
    return y


# ------------------------------------------------------------------------------------------
# Integrators
# ------------------------------------------------------------------------------------------


def simulate_solve_ivp(
    params: dict, t_end: float = 650.0, save_dt: float = 1.0, y0: np.ndarray | None = None, rtol=1e-6, atol=1e-6
) -> dict[str, Any]:
    """One case with scipy.integrate.solve_ivp (RK45), saved every ``save_dt`` s.

    Returns {"t": (n_save,), "channels": {name: (n_save,)}, "states": (2n+1, n_save), "nfev": int,
    "status": int}.
    """
    from scipy.integrate import solve_ivp

    y0 = initial_state(params) if y0 is None else y0
    n_save = int(round(t_end / save_dt)) + 1
    ts = np.linspace(0.0, t_end, n_save)
    sol = solve_ivp(rhs, (0.0, t_end), y0, method="RK45", t_eval=ts, rtol=rtol, atol=atol, args=(params,))
    bp = {k: (v if k == "n_nodes" else np.asarray(v)[..., None]) for k, v in params.items()}
    ch = evaluate(sol.y, bp)["channels"]  # all saved states at once, as a batch
    return {"t": sol.t, "channels": {k: np.asarray(ch[k], dtype=float) for k in CHANNELS}, "states": sol.y,
            "nfev": int(sol.nfev), "status": int(sol.status)}  # fmt: skip


def simulate_rk4_batch(
    params_batch: dict, y0_batch: np.ndarray, t_end: float, dt: float, save_dt: float = 1.0, dtype=np.float64
) -> dict[str, Any]:
    """Fixed-step classical RK4 over a batch, one array over all cases.

    ``y0_batch`` shape (B, 2n+1) (one row per case); computed in ``dtype`` (float32 or float64)
    with the case axis last. Returns {"t", "channels": {name: (n_save, B)}}.
    """
    P = cast_params(params_batch, dtype)
    Y = np.ascontiguousarray(np.asarray(y0_batch, dtype=dtype).T)
    per_save = int(round(save_dt / dt))
    n_save = int(round(t_end / save_dt)) + 1
    h = dtype(dt)
    half, sixth = dtype(0.5) * h, h / dtype(6.0)
    out = {k: np.empty((n_save, Y.shape[1]), dtype) for k in CHANNELS}
    for k_save in range(n_save):
        ch = evaluate(Y, P)["channels"]
        for k in CHANNELS:
            out[k][k_save] = ch[k]
        if k_save == n_save - 1:
            break
        for _ in range(per_save):
            k1 = rhs_batch(0.0, Y, P)
            k2 = rhs_batch(0.0, Y + half * k1, P)
            k3 = rhs_batch(0.0, Y + half * k2, P)
            k4 = rhs_batch(0.0, Y + h * k3, P)
            Y = Y + sixth * (k1 + 2 * k2 + 2 * k3 + k4)
    return {"t": np.linspace(0.0, t_end, n_save), "channels": out}


# ------------------------------------------------------------------------------------------
# Metrics (docs/tug_towline_barge.md's definitions), for the agreement checks
# ------------------------------------------------------------------------------------------


def metrics(t: np.ndarray, ch: dict, window_start: float = 1.0) -> dict[str, float]:
    """Table 5 metrics over t >= window_start: means, half ranges, psi2's mean-crossing period."""
    w = t >= window_start

    def half_range(x):
        return 0.5 * float(np.max(x[w]) - np.min(x[w]))

    x = ch["psi2"][w] - np.mean(ch["psi2"][w])
    tw = t[w]
    idx = np.nonzero(x[:-1] * x[1:] < 0)[0]
    tc = tw[idx] + x[idx] / (x[idx] - x[idx + 1]) * (tw[idx + 1] - tw[idx])
    period = 2 * (tc[-1] - tc[0]) / (len(tc) - 1) if len(tc) >= 3 else float("nan")
    return {
        "u1_mean": float(np.mean(ch["u1"][w])),
        "psi1_amplitude": half_range(ch["psi1"]),
        "psi2_amplitude": half_range(ch["psi2"]),
        "delta1_amplitude": half_range(ch["delta1"]),
        "Y1_amplitude": half_range(ch["Y1"]),
        "Y2_amplitude": half_range(ch["Y2"]),
        "psi2_period": float(period),
        "tension_tug_mean": float(np.mean(ch["tension_tug"][w])),
        "tension_tug_peak": float(np.max(ch["tension_tug"][w])),
        "tension_barge_mean": float(np.mean(ch["tension_barge"][w])),
        "tension_barge_peak": float(np.max(ch["tension_barge"][w])),
    }


def equilibrium_speed_batch(params_batch: dict, iterations: int = 80) -> np.ndarray:
    """``equilibrium_speed`` of every case of a batch (vectorised bisection on [0.1, 10] m/s)."""
    p = params_batch
    lo = np.full(np.shape(p["line_length"]), 0.1)
    hi = np.full_like(lo, 10.0)

    def surplus(U):
        XH1, _, _ = hull_forces(p, "t_", U, 0.0 * U, 0.0 * U)
        XH2, _, _ = hull_forces(p, "b_", U, 0.0 * U, 0.0 * U)
        FC = -0.5 * p["rho"] * p["S_node"] * p["CF"] * U * U
        return propeller_thrust(p, U) + XH1 + XH2 + p["n_nodes"] * FC

    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        pos = surplus(mid) > 0
        lo, hi = np.where(pos, mid, lo), np.where(pos, hi, mid)
    return 0.5 * (lo + hi)


def initial_state_batch(params_batch: dict, line_angle: float = INITIAL_LINE_ANGLE) -> np.ndarray:
    """``initial_state`` of every case of a batch, shape (B, 2n+1), one row per case."""
    N = params_batch["n_nodes"]
    n = N + 5
    U = equilibrium_speed_batch(params_batch)
    y = np.zeros((U.shape[0], 2 * n + 1))
    y[:, 3 : 4 + N] = line_angle
    y[:, n] = U
    return y
