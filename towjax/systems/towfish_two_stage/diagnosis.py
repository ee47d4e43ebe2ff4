"""Linear stability of the towfish's steady tow and the mechanism of its slow modes (issue 24,
docs/towfish_low_speed.md): measurements of the model as built, nothing here changes a default
and nothing prints (``benchmarks/studies/towfish_low_speed.py`` prints the tables).

- ``linearise``: the steady tow in calm water (spring pigtail; ``free = "planes"`` the trimmed tow
  with its planes held at the trim, ``"attitude"`` the passive tow, planes at the static
  commands) and the Jacobian A = df/dx of the vector field about it (forward-mode autodiff on
  the flattened state), its eigenvalues and right and left eigenvectors.
- ``scaled_vector_field``: the model's vector field with each force of ``COMPONENTS`` multiplied
  by its own scale s_k (all 1: ``TowfishSystem.vector_field`` to round-off, with the planes held).
  The field is affine in the scales, so A = A_0 + sum_k A_k with A_k = d^2 f / dx ds_k (A_0: the
  kinematics and the pendulum link's own terms); the eigenvalue's first-order sensitivity to the
  strength of force k is d lambda / d s_k = w^H A_k v / (w^H v) (v, w the right and left
  eigenvectors; Wilkinson 1965, ch. 2), and these sum with A_0's share to lambda exactly:
  ``eigenvalue_shares``.
- ``energy_flow``: for the mode x(t) = Re(xi e^(lambda t)), the cycle-averaged power each force
  puts into it, P_k = Re(dV^H dF_k) / 2 (dF_k the linearised force or moment, dV the velocity it
  acts on: the towfish's NED velocity, its angular velocity, the depressor's velocity), over
  xi_nu^H M xi_nu (twice the mode's kinetic energy, M the generalised inertia): a force with
  P_k > 0 feeds the mode. A conservative force (a symmetric stiffness) gives a share
  proportional to sigma = Re(lambda); the damping and circulatory forces (lift) the rest. The
  shares and the inertial terms (added mass, the rotating frame, the link's reaction) sum to
  sigma.
- ``coefficient_sensitivity``: d sigma / d ln p of the least stable mode for a named coefficient p
  by central differences with the trim solved again (the trim moves with p).

Frames and units as ``model``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import scipy.linalg
from jax.flatten_util import ravel_pytree

from towjax.physics.foils import fin_force, hull_viscous_wrench
from towjax.physics.pendulum_tow import constrained_acceleration, link_drag, surface_pivot_motion
from towjax.physics.pigtail_spring_damper import spring_damper_force
from towjax.physics.rigid_body_6dof import body_to_inertial, euler_rates_matrix, generalised_inertia, gravity_wrench
from towjax.systems.towfish_two_stage import build
from towjax.systems.towfish_two_stage.model import TowfishSystem

#: The forces of the tow, each with its own scale in ``scaled_vector_field``.
COMPONENTS = (
    "hull_drag",  # CD0 + CDa (alpha^2 + beta^2) along the flow
    "hull_lift",  # CLa alpha, CLa beta normal to the flow
    "hull_moment",  # Cma alpha, -Cma beta
    "fin_starboard", "fin_port", "fin_upper", "fin_lower",  # lift and drag of each fin
    "net_buoyancy",  # W - B at the CB (the force)
    "cg_moment",  # r_cg x W (the CG offset's moment)
    "munk",  # P x v in the moment equation (the ideal-fluid Munk moment, with the CG offset's part)
    "inertial",  # P x omega, Pi x omega (the rotating frame's terms)
    "pigtail_spring",  # k (|d| - l_0) along the chord
    "pigtail_damper",  # c d_hat . d_dot along the chord
    "pigtail_drag",  # the cable's normal drag, half at each end
    "depressor_weight",  # the depressor's wet weight
    "depressor_drag",  # its quadratic drag
    "catenary_drag",  # the main catenary's normal drag lumped at the depressor
)  # fmt: skip


def fish_rhs(system: TowfishSystem, y: Any) -> dict[str, jax.Array]:
    """The right-hand side of the towfish's Kirchhoff equations (``rigid_body_6dof``), split by
    force: name -> (6,) [N, N m] body frame about the CB (force; moment), the pigtail's pull at
    the nose included (its spring, damper and lumped normal drag)."""
    h, f, tw = system.hull, system.fins, system.tow
    fish = y["fish"]
    R = body_to_inertial(fish["euler"])
    v, w = fish["velocity"], fish["omega"]
    z3 = jnp.zeros(3)

    def hull(cd0: Any, cda: Any, cla: Any, cma: Any) -> jax.Array:
        return jnp.concatenate(hull_viscous_wrench(v, system.density, h.area, h.length, cd0, cda, cla, cma))

    zero = jnp.zeros(())
    out = {"hull_drag": hull(h.cd0, h.cd_alpha, zero, zero), "hull_lift": hull(zero, zero, h.cl_alpha, zero),
           "hull_moment": hull(zero, zero, zero, h.cm_alpha)}  # fmt: skip
    deflection = jnp.concatenate([y["planes"], jnp.zeros(2)])
    for i, name in enumerate(("fin_starboard", "fin_port", "fin_upper", "fin_lower")):
        pos = f.position[i]
        ff = fin_force(v + jnp.cross(w, pos), f.normal[i], deflection[i], system.density, f.area, f.cl_alpha,
                       f.aspect_ratio, f.span_efficiency, f.cd0, f.stall_angle)  # fmt: skip
        out[name] = jnp.concatenate([ff, jnp.cross(pos, ff)])
    fg, mg = gravity_wrench(fish["euler"], h.weight, h.buoyancy, h.r_cg)
    out["net_buoyancy"] = jnp.concatenate([fg, z3])
    out["cg_moment"] = jnp.concatenate([z3, mg])
    inertia = generalised_inertia(h.mass, h.inertia_cb, h.r_cg, h.added_mass)
    P = inertia[:3, :3] @ v + inertia[:3, 3:] @ w
    Pi = inertia[3:, :3] @ v + inertia[3:, 3:] @ w
    out["munk"] = jnp.concatenate([z3, jnp.cross(P, v)])
    out["inertial"] = jnp.concatenate([jnp.cross(P, w), jnp.cross(Pi, w)])
    nose = fish["position"] + R @ h.tow_point
    nose_vel = R @ (v + jnp.cross(w, h.tow_point))
    dep = y["depressor"]
    for name, k, c in (("pigtail_spring", tw.stiffness, 0.0 * tw.damping), ("pigtail_damper", 0.0 * tw.stiffness,
                                                                          tw.damping)):  # fmt: skip
        rest = tw.rest_length if name == "pigtail_spring" else 0.0 * tw.rest_length
        pull = R.T @ spring_damper_force(nose, nose_vel, dep["position"], dep["velocity"], k, c, rest)
        out[name] = jnp.concatenate([pull, jnp.cross(h.tow_point, pull)])
    drag = R.T @ link_drag(dep["position"] - nose, nose_vel, system.density, tw.pigtail_drag_area)
    out["pigtail_drag"] = jnp.concatenate([drag, jnp.cross(h.tow_point, drag)])
    return out


def depressor_forces(system: TowfishSystem, t: Any, y: Any) -> dict[str, jax.Array]:
    """The forces on the depressor but the link's, split by force: name -> (3,) [N] NED (the
    pigtail's spring and damper reacting, its lumped normal drag at this end, the depressor's
    weight and drag, the catenary's drag)."""
    tw, h = system.tow, system.hull
    fish, dep = y["fish"], y["depressor"]
    R = body_to_inertial(fish["euler"])
    nose = fish["position"] + R @ h.tow_point
    nose_vel = R @ (fish["velocity"] + jnp.cross(fish["omega"], h.tow_point))
    pivot, _, _ = surface_pivot_motion(system.waves, tw.speed, t)
    vel = dep["velocity"]
    z = 0.0 * tw.speed
    return {
        "pigtail_spring": -spring_damper_force(nose, nose_vel, dep["position"], vel, tw.stiffness, 0.0 * tw.damping,
                                               tw.rest_length),
        "pigtail_damper": -spring_damper_force(nose, nose_vel, dep["position"], vel, 0.0 * tw.stiffness, tw.damping,
                                               0.0 * tw.rest_length),
        "pigtail_drag": link_drag(dep["position"] - nose, vel, system.density, tw.pigtail_drag_area),
        "depressor_weight": jnp.stack([z, z, tw.depressor_wet_weight]),
        "depressor_drag": -0.5 * system.density * tw.depressor_drag_area * jnp.sqrt(vel @ vel + 1e-12) * vel,
        "catenary_drag": link_drag(dep["position"] - pivot, vel, system.density, tw.link_drag_area),
    }  # fmt: skip


def scaled_vector_field(system: TowfishSystem, t: Any, y: Any, scales: dict[str, Any]) -> Any:
    """The vector field of the spring-pigtail tow with the planes held (no controller dynamics:
    the planes' servo runs to the held command) and each force of ``COMPONENTS`` times its scale
    (missing names: 1). All scales 1: ``system.vector_field`` with ``controller.feedback`` 0."""
    if system.pigtail_model != "spring":
        raise ValueError(f"pigtail_model: the diagnosis takes the spring pigtail, got {system.pigtail_model!r}")

    def s(name: str) -> Any:
        return scales.get(name, 1.0)

    fish = y["fish"]
    h, tw = system.hull, system.tow
    parts = fish_rhs(system, y)
    rhs = sum(s(k) * parts[k] for k in parts)
    inertia = generalised_inertia(h.mass, h.inertia_cb, h.r_cg, h.added_mass)
    acc = jnp.linalg.solve(inertia, rhs)
    dep = y["depressor"]
    forces = depressor_forces(system, t, y)
    force = sum(s(k) * forces[k] for k in forces)
    pivot, pivot_vel, pivot_acc = surface_pivot_motion(system.waves, tw.speed, t)
    dep_acc, _ = constrained_acceleration(dep["position"], dep["velocity"], pivot, pivot_vel, pivot_acc,
                                          tw.depressor_mass, force, tw.link_length, tw.baumgarte[0],
                                          tw.baumgarte[1])  # fmt: skip
    a = system.actuator
    from towjax.physics.pid_digital import rate_limited_servo

    R = body_to_inertial(fish["euler"])
    return {
        "fish": {"position": R @ fish["velocity"], "euler": euler_rates_matrix(fish["euler"]) @ fish["omega"],
                 "velocity": acc[:3], "omega": acc[3:]},
        "depressor": {"position": dep["velocity"], "velocity": dep_acc},
        "planes": rate_limited_servo(y["planes"], y["pid"]["command"], a.time_constant, a.rate_limit,
                                     system.nonlinearity),
        "pid": {"command": jnp.zeros(2), "integral": jnp.zeros(2), "previous": jnp.zeros(2)},
    }  # fmt: skip


def steady_tow(system: TowfishSystem, free: str) -> tuple[Any, TowfishSystem]:
    """(the steady state, the calm system with the planes held) for ``free`` ("planes": trimmed,
    "attitude": passive); raises ``RuntimeError`` if the static solve does not converge."""
    calm = build.calm(system)
    y, res = build.static_equilibrium(calm, free)
    if not res < 1e-8:
        raise RuntimeError(f"static_equilibrium({free!r}) did not converge: residual {res:.3g}")
    held = eqx.tree_at(lambda q: q.controller.feedback, calm, jnp.zeros(()))
    return jax.tree.map(jnp.asarray, y), held


@eqx.filter_jit
def _jacobians(system: TowfishSystem, x0: jax.Array, unravel: Callable[[jax.Array], Any]) -> tuple[Any, Any]:
    def field(x: jax.Array, s: jax.Array) -> jax.Array:
        return ravel_pytree(scaled_vector_field(system, 0.0, unravel(x), dict(zip(COMPONENTS, s, strict=True))))[0]

    ones = jnp.ones(len(COMPONENTS))
    A = jax.jacfwd(field)(x0, ones)
    A_k = jax.jacfwd(jax.jacfwd(field), argnums=1)(x0, ones)  # (n, n, K)
    return A, A_k


class Linearisation(eqx.Module):
    """The linearised steady tow: ``state`` (the steady state pytree), ``x0`` (n,) its flattened
    form, ``labels`` (n,) the flat state's names, ``A`` (n, n), ``A_k`` (K, n, n) per force of
    ``COMPONENTS`` (A = A_0 + sum A_k), ``A_0``, ``eigenvalues`` (m,) [1/s] of the dynamic modes
    (A's neutral directions removed: the held controller, the towfish's and depressor's
    along-track position), sorted least stable first, ``right``, ``left`` (n, m) eigenvectors
    (w_i^H v_i = 1)."""

    state: Any
    x0: Any
    labels: tuple[str, ...] = eqx.field(static=True)
    A: Any
    A_k: Any
    A_0: Any
    eigenvalues: Any
    right: Any
    left: Any


def state_labels(y: Any) -> tuple[str, ...]:
    """The flattened state's names in ``ravel_pytree``'s order (e.g. ``fish.velocity[0]``)."""
    leaves = jax.tree_util.tree_flatten_with_path(y)[0]
    out = []
    for path, leaf in leaves:
        name = ".".join(str(getattr(p, "key", p)) for p in path)
        out += [f"{name}[{i}]" for i in range(int(np.size(leaf)))]
    return tuple(out)


def linearise(system: TowfishSystem, free: str = "planes") -> Linearisation:
    """The linearised steady tow of ``system`` (module docstring)."""
    y, held = steady_tow(system, free)
    x0, unravel = ravel_pytree(y)
    A, A_k = (np.asarray(a) for a in _jacobians(held, x0, unravel))
    A_k = np.moveaxis(A_k, -1, 0)
    A_0 = A - A_k.sum(axis=0)
    ev, W, V = scipy.linalg.eig(A, left=True, right=True)
    keep = np.abs(ev) > 1e-9
    ev, V, W = ev[keep], V[:, keep], W[:, keep]
    order = np.argsort(-ev.real, kind="stable")
    ev, V, W = ev[order], V[:, order], W[:, order]
    left = W / np.conj(np.einsum("ij,ij->j", W.conj(), V))[None, :]  # w_i^H v_i = 1
    return Linearisation(state=y, x0=np.asarray(x0), labels=state_labels(y), A=A, A_k=A_k, A_0=A_0,
                         eigenvalues=ev, right=V, left=left)  # fmt: skip


def eigenvalue_shares(lin: Linearisation, mode: int = 0) -> dict[str, complex]:
    """d lambda / d s_k = w^H A_k v / (w^H v) of mode ``mode`` for each force of ``COMPONENTS``,
    and ``"kinematics and link"`` (A_0's share); they sum to lambda (module docstring)."""
    v, w = lin.right[:, mode], lin.left[:, mode]
    norm = w.conj() @ v
    out = {k: complex(w.conj() @ lin.A_k[i] @ v / norm) for i, k in enumerate(COMPONENTS)}
    out["kinematics and link"] = complex(w.conj() @ lin.A_0 @ v / norm)
    return out


def energy_flow(system: TowfishSystem, lin: Linearisation, mode: int = 0) -> dict[str, float]:
    """Cycle-averaged power into mode ``mode`` per force [1/s] (module docstring): the towfish's
    forces in NED on its NED velocity, Re(dX_dot^H d(R F_k)), plus its moments on its angular
    velocity, Re(d omega^H dM_k) (omega = 0 in the steady tow, so d omega is the true rotation
    rate), plus the depressor's forces on its velocity, each over xi_nu^H M xi_nu; a force
    constant in NED (the net buoyancy's force, the weights) puts no power into a closed
    oscillation. ``"inertia (residual)"``: the growth rate minus their sum (the added mass's
    and the rotating frame's terms, the link's reaction); ``"growth rate"`` Re(lambda).
    ``system``: the one ``lin`` linearised (calm, planes held: ``steady_tow``'s second item)."""
    y = lin.state
    x0 = jnp.asarray(lin.x0)
    _, unravel = ravel_pytree(y)
    xi = lin.right[:, mode]
    labels = lin.labels

    def rows(name: str) -> list[int]:
        return [labels.index(f"{name}[{i}]") for i in range(3)]

    x_dot = lin.A[rows("fish.position")] @ xi  # the towfish's NED velocity
    omega, v_dep = xi[rows("fish.omega")], xi[rows("depressor.velocity")]
    nu = xi[rows("fish.velocity") + rows("fish.omega") + rows("depressor.velocity")]
    h = system.hull
    M = np.zeros((9, 9))
    M[:6, :6] = np.asarray(generalised_inertia(h.mass, h.inertia_cb, h.r_cg, h.added_mass))
    M[6:, 6:] = float(system.tow.depressor_mass) * np.eye(3)
    energy = float(np.real(nu.conj() @ M @ nu))

    def loads(x: jax.Array) -> jax.Array:
        yy = unravel(x)
        R = body_to_inertial(yy["fish"]["euler"])
        fish = fish_rhs(system, yy)
        dep = depressor_forces(system, 0.0, yy)
        z6, z3 = jnp.zeros(6), jnp.zeros(3)
        return jnp.stack([jnp.concatenate([R @ fish.get(k, z6)[:3], fish.get(k, z6)[3:], dep.get(k, z3)])
                          for k in COMPONENTS])  # fmt: skip

    D = np.asarray(jax.jacfwd(loads)(x0)) @ xi  # (K, 9)
    out = {}
    for i, k in enumerate(COMPONENTS):
        p = x_dot.conj() @ D[i, :3] + omega.conj() @ D[i, 3:6] + v_dep.conj() @ D[i, 6:]
        out[k] = float(np.real(p)) / energy
    sigma = float(np.real(lin.eigenvalues[mode]))
    out["inertia (residual)"] = sigma - sum(out.values())
    out["growth rate"] = sigma
    return out


def mode_shape(lin: Linearisation, mode: int = 0, largest: int = 8) -> list[tuple[str, float]]:
    """The ``largest`` components of mode ``mode``'s eigenvector by modulus, normalised to the
    largest (1.0)."""
    v = lin.right[:, mode]
    mag = np.abs(v) / np.max(np.abs(v))
    order = np.argsort(-mag)[:largest]
    return [(lin.labels[i], float(mag[i])) for i in order]


def coefficient_sensitivity(
    system: TowfishSystem, where: Callable[[TowfishSystem], Any], free: str = "planes", step: float = 0.02
) -> tuple[float, float]:
    """(sigma, d sigma / d ln p) of the least stable mode, p the leaf ``where`` selects (scaled by
    1 +- ``step``, the trim solved again for each)."""
    base = float(np.real(linearise(system, free).eigenvalues[0]))
    value = where(system)
    out = []
    for sgn in (1.0, -1.0):
        s = eqx.tree_at(where, system, jnp.asarray(value) * (1.0 + sgn * step))
        out.append(float(np.real(linearise(s, free).eigenvalues[0])))
    return base, (out[0] - out[1]) / (2.0 * step)


__all__ = ["COMPONENTS", "Linearisation", "coefficient_sensitivity", "depressor_forces", "eigenvalue_shares",
           "energy_flow", "fish_rhs", "linearise", "mode_shape", "scaled_vector_field", "state_labels",
           "steady_tow"]  # fmt: skip
