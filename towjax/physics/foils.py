"""Viscous forces of a streamlined hull and of low-aspect-ratio fins (the towfish of seed 004).

Hydrodynamic angles (section V.C of the two-stage towfish paper): alpha = atan(w / u),
beta = asin(v / |v|) of the body's velocity relative to the water; the current frame's rotation
R_BC(alpha, beta) takes current-frame vectors to the body frame.

Hull (the paper's model, axial symmetry):
    F_hull = -R_BC [CD0 + CDa (alpha^2 + beta^2), CLa beta, CLa alpha]^T P_dyn S,
    M_hull = [0, Cma alpha, -Cma beta]^T P_dyn S L,    P_dyn = rho |v|^2 / 2.

Fin (one surface): lift C_L = CLa_f gamma (gamma the total angle, deflection included) and drag
C_D = C_D0 + C_L^2 / (pi e AR) (Anderson 2001, Fundamentals of Aerodynamics, eq. 5.63; the
paper prints the induced term as CLa gamma^2 / (pi e AR)), on the fin's planform area; stall by
a smooth blend to the flat-plate normal-force model C_L = sin(2 gamma), C_D = C_D0 + 2 sin^2 gamma
(Hoerner 1965, Fluid-Dynamic Drag, ch. 3; Hoerner & Borst 1985, Fluid-Dynamic Lift, ch. 4) beyond
the stall angle. The lift-curve slope of a low-aspect-ratio fin is DATCOM's
(Finck 1978, USAF Stability and Control DATCOM, section 4.1.3.2, eq. 4.1.3.2-49, the Helmbold form):
    CLa_f = 2 pi A / (2 + sqrt(A^2 / kappa^2 (1 + tan^2 Lambda_c/2) + 4)),  kappa = a0 / (2 pi),
with a0 the section's lift-curve slope. Everything is pure jnp; angles in radians.
"""

from __future__ import annotations

import jax.numpy as jnp
from jax import Array
from jax.typing import ArrayLike

__all__ = ["datcom_lift_slope", "fin_force", "hull_viscous_wrench", "hydrodynamic_angles", "rotation_current_to_body"]


def datcom_lift_slope(
    aspect_ratio: ArrayLike, section_slope: ArrayLike = 2 * jnp.pi * 0.912, sweep_half_chord: ArrayLike = 0.0
) -> Array:
    """CLa [1/rad] of a fin of ``aspect_ratio`` A (DATCOM 4.1.3.2-49, incompressible; module docstring)."""
    A = jnp.asarray(aspect_ratio)
    kappa = jnp.asarray(section_slope) / (2 * jnp.pi)
    return 2 * jnp.pi * A / (2 + jnp.sqrt(A**2 / kappa**2 * (1 + jnp.tan(sweep_half_chord) ** 2) + 4))


def hydrodynamic_angles(v_rel: ArrayLike) -> tuple[Array, Array, Array]:
    """(alpha, beta, |v|) of the body-frame relative velocity ``v_rel`` (3,) [m/s]."""
    u, v, w = v_rel[0], v_rel[1], v_rel[2]
    speed = jnp.sqrt(u**2 + v**2 + w**2 + 1e-12)
    return jnp.arctan2(w, u), jnp.arcsin(jnp.clip(v / speed, -1.0, 1.0)), speed


def rotation_current_to_body(alpha: ArrayLike, beta: ArrayLike) -> Array:
    """R_BC(alpha, beta) (3, 3) of section V.C."""
    ca, sa, cb, sb = jnp.cos(alpha), jnp.sin(alpha), jnp.cos(beta), jnp.sin(beta)
    zero = jnp.zeros_like(ca)
    return jnp.stack(
        [jnp.stack([ca * cb, -ca * sb, -sa]), jnp.stack([sb, cb, zero]), jnp.stack([sa * cb, -sa * sb, ca])]
    )


def hull_viscous_wrench(
    v_rel: ArrayLike,
    density: ArrayLike,
    area: ArrayLike,
    length: ArrayLike,
    cd0: ArrayLike,
    cd_alpha: ArrayLike,
    cl_alpha: ArrayLike,
    cm_alpha: ArrayLike,
) -> tuple[Array, Array]:
    """(F_hull [N], M_hull [N m] about the CB), body frame, of the paper's hull model (module
    docstring); ``area`` S [m^2], ``length`` L [m], coefficients per rad (per rad^2 for CDa)."""
    alpha, beta, speed = hydrodynamic_angles(v_rel)
    q = 0.5 * jnp.asarray(density) * speed**2
    coeff = jnp.stack([cd0 + cd_alpha * (alpha**2 + beta**2), cl_alpha * beta, cl_alpha * alpha])
    force = -rotation_current_to_body(alpha, beta) @ coeff * q * area
    moment = jnp.stack([jnp.zeros_like(alpha), cm_alpha * alpha, -cm_alpha * beta]) * q * area * length
    return force, moment


def _sigmoid(x: Array) -> Array:
    return 0.5 * (1.0 + jnp.tanh(0.5 * x))


def fin_force(
    v_local: ArrayLike,
    normal: ArrayLike,
    deflection: ArrayLike,
    density: ArrayLike,
    area: ArrayLike,
    cl_alpha: ArrayLike,
    aspect_ratio: ArrayLike,
    span_efficiency: ArrayLike,
    cd0: ArrayLike,
    stall_angle: ArrayLike,
    stall_sharpness: ArrayLike = 40.0,
) -> Array:
    """Force [N] (3,), body frame, on one fin (module docstring).

    ``v_local`` (3,) the velocity of the fin's centre of pressure relative to the water (v_rel +
    omega x r_f in the body frame); ``normal`` (3,) the unit
    normal of the fin's plane: z (0, 0, 1) for a horizontal fin, y for a vertical one (the fin
    lies in the plane spanned by x and the span; the span-wise flow component is ignored);
    ``deflection`` [rad] the trailing-edge-down (horizontal) or trailing-edge-to-port (vertical,
    normal y) rotation, which adds to the angle of attack gamma = atan2(v_n, v_x) + deflection;
    ``area`` the planform area [m^2]; ``stall_angle`` [rad]; ``stall_sharpness`` [1/rad] of the
    blend from attached flow to the flat-plate model.
    """
    v_local = jnp.asarray(v_local)
    n = jnp.asarray(normal)
    vx = v_local[0]
    vn = v_local @ n
    gamma = jnp.arctan2(vn, vx) + deflection
    q = 0.5 * jnp.asarray(density) * (vx**2 + vn**2)
    cl_att = cl_alpha * gamma
    cd_att = cd0 + cl_att**2 / (jnp.pi * span_efficiency * aspect_ratio)
    cl_sep = jnp.sin(2.0 * gamma)
    cd_sep = cd0 + 2.0 * jnp.sin(gamma) ** 2
    blend = _sigmoid(stall_sharpness * (jnp.abs(gamma) - stall_angle))
    cl = (1.0 - blend) * cl_att + blend * cl_sep
    cd = (1.0 - blend) * cd_att + blend * cd_sep
    speed = jnp.sqrt(vx**2 + vn**2 + 1e-12)
    ex = jnp.array([1.0, 0.0, 0.0])
    drag_dir = -(vx * ex + vn * n) / speed  # opposes the fin's motion through the water
    lift_dir = (-vn * ex + vx * n) / speed * -1.0  # perpendicular to it, in the fin's x-normal plane
    return q * area * (cl * lift_dir + cd * drag_dir)
