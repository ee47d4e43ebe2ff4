"""``towjax stability`` through the sweep engine: a stability diagram as an in-memory sweep.

A system with a diagram (``SystemEntry.stability.diagram``, a ``towjax.core.registry.
StabilityDiagram``; e.g. Figs. 11 and 12 of Fitriadhy & Yasukawa (2011) for the
tug-towline-barge system) is swept by ``sweep_text``: base the diagram's base options, axes the
variant path (its values in order), the plane's y path and its x path (``range``, n values each,
``numpy.linspace``, x fastest), ``[analysis] kind = "stability"`` with the diagram's analysis
settings. ``towjax.sweep.execute.run_sweep`` runs it into a results directory (chunks, parquet
parts, resume, Dask), and ``diagram_table`` turns the directory's cases into the one table
``towjax stability -o`` writes (the system's ``StabilityDiagram.table``) and the (n, n) margin map
of each variant.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from typing import Any

import numpy as np
import pandas as pd

from towjax.core.registry import DiagramAxis, StabilityDiagram

DEFAULT_CHUNK_SIZE = 10_000  # cases per chunk: 8 chunks for --n 200 with two variants


def plane_ranges(
    diagram: StabilityDiagram,
    plane: str,
    x_range: tuple[float, float] | None,
    y_range: tuple[float, float] | None,
) -> tuple[tuple[DiagramAxis, tuple[float, float]], tuple[DiagramAxis, tuple[float, float]]]:
    """((x axis, (min, max)), (y axis, (min, max))) of ``plane``, the given ranges or its defaults."""
    xaxis, yaxis = diagram.planes[plane]
    return (xaxis, tuple(x_range or xaxis.default_range)), (yaxis, tuple(y_range or yaxis.default_range))


def option_value(text: str) -> Any:
    """The value of an option's text in the configuration: read as a TOML value (``1.0`` a
    number, ``true`` a boolean), else the text itself (``2B``), as ``--set`` reads it."""
    import tomllib

    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def _toml(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    return repr(float(v))  # round-trips exactly; TOML reads 1e-05 and -0.5 alike


def sweep_text(
    system: str,
    diagram: StabilityDiagram,
    choices: Mapping[str, str],
    variant: str,
    plane: str,
    n: int,
    x_range: tuple[float, float] | None = None,
    y_range: tuple[float, float] | None = None,
    description: str | None = None,
) -> str:
    """The sweep file (TOML) of a diagram of system ``system``: ``choices`` the values of the
    diagram's options by name (missing ones take their defaults), ``variant`` a key of
    ``diagram.variants``, an ``n`` x ``n`` grid of ``plane`` over ``x_range``, ``y_range`` (in the
    axes' units; default the plane's). ``description``: the sweep's description (the command
    that asked for it; default the options as ``name = value``). The axes are, in order, the
    variant, y and x (``axes[0]``, ``axes[1]``, ``axes[2]`` in the sweep's errors)."""
    (xaxis, (x0, x1)), (yaxis, (y0, y1)) = plane_ranges(diagram, plane, x_range, y_range)
    values = {o.name: option_value(choices.get(o.name, o.default)) for o in diagram.options}
    base = [o for o in diagram.options if o.kind == "base"]
    settings = [o for o in diagram.options if o.kind == "setting"]
    if description is None:
        described = [f"{o.name} = {choices.get(o.name, o.default)}" for o in base]
        described += [f"{diagram.variant_name} = {variant}", f"plane = {plane}", f"n = {n}"]
        description = f"stability diagram of {system}: " + ", ".join(described)
    mapped = ", ".join(_toml(v) for v in diagram.variants[variant])
    return (
        f'name = "stability"\n'
        f"description = {_toml(description)}\n"
        f"system = {_toml(system)}\n\n"
        "[base]\n" + "".join(f"{o.path} = {_toml(values[o.name])}\n" for o in base) + "\n"
        f'[[axes]]\npath = "{diagram.variant_path}"\nvalues = [{mapped}]\n\n'
        f'[[axes]]\npath = "{yaxis.path}"\nrange = {{start = {_toml(y0)}, stop = {_toml(y1)}, num = {int(n)}}}\n\n'
        f'[[axes]]\npath = "{xaxis.path}"\nrange = {{start = {_toml(x0)}, stop = {_toml(x1)}, num = {int(n)}}}\n\n'
        '[analysis]\nkind = "stability"\n' + "".join(f"{o.path} = {_toml(values[o.name])}\n" for o in settings)
    )


def diagram_table(
    results_dir: str | os.PathLike[str], diagram: StabilityDiagram, choices: Mapping[str, str], n: int
) -> tuple[pd.DataFrame, dict[Any, np.ndarray]]:
    """The diagram's rows from the engine's results in ``results_dir`` (``pyarrow.dataset`` of
    its case parts, in case order; ``diagram.table``), and per variant value the (n, n) margin
    (``diagram.margin_column``), [i_y, i_x] (x fastest)."""
    from towjax.sweep.store import read_cases

    values = {o.name: choices.get(o.name, o.default) for o in diagram.options}
    df = diagram.table(read_cases(results_dir), values)
    maps = {}
    for value in dict.fromkeys(df[diagram.variant_column].tolist()):
        rows = df[diagram.variant_column].to_numpy() == value
        key = bool(value) if isinstance(value, (bool, np.bool_)) else value
        maps[key] = df[diagram.margin_column].to_numpy()[rows].reshape(n, n)
    return df, maps
