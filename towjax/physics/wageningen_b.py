"""Open-water K_T and K_Q of the Wageningen B-screw series, as polynomials (pure JAX).

K_T = sum C (J)^s (P/D)^t (A_E/A_0)^u Z^v (39 terms), K_Q likewise (47 terms), the regression
of Oosterveld & van Oossanen (1975), "Further computer-analyzed data of the Wageningen B-screw
series", International Shipbuilding Progress 22(251), 251-262, Table 1 (Reynolds number 2e6,
no Reynolds correction applied). The coefficients (C, s, t, u, v) were transcribed from two
independent public implementations that cite that table and agree term by term (a Python
naval-architecture package and a MATLAB open-water routine);
``tests/systems/tug_towline_barge/test_propulsion.py`` checks the sum of the coefficients, a few
tabulated points and that B4-43 at P/D = 0.721 (the KVLCC2 propeller: 4 blades, A_E/A_0 = 0.431)
reproduces the MMG standard K_T curve of Yasukawa &
Yoshimura (2015) within 0.014 for J <= 0.4. Valid for 2 <= Z <= 7, 0.30 <= A_E/A_0 <= 1.05,
0.5 <= P/D <= 1.4 (the polynomials are smooth, so lower pitches extrapolate gracefully but
outside the fitted range).
"""

from __future__ import annotations

from jax import Array

# (C, s, t, u, v): C * J**s * (P/D)**t * (AE/A0)**u * Z**v
KT_TERMS: tuple[tuple[float, int, int, int, int], ...] = (
    (0.00880496, 0, 0, 0, 0),
    (-0.204554, 1, 0, 0, 0),
    (0.166351, 0, 1, 0, 0),
    (0.158114, 0, 2, 0, 0),
    (-0.147581, 2, 0, 1, 0),
    (-0.481497, 1, 1, 1, 0),
    (0.415437, 0, 2, 1, 0),
    (0.0144043, 0, 0, 0, 1),
    (-0.0530054, 2, 0, 0, 1),
    (0.0143481, 0, 1, 0, 1),
    (0.0606826, 1, 1, 0, 1),
    (-0.0125894, 0, 0, 1, 1),
    (0.0109689, 1, 0, 1, 1),
    (-0.133698, 0, 3, 0, 0),
    (0.00638407, 0, 6, 0, 0),
    (-0.00132718, 2, 6, 0, 0),
    (0.168496, 3, 0, 1, 0),
    (-0.0507214, 0, 0, 2, 0),
    (0.0854559, 2, 0, 2, 0),
    (-0.0504475, 3, 0, 2, 0),
    (0.010465, 1, 6, 2, 0),
    (-0.00648272, 2, 6, 2, 0),
    (-0.00841728, 0, 3, 0, 1),
    (0.0168424, 1, 3, 0, 1),
    (-0.00102296, 3, 3, 0, 1),
    (-0.0317791, 0, 3, 1, 1),
    (0.018604, 1, 0, 2, 1),
    (-0.00410798, 0, 2, 2, 1),
    (-0.000606848, 0, 0, 0, 2),
    (-0.0049819, 1, 0, 0, 2),
    (0.0025983, 2, 0, 0, 2),
    (-0.000560528, 3, 0, 0, 2),
    (-0.00163652, 1, 2, 0, 2),
    (-0.000328787, 1, 6, 0, 2),
    (0.000116502, 2, 6, 0, 2),
    (0.000690904, 0, 0, 1, 2),
    (0.00421749, 0, 3, 1, 2),
    (5.65229e-05, 3, 6, 1, 2),
    (-0.00146564, 0, 3, 2, 2),
)

KQ_TERMS: tuple[tuple[float, int, int, int, int], ...] = (
    (0.00379368, 0, 0, 0, 0),
    (0.00886523, 2, 0, 0, 0),
    (-0.032241, 1, 1, 0, 0),
    (0.00344778, 0, 2, 0, 0),
    (-0.0408811, 0, 1, 1, 0),
    (-0.108009, 1, 1, 1, 0),
    (-0.0885381, 2, 1, 1, 0),
    (0.188561, 0, 2, 1, 0),
    (-0.00370871, 1, 0, 0, 1),
    (0.00513696, 0, 1, 0, 1),
    (0.0209449, 1, 1, 0, 1),
    (0.00474319, 2, 1, 0, 1),
    (-0.00723408, 2, 0, 1, 1),
    (0.00438388, 1, 1, 1, 1),
    (-0.0269403, 0, 2, 1, 1),
    (0.0558082, 3, 0, 1, 0),
    (0.0161886, 0, 3, 1, 0),
    (0.00318086, 1, 3, 1, 0),
    (0.015896, 0, 0, 2, 0),
    (0.0471729, 1, 0, 2, 0),
    (0.0196283, 3, 0, 2, 0),
    (-0.0502782, 0, 1, 2, 0),
    (-0.030055, 3, 1, 2, 0),
    (0.0417122, 2, 2, 2, 0),
    (-0.0397722, 0, 3, 2, 0),
    (-0.00350024, 0, 6, 2, 0),
    (-0.0106854, 3, 0, 0, 1),
    (0.00110903, 3, 3, 0, 1),
    (-0.000313912, 0, 6, 0, 1),
    (0.0035985, 3, 0, 1, 1),
    (-0.00142121, 0, 6, 1, 1),
    (-0.00383637, 1, 0, 2, 1),
    (0.0126803, 0, 2, 2, 1),
    (-0.00318278, 2, 3, 2, 1),
    (0.00334268, 0, 6, 2, 1),
    (-0.00183491, 1, 1, 0, 2),
    (0.000112451, 3, 2, 0, 2),
    (-2.97228e-05, 3, 6, 0, 2),
    (0.000269551, 1, 0, 1, 2),
    (0.00083265, 2, 0, 1, 2),
    (0.00155334, 0, 2, 1, 2),
    (0.000302683, 0, 6, 1, 2),
    (-0.0001843, 0, 0, 2, 2),
    (-0.000425399, 0, 3, 2, 2),
    (8.69243e-05, 3, 3, 2, 2),
    (-0.0004659, 0, 6, 2, 2),
    (5.54194e-05, 1, 6, 2, 2),
)


# the powers of J and P/D that occur in both regressions
J_POWERS: tuple[int, ...] = (3, 2, 1, 0)
PD_POWERS: tuple[int, ...] = (6, 3, 2, 1, 0)
Table = dict[tuple[int, int], Array]


def collapsed_table(terms: tuple[tuple[float, int, int, int, int], ...], area_ratio: Array, blades: Array) -> Table:
    """The regression collapsed over (A_E/A_0, Z): {(s, t): c_st} with K = sum c_st J^s (P/D)^t
    (at most 4 x 5 coefficients, s <= 3, t in 0, 1, 2, 3, 6)."""
    coeff: Table = {}
    for c, s, t, u, v in terms:
        term = c * area_ratio**u * blades**v if (u or v) else c
        coeff[(s, t)] = coeff[(s, t)] + term if (s, t) in coeff else term
    return coeff


def evaluate(table: Table, J: Array, PD: Array) -> Array:
    """sum c_st J^s PD^t of a collapsed table: Horner in J of the rows' sums in PD."""
    out = 0.0
    for s in J_POWERS:
        row = 0.0
        for t in PD_POWERS:
            if (s, t) in table:
                row = row + table[(s, t)] * PD**t
        out = out * J + row
    return out


def pitch_polynomial(table: Table, J: Array) -> dict[int, Array]:
    """The table at a fixed J as a polynomial in P/D: {t: d_t} with K = sum d_t (P/D)^t,
    d_t = sum_s c_st J^s (Horner in J)."""
    out: dict[int, Array] = {}
    for t in PD_POWERS:
        d = None
        for s in J_POWERS:
            c = table.get((s, t))
            if d is None:
                d = c
            else:
                d = d * J if c is None else d * J + c
        if d is not None:
            out[t] = d
    return out


def thrust_coefficient(J: Array, pitch_ratio: Array, area_ratio: Array, blades: Array) -> Array:
    """K_T [-] of a B-series screw at advance ratio J [-], P/D, A_E/A_0 and blade number Z."""
    return evaluate(collapsed_table(KT_TERMS, area_ratio, blades), J, pitch_ratio)


def torque_coefficient(J: Array, pitch_ratio: Array, area_ratio: Array, blades: Array) -> Array:
    """K_Q [-] = Q / (rho n^2 D^5) of a B-series screw (arguments as ``thrust_coefficient``)."""
    return evaluate(collapsed_table(KQ_TERMS, area_ratio, blades), J, pitch_ratio)
