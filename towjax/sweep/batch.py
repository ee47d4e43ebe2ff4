"""The parameter pytrees of a chunk of cases, stacked, with as few builds as the system allows.

The sweep's analyses that need only parameters (``stability``, ``tune``) build a chunk's
pytrees here: cases that differ only at a system's ``Configuration.leaf_paths`` share one build,
whose leaves are then written for the whole batch (issue 15's batch build), and the batch is
checked element-wise by ``Configuration.validate_parameters``; otherwise every case is built on
its own, so the errors name each invalid case.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import jax
import numpy as np

from towjax.core.registry import Configuration


def parameters_batch(
    configuration: Configuration, configs: Sequence[dict[str, Any]], seeds: Sequence[int] | None = None
) -> tuple[Any, list[str]]:
    """The parameter pytrees of ``configs`` stacked along a leading case axis (numpy leaves),
    and per case "" or its errors ("path: message; ..."). ``seeds``: the cases' seeds, for a
    system without ``parameters`` (its pytree is then ``build_case(config, seed).system``).

    Cases that differ only at ``leaf_paths`` (and whose values there are numbers or booleans)
    share one ``build_parameters`` of the first of them; the leaves of those paths are then set
    for the whole batch by their setters and the batch is checked by ``validate_parameters``
    (element-wise). Where the batch check fails, or without ``leaf_paths`` and
    ``validate_parameters``, every case is built on its own, so the errors name each invalid
    case, whose place in the batch then holds a copy of the last valid case. Returns (systems,
    errors); ``systems`` is None when no case is valid.
    """
    configs = list(configs)
    fast = (
        _batch_by_templates(configuration, configs)
        if configuration.leaf_paths and configuration.validate_parameters
        else None
    )
    if fast is not None:
        return fast, [""] * len(configs)
    built: list[Any] = []
    errors: list[str] = []
    for cfg, seed in zip(configs, seeds if seeds is not None else [0] * len(configs), strict=True):
        try:
            built.append(configuration.build_parameters(cfg, seed))
            errors.append("")
        except ValueError as exc:
            built.append(None)
            errs = getattr(exc, "errors", None) or [("case", str(exc))]
            errors.append("; ".join(f"{p}: {m}" for p, m in errs))
    if all(b is None for b in built):
        return None, errors
    fill = next(b for b in reversed(built) if b is not None)
    built = [fill if b is None else b for b in built]
    return jax.tree.map(lambda *x: np.stack([np.asarray(v) for v in x]), *built), errors


def _batch_by_templates(configuration: Configuration, configs: list[dict[str, Any]]) -> Any:
    """``parameters_batch``'s shared builds, or None to build case by case."""
    by_section: dict[str, set[str]] = {}
    for path in configuration.leaf_paths:
        section, key = path.split(".", 1)
        by_section.setdefault(section, set()).add(key)

    def rest(cfg: dict[str, Any]) -> dict[str, Any]:
        return {
            s: {k: v for k, v in t.items() if k not in by_section[s]} if s in by_section and isinstance(t, dict)
            else t
            for s, t in cfg.items()
        }  # fmt: skip

    templates: list[dict[str, Any]] = []
    index = np.empty(len(configs), dtype=np.int64)
    for i, cfg in enumerate(configs):
        r = rest(cfg)
        for j, t in enumerate(templates):
            if r == t:
                index[i] = j
                break
        else:
            templates.append(r)
            index[i] = len(templates) - 1
    first = {j: configs[int(np.argmax(index == j))] for j in range(len(templates))}
    try:
        built = [configuration.build_parameters(first[j]) for j in range(len(templates))]
    except ValueError:
        return None
    stacked = jax.tree.map(lambda *x: np.stack([np.asarray(v) for v in x]), *built)
    systems = jax.tree.map(lambda x: np.take(x, index, axis=0), stacked)
    for path, setter in configuration.leaf_paths.items():
        section, key = path.split(".", 1)
        values = [c[section].get(key) if isinstance(c.get(section), dict) else None for c in configs]
        if all(v is None for v in values):
            continue  # the templates' own value (the configuration leaves the path out)
        if any(v is None or isinstance(v, str) for v in values):
            return None  # a mix of given and left-out values, or text: build case by case
        systems = setter(systems, np.asarray(values))
    try:
        configuration.validate_parameters(systems)
    except ValueError:
        return None
    return jax.tree.map(np.asarray, systems)
