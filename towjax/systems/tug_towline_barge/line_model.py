"""The selectable towline model of the tug-towline-barge system: ``towline.model``.

- ``"rigid"`` (the default): the chain of rigid segments of ``model`` (Fitriadhy & Yasukawa 2011);
  a configuration that leaves the key out, or gives "rigid", builds exactly the case it always
  built (the same pytree and state, so bitwise the same results).
- ``"elastic"``: the same ships and line on ``physics.towline_elastic`` (``model_elastic``), with
  ``towline.axial_stiffness_N`` EA [N] (default ``DEFAULT_AXIAL_STIFFNESS``) and
  ``towline.damping_ratio`` zeta (default 0.5, the seed 001 value). The case starts from the
  chain's initial state (``from_rigid_state``) and runs with the fixed-step "rk4":
  with ``simulation.solver = "rk4"`` at ``simulation.dt0_s``, which must not exceed the line's
  stable step (an error naming ``simulation.dt0_s`` otherwise, before anything is compiled);
  with any other solver (the default "tsit5") at the automatic step, the largest divisor of
  ``simulation.save_dt_s`` not above ``simulation.step_fraction`` (default 1) times the stable
  step. A sweep whose elastic cases differ in their line (length, stiffness, nodes) names "rk4"
  and one ``dt0_s`` for all (the engine runs a chunk's cases with one set of options).
  With ``simulation.integrator = "implicit"`` (issue 31) the line runs by generalised-alpha and
  the ships by RK4 at ``simulation.implicit_dt_s`` (``model_elastic.IMPLICIT_DT`` when left out,
  a divisor of ``save_dt_s``), whatever ``solver`` says (``model_elastic.implicit_step``).
"""

from __future__ import annotations

import dataclasses
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
from jax import Array

import towjax.systems.tug_towline_barge.model_elastic as me
from towjax.core.registry import Case, ConfigError
from towjax.physics.towline_lumped_mass import node_velocities, segment_length
from towjax.systems.tug_towline_barge.model import TowingSystem, TowState, accelerations, positions, quasi_velocities

# EA [N] of the default elastic line: strain 0.1 % at the Table 5 tensions (about 100 kN); the
# rigid-limit study (docs/line_models.md) finds the Table 5 metrics within 2 % of the chain's
DEFAULT_AXIAL_STIFFNESS = 1e8
DEFAULT_DAMPING_RATIO = 0.5  # seed 001 (Yoon & Kim 2012, section 2.2), axial


def line_model(config: dict[str, Any]) -> str:
    """``towline.model`` of a configuration ("rigid" when left out)."""
    towline = config.get("towline") if isinstance(config, dict) else None
    value = towline.get("model") if isinstance(towline, dict) else None
    return "rigid" if value is None else value


def elastic_parameters(system: Any, config: dict[str, Any]) -> Any:
    """The elastic-line ``TowingSystem`` of a rigid ``system`` built from ``config``'s [towline]."""
    towline = config["towline"]
    return from_rigid(
        system,
        float(towline.get("axial_stiffness_N", DEFAULT_AXIAL_STIFFNESS)),
        float(towline.get("damping_ratio", DEFAULT_DAMPING_RATIO)),
    )


def elastic_case(case: Case) -> Case:
    """The elastic-line case of a built rigid-line ``case`` (module docstring): parameters, the
    initial state mapped from the chain's, the fixed RK4 options; ``ConfigError`` on
    ``simulation.dt0_s`` where a given rk4 step is above the line's stable step."""
    system = elastic_parameters(case.system, case.config)
    y0 = jax.tree.map(np.asarray, _from_rigid_state_jit(case.system, system, case.initial_state))
    sim = case.config["simulation"]
    save_dt = float(sim["save_dt_s"])
    if sim.get("integrator") == "implicit":  # the implicit line's step: save_dt / n (checked by ``check``)
        dt = save_dt / max(1, round(save_dt / float(sim.get("implicit_dt_s") or me.IMPLICIT_DT)))
        system = dataclasses.replace(system, elastic=dataclasses.replace(system.elastic, integrator="implicit"))
        # generalised-alpha starts from the true acceleration of the line's initial state
        y0 = dataclasses.replace(y0, node_acceleration=np.asarray(me.line_rates(system, y0).node_velocity_dot))
    elif sim["solver"] == "rk4":
        dt = float(sim["dt0_s"])
        stable = me.stable_step(system)
        if dt > stable:
            raise ConfigError([("simulation.dt0_s", f"the elastic line's stable RK4 step is {stable:.4g} s "
                                                    f"(towline_elastic.stable_time_step), got {dt:g}")])  # fmt: skip
    else:
        dt = me.time_step(system, save_dt, float(sim.get("step_fraction", 1.0)))
    steps = int(round(float(sim["t_end_s"]) / dt))
    options = dataclasses.replace(case.options, solver="rk4", adaptive=False, dt0=dt, max_steps=max(steps, 1))
    return dataclasses.replace(case, system=system, initial_state=y0, options=options)


def check(config: dict[str, Any]) -> list[tuple[str, str]]:
    """The line model's own rules beyond the schema: ``simulation.step_fraction`` only for the
    elastic line (the rigid one runs the solver it is given); a bridle only on the rigid one."""
    sim = config.get("simulation")
    if isinstance(sim, dict) and sim.get("step_fraction") is not None and line_model(config) != "elastic":
        return [("simulation.step_fraction", f'only the elastic line takes it (towline.model = "elastic"), got '
                                             f"{sim['step_fraction']!r}")]  # fmt: skip
    errors = _implicit_errors(config, sim) if isinstance(sim, dict) else []
    if errors:
        return errors
    bridle = config.get("bridle")
    if isinstance(bridle, dict) and bridle.get("legs") == 2 and line_model(config) == "elastic":
        return [("bridle.legs", 'a bridle is modelled on the rigid chain here (towline.model = "rigid") and on '
                                "the elastic line of the yoon_kim_2012 system, not on this system's elastic line, "
                                "got 2")]  # fmt: skip
    return []


def _implicit_errors(config: dict[str, Any], sim: dict[str, Any]) -> list[tuple[str, str]]:
    """``simulation.integrator = "implicit"`` only on the elastic line; ``implicit_dt_s`` only with
    it, and a divisor of ``save_dt_s`` (the saved samples fall on its steps)."""
    integrator, step = sim.get("integrator"), sim.get("implicit_dt_s")
    if integrator == "implicit" and line_model(config) != "elastic":
        return [("simulation.integrator", 'the implicit integrator steps the elastic line (towline.model = "elastic"); '
                 'the rigid chain runs the solver it is given, got "implicit"')]  # fmt: skip
    if step is None:
        return []
    if integrator != "implicit":
        return [("simulation.implicit_dt_s", f'only the implicit integrator takes it (simulation.integrator = '
                 f'"implicit"), got {step!r}')]  # fmt: skip
    from towjax.analysis.config import divides
    from towjax.systems.tug_towline_barge.scenario import DEFAULT_SCENARIO

    save_dt = sim.get("save_dt_s", DEFAULT_SCENARIO["simulation"]["save_dt_s"])
    if isinstance(save_dt, (int, float)) and isinstance(step, (int, float)) and step > 0:
        if not divides(save_dt, step):
            return [("simulation.implicit_dt_s", f"must divide simulation.save_dt_s = {save_dt!r} s (the saved samples "
                     f"fall on its steps), got {step!r}")]  # fmt: skip
    return []


def from_rigid(
    system: TowingSystem, axial_stiffness: Array | float, damping_ratio: Array | float = 0.5
) -> TowingSystem:
    """The elastic-line system of a rigid-line ``system``: the same ships, propulsion, autopilot
    and line, with the ``model_elastic.ElasticLink`` EA = ``axial_stiffness`` [N], zeta =
    ``damping_ratio`` and the line's plane at ``model_elastic.LINE_DEPTH``."""
    like = np.asarray(system.tow_point_tug, dtype=float)
    link = me.ElasticLink(
        axial_stiffness=np.asarray(axial_stiffness, dtype=float) + 0.0 * like,
        damping_ratio=np.asarray(damping_ratio, dtype=float) + 0.0 * like,
        line_depth=np.asarray(me.LINE_DEPTH) + 0.0 * like,
    )
    return dataclasses.replace(system, elastic=link)


def from_rigid_state(rigid: TowingSystem, system: TowingSystem, y: TowState) -> me.ElasticTowState:
    """The elastic state matching the chain state ``y`` of ``rigid`` (one case): the same ship
    positions, headings and velocities, the same node velocities; each segment j stretched by its
    chain tension T_j / EA (``model.accelerations``; none where T_j < 0), the nodes placed along
    the chain's segment angles from the tug's tow point, the barge at the end of the last one."""
    N = rigid.towline.n_nodes
    psi1, theta, psi2 = y.q[2], y.q[3 : 4 + N], y.q[4 + N]
    pos = positions(rigid, y.q)
    _, tension = accelerations(rigid, y)
    ls = segment_length(rigid.towline) * (1.0 + jnp.maximum(tension, 0.0) / system.elastic.axial_stiffness)
    Xn = pos["X0"] - jnp.cumsum(ls * jnp.cos(theta))
    Yn = pos["Y0"] - jnp.cumsum(ls * jnp.sin(theta))
    X2 = Xn[N] - rigid.tow_point_barge * jnp.cos(psi2)
    Y2 = Yn[N] - rigid.tow_point_barge * jnp.sin(psi2)
    w = quasi_velocities(rigid, y.q, y.q_dot)
    Xd0 = y.q_dot[0] - rigid.tow_point_tug * jnp.sin(psi1) * y.q_dot[2]
    Yd0 = y.q_dot[1] + rigid.tow_point_tug * jnp.cos(psi1) * y.q_dot[2]
    Xd, Yd = node_velocities(rigid.towline, Xd0, Yd0, theta, y.q_dot[3 : 4 + N])
    depth = jnp.full((N,), system.elastic.line_depth)
    return me.ElasticTowState(
        tug=jnp.stack([pos["X1"], pos["Y1"], psi1, w[0], w[1], w[2]]),
        barge=jnp.stack([X2, Y2, psi2, w[3], w[4], w[5]]),
        node_position=jnp.stack([Xn[:N], Yn[:N], depth], axis=-1),
        node_velocity=jnp.stack([Xd[:N], Yd[:N], jnp.zeros((N,))], axis=-1),
        rudder_angle=jnp.asarray(y.rudder_angle, dtype=float),
    )


_from_rigid_state_jit = jax.jit(from_rigid_state)
