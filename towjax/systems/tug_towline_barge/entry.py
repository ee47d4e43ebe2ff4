"""The registry entry of the tug-towline-barge system (``towjax.core.registry``)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from towjax.core.registry import Case, SystemEntry, TuneSpec
from towjax.systems.tug_towline_barge.model import TowingSystem

NAME = "tug_towline_barge"

# stability metric -> (column, unit) of the "stability" analysis (sections 3 and 6 of the paper)
STABILITY_COLUMNS: dict[str, tuple[str, str]] = {
    "speed": ("speed_mps", "m/s"),
    "margin_eq50": ("margin_eq50_per_s", "1/s"),
    "margin_eq50_steering": ("margin_eq50_steering_per_s", "1/s"),
    "stable_eq50": ("stable_eq50", "bool"),
    "D0": ("D0", "-"),
    "D1": ("D1", "-"),
    "D2": ("D2", "-"),
    "D3": ("D3", "-"),
    "D4": ("D4", "-"),
    "D_hurwitz": ("D_hurwitz", "-"),
    "stable_towed_alone": ("stable_towed_alone", "bool"),
    "margin_autodiff": ("margin_autodiff_per_s", "1/s"),
    "margin_autodiff_ships": ("margin_autodiff_ships_per_s", "1/s"),
}


def check_stability_settings(settings: Mapping[str, Any]) -> list[tuple[str, str]]:
    """``rudder_derivatives = "model" | "table2"`` (docs/stability.md) and ``autodiff`` (bool)."""
    errors = []
    for key, value in settings.items():
        if key == "rudder_derivatives":
            if value not in ("model", "table2"):
                errors.append((key, f'must be "model" or "table2", got {value!r}'))
        elif key == "autodiff":
            if not isinstance(value, bool):
                errors.append((key, f"must be true or false, got {value!r}"))
        else:
            errors.append((key, "unknown key; expected one of ['autodiff', 'rudder_derivatives']"))
    return errors


def stability(system: TowingSystem, settings: Mapping[str, Any]) -> dict[str, Any]:
    """Eq. (50) margins, the Hurwitz coefficients of the towed ship and (``autodiff = true``) the
    margins of the Jacobian of the nonlinear model (``linear.stability_metrics``)."""
    from towjax.systems.tug_towline_barge.linear import stability_metrics

    if not isinstance(system, TowingSystem):
        from towjax.core.registry import ConfigError

        raise ConfigError([("towline.model", "the stability analysis is the rigid chain's linear theory "
                                             '(sections 3 and 6); use towline.model = "rigid"')])  # fmt: skip
    rd = settings.get("rudder_derivatives", "model")
    if system.bridle is None:
        return stability_metrics(system, rudder_derivatives=rd, autodiff=bool(settings.get("autodiff", False)))
    # eq. (50) linearises about straight towing on the centreline, which an asymmetric bridle (apex
    # off the centreline) does not have: an error where the values are known, NaN (status "nan")
    # inside a traced sweep chunk
    import jax
    import jax.numpy as jnp
    import numpy as np

    off, length = system.bridle.apex_y, system.barge.length
    if not isinstance(off, jax.core.Tracer):
        offset = np.abs(np.asarray(off, float))
        if np.any(offset > 1e-9 * np.asarray(length, float)):
            from towjax import scenario

            raise scenario.ScenarioError([("bridle.tow_angle_deg", "the linear analysis (eq. (50)) linearises about "
                                           "straight towing on the centreline; an asymmetric bridle (apex off the "
                                           f"centreline by {float(np.max(offset)):g} m) has no such equilibrium: "
                                           "use 0 here, or simulate")])  # fmt: skip
    out = stability_metrics(system, rudder_derivatives=rd, autodiff=bool(settings.get("autodiff", False)))
    asymmetric = jnp.abs(off) > 1e-9 * length
    return {k: jnp.where(asymmetric, False if v.dtype == bool else jnp.nan, v) for k, v in out.items()}


def build_case(config: dict[str, Any], seed: int = 0) -> Case:
    """``towjax.scenario.build_case`` (the system has no randomness: ``seed`` is not used); with
    ``towline.model = "elastic"`` the elastic-line case of it (``line_model.elastic_case``)."""
    from towjax import scenario
    from towjax.core.registry import ConfigError
    from towjax.systems.tug_towline_barge import line_model

    errors = line_model.check(config)
    if errors:
        raise ConfigError(errors)
    case = scenario.build_case(config)
    return line_model.elastic_case(case) if line_model.line_model(case.config) == "elastic" else case


def build_parameters(config: dict[str, Any]) -> Any:
    """``towjax.scenario.build_system``, or its elastic-line system (``towline.model``)."""
    from towjax import scenario
    from towjax.systems.tug_towline_barge import line_model

    system = scenario.build_system(config)
    return line_model.elastic_parameters(system, config) if line_model.line_model(config) == "elastic" else system


def check(config: dict[str, Any]) -> list[tuple[str, str]]:
    from towjax import scenario
    from towjax.systems.tug_towline_barge import line_model

    return scenario.check(config) + line_model.check(config)


def presets() -> dict[str, list[str]]:
    from towjax import presets as p

    return {"tug": p.tug_names(), "barge": p.barge_names()}


def plot_run(ts: Any, channels: Mapping[str, Any], title: str = "") -> Any:
    """Fig. 7-style figure of one run (``towjax.plots.figure_run``; matplotlib imported on use)."""
    from towjax.plots import figure_run

    return figure_run(ts, channels, title=title)


def _setter(leaf: Any, scale: Any = None, kind: str = "float") -> Any:
    """``set(systems, values)`` writing ``values`` (n,) into the leaf ``leaf(systems)`` of a
    stacked pytree, times ``scale(systems)`` (the hull length of a ratio) where given, in the same
    float64 operations as ``scenario.build_system`` (so the result is bitwise the same)."""

    def set_leaf(systems: TowingSystem, values: Any) -> TowingSystem:
        import equinox as eqx
        import numpy as np

        if kind == "flag":
            v = np.where(np.asarray(values).astype(bool), 1.0, 0.0)
        else:
            v = np.asarray(values, dtype=float)
        if scale is not None:
            v = v * np.asarray(scale(systems), dtype=float)
        return eqx.tree_at(leaf, systems, v)

    return set_leaf


# scenario paths that enter the parameters through one leaf each (``SystemEntry.leaf_paths``):
# the sweep engine builds one system per distinct rest of a chunk's configurations and sets these
# (not the towline length: with the default propulsion reading, the tow at 7 kn, the pitch is
# calibrated on the whole tow in straight running, whose resistance includes the line's drag)
LEAF_PATHS = {
    "tow_points.tug_over_L1": _setter(lambda s: s.tow_point_tug, lambda s: s.tug.length),
    "tow_points.barge_over_L2": _setter(lambda s: s.tow_point_barge, lambda s: s.barge.length),
    "autopilot.G1": _setter(lambda s: s.autopilot.G1),
    "autopilot.G2_s": _setter(lambda s: s.autopilot.G2),
    "autopilot.engaged": _setter(lambda s: s.autopilot.engaged, kind="flag"),
}


def validate_parameters(systems: TowingSystem) -> TowingSystem:
    """``towjax.params.validate`` (element-wise on a stacked pytree), as a ``ScenarioError``."""
    from towjax import scenario
    from towjax.params import ParameterError, validate

    try:
        return validate(systems)
    except ParameterError as exc:
        raise scenario.ScenarioError(exc.errors) from None


def summary(config: dict[str, Any]) -> str:
    bridle = config.get("bridle", {})
    tail = ""
    if bridle.get("legs", 0) == 2:
        tail = (f", bridle apex {bridle.get('apex_distance_over_B', 1.0):g} B ahead at "
                f"{bridle.get('tow_angle_deg', 0.0):g} deg")  # fmt: skip
    return (f"tug {config['tug'].get('preset')}, barge {config['barge'].get('preset')}, "
            f"l' = {config['towline'].get('length_over_L2', float('nan')):g}{tail}")  # fmt: skip


def make_entry() -> SystemEntry:
    from towjax import presets as presets_module
    from towjax import scenario
    from towjax.systems.tug_towline_barge import tune

    return SystemEntry(
        name=NAME,
        description="MMG tug, 2-D lumped-mass towline and barge of Fitriadhy & Yasukawa (2011)",
        system_type=TowingSystem,
        default_config=scenario.DEFAULT_SCENARIO,
        check=check,
        build_case=build_case,
        static_paths=("towline.nodes", "towline.model", "bridle.legs"),
        static_defaults={"towline.nodes": presets_module.towline_fields()["nodes"],  # the line preset's
                         "towline.model": "rigid",  # line_model: the chain unless "elastic"
                         "bridle.legs": scenario.DEFAULT_BRIDLE["legs"]},  # fmt: skip
        integer_paths=frozenset({"towline.nodes", "simulation.max_steps", "bridle.legs"}),
        presets=presets,
        tune=TuneSpec(
            objective_terms=tune.objective_terms,
            weights=tune.ObjectiveWeights(),
            prepare=tune.engage_autopilot,
            parameters={"autopilot.G1": (0.05, 30.0), "autopilot.G2": (0.0, 60.0)},
        ),
        stability=stability,
        stability_columns=STABILITY_COLUMNS,
        stability_settings=check_stability_settings,
        summary=summary,
        plots={"run": plot_run},
        conventions={
            "subscripts": "1 tug, 2 towed ship",
            "wave_direction": "calm water: this model has no waves or current",
        },
        parameters=build_parameters,
        leaf_paths=LEAF_PATHS,
        validate_parameters=validate_parameters,
    )
