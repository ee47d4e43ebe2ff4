"""Semi-empirical hull and fin coefficients of the towfish (the paper estimates them without
tabulating them; these are the documented standard methods, and the presets file
``towjax/systems/towfish_two_stage/two_stage_towfish_2005.toml`` holds their results, which a test recomputes).

Hull: a prolate spheroid of the frame's length L (80 in) and the diameter d that displaces the
towfish's volume (mass (1 + buoyancy fraction) / rho), truncated at the fin station to a base
of diameter d_b (an assumption: the open frame carries the fins there).

- CD0 (on the frontal area S = pi d^2 / 4): ITTC-1957 friction line C_f = 0.075 / (log10 Re - 2)^2
  at the reference speed, times Hoerner's form factor of a streamlined body of revolution
  1 + 1.5 (d/L)^1.5 + 7 (d/L)^3 (Hoerner 1965, Fluid-Dynamic Drag, ch. 6, eq. 29), times the
  spheroid's wetted area over S.
- CLa (per rad, on S): slender-body theory with Munk's apparent-mass factor, 2 (k2 - k1) S_b / S
  (Munk 1924, NACA TR 184; DATCOM 4.2.1.1), the lift of the truncated base (the ideal-fluid Munk
  moment of the closed body is already in Kirchhoff's equations, P x v).
- Cma (per rad, on S L): that base lift acting at the base station x = -L/2 about the CB:
  -CLa / 2 (stabilising).
- CDa (per rad^2): the body-axis normal force resolved along the flow, CDa = CLa.
Fins (NACA 0012, four identical rectangular fins of chord c and exposed span s):
- section lift-curve slope a0 = 0.1 per deg (Abbott & von Doenhoff 1959, Theory of Wing Sections,
  NACA 0012 data at Re = 3e6 to 9e6), kappa = a0 / 2 pi;
- effective aspect ratio 2 s / c (the hull acts as a reflection plane; DATCOM 4.3.1.2);
- CLa from DATCOM's Helmbold form (``towjax.physics.foils.datcom_lift_slope``);
- profile drag C_D0 = 0.008 (Sheldahl & Klimas 1981, SAND80-2114, NACA 0012 at Re ~ 5e5);
- span efficiency e = 0.9 (Anderson 2001, section 5.3.4); stall angle 18 deg (the 2-D section
  stalls at 14-16 deg at Re ~ 1e6, Sheldahl & Klimas; a low-aspect-ratio fin stalls later);
- added mass of each fin: a rectangular plate moving normal to itself, C_A rho pi c^2 s / 4 with
  C_A = 0.64 at s / c = 1.25 (DNV-RP-H103 (2011), Table A-2).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from towjax.physics.foils import datcom_lift_slope
from towjax.physics.rigid_body_6dof import spheroid_added_mass

GRAVITY = 9.80665
KINEMATIC_VISCOSITY = 1.19e-6  # m^2/s, sea water at 15 deg C (ITTC 7.5-02-01-03)


def hull_geometry(mass: float, buoyancy_fraction: float, length: float, density: float) -> dict[str, float]:
    """Volume [m^3], diameter d [m], frontal area S [m^2], wetted area [m^2] of the spheroid hull."""
    volume = mass * (1.0 + buoyancy_fraction) / density
    d = math.sqrt(6.0 * volume / (math.pi * length))
    a, b = length / 2, d / 2
    e = math.sqrt(1 - (b / a) ** 2)
    wetted = 2 * math.pi * b**2 * (1 + a / (b * e) * math.asin(e))
    return {"volume": volume, "diameter": d, "area": math.pi * d**2 / 4, "wetted_area": wetted}


def estimate(towfish: dict[str, Any], fins: dict[str, Any], density: float) -> dict[str, float]:
    """The coefficients of the module docstring from the presets' geometry tables."""
    g = hull_geometry(towfish["mass_kg"], towfish["buoyancy_fraction"], towfish["hull_length_m"], density)
    L, d = towfish["hull_length_m"], g["diameter"]
    re = towfish["reference_speed_mps"] * L / KINEMATIC_VISCOSITY
    cf = 0.075 / (math.log10(re) - 2) ** 2
    form = 1 + 1.5 * (d / L) ** 1.5 + 7 * (d / L) ** 3
    m11, m22, _ = (float(x) for x in spheroid_added_mass(L, d, density))
    mf = density * g["volume"]
    k2_k1 = (m22 - m11) / mf
    base = (towfish["base_diameter_over_d"]) ** 2
    cl_alpha = 2 * k2_k1 * base
    a0 = 0.1 * 180 / math.pi  # 0.1 per deg, in per rad
    aspect = 2 * fins["span_m"] / fins["chord_m"]
    fin_cla = float(datcom_lift_slope(aspect, a0))
    return {
        "diameter_m": d, "frontal_area_m2": g["area"], "wetted_area_m2": g["wetted_area"], "cd0": cf * form *
        g["wetted_area"] / g["area"], "cl_alpha_per_rad": cl_alpha, "cm_alpha_per_rad": -0.5 * cl_alpha,
        "cd_alpha_per_rad2": cl_alpha, "fin_aspect_ratio": aspect, "fin_cl_alpha_per_rad": fin_cla,
        "fin_added_mass_kg": 0.64 * density * math.pi * fins["chord_m"] ** 2 * fins["span_m"] / 4,
    }  # fmt: skip


def fin_layout(fins: dict[str, Any], base_radius: float) -> tuple[np.ndarray, np.ndarray]:
    """(positions (4, 3) [m], normals (4, 3)) of the starboard and port planes and the upper and
    lower vertical fins: centres of pressure at the quarter chord station x and mid span."""
    r = base_radius + 0.5 * fins["span_m"]
    x = fins["x_m"]
    pos = np.array([[x, r, 0.0], [x, -r, 0.0], [x, 0.0, -r], [x, 0.0, r]])
    normal = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [0.0, 1.0, 0.0]])
    return pos, normal


def added_mass_matrix(
    length: float, diameter: float, density: float, positions: np.ndarray, normals: np.ndarray, fin_added_mass: float
) -> np.ndarray:
    """(6, 6) added mass about the CB: the spheroid's diagonal (``spheroid_added_mass``) plus each
    fin's m_a g g^T with g = [n, r_f x n] (its normal velocity n . (v + omega x r_f) = g . [v; omega]),
    which gives the fins' heave, pitch, roll and the heave-pitch coupling terms."""
    m11, m22, i55 = (float(x) for x in spheroid_added_mass(length, diameter, density))
    A = np.diag([m11, m22, m22, 0.0, i55, i55])
    for r, n in zip(positions, normals, strict=True):
        g = np.concatenate([n, np.cross(r, n)])
        A += fin_added_mass * np.outer(g, g)
    return A
