"""``towjax stability`` through the sweep engine: a stability diagram as an in-memory sweep.

The diagram of Figs. 11 and 12 of Fitriadhy & Yasukawa (2011) is a sweep of the
tug-towline-barge system (``sweep_text``): base ``barge.preset``, axes ``autopilot.engaged``
(off, on or both, in that order), the plane's y ratio and its x ratio (``range``, n values each,
the same ``numpy.linspace`` as ``linear.plane_grid``, x fastest), ``[analysis] kind =
"stability"`` with ``rudder_derivatives``. ``towjax.sweep.execute.run_sweep`` runs it into a
results directory (chunks, parquet parts, resume, Dask), and ``diagram_table`` turns the
directory's cases into the one table ``towjax stability -o`` writes: per grid point and
autopilot setting the ratios l' = towline length / L2, l'_T = tug tow point / L1,
l'_B = barge tow point / L2 [-], the lengths [m], the straight-towing speed [m/s], the eq. (50)
margins [1/s] and the Hurwitz coefficients D0..D4, D_hurwitz [-] of the towed ship.
"""

from __future__ import annotations

import os

import numpy as np
import pandas as pd

# ratio of ``linear.PLANES`` -> scenario path of the sweep axis
RATIO_PATHS: dict[str, str] = {
    "towline_length_over_L2": "towline.length_over_L2",
    "tow_point_barge_over_L2": "tow_points.barge_over_L2",
    "tow_point_tug_over_L1": "tow_points.tug_over_L1",
}
AUTOPILOT_VALUES: dict[str, list[bool]] = {"on": [True], "off": [False], "both": [False, True]}
DEFAULT_CHUNK_SIZE = 10_000  # cases per chunk: 8 chunks for --n 200 with both autopilot settings
# the axes of ``sweep_text`` in order, for naming errors by the option that set them
AXIS_OPTIONS = ("--autopilot", "--y-range", "--x-range")


def plane_ranges(
    plane: str, x_range: tuple[float, float] | None, y_range: tuple[float, float] | None
) -> tuple[tuple[str, tuple[float, float]], tuple[str, tuple[float, float]]]:
    """((x ratio, (min, max)), (y ratio, (min, max))) of ``plane``, the given ranges or its defaults."""
    from towjax.systems.tug_towline_barge.linear import PLANES

    (xname, xr), (yname, yr) = PLANES[plane]["x"], PLANES[plane]["y"]
    return (xname, tuple(x_range or xr)), (yname, tuple(y_range or yr))


def sweep_text(
    barge: str,
    autopilot: str,
    plane: str,
    n: int,
    x_range: tuple[float, float] | None = None,
    y_range: tuple[float, float] | None = None,
    rudder_derivatives: str = "model",
) -> str:
    """The sweep file (TOML) of a diagram: ``autopilot`` "on" | "off" | "both", an ``n`` x ``n``
    grid of ``plane`` (``linear.PLANES``) over ``x_range``, ``y_range`` (ratios; default the
    plane's), the ``stability`` analysis with ``rudder_derivatives`` "model" | "table2"."""
    (xname, (x0, x1)), (yname, (y0, y1)) = plane_ranges(plane, x_range, y_range)
    flags = ", ".join("true" if v else "false" for v in AUTOPILOT_VALUES[autopilot])

    def num(v: float) -> str:
        return repr(float(v))  # round-trips exactly; TOML reads 1e-05 and -0.5 alike

    return (
        f'name = "stability"\n'
        f'description = "towjax stability --barge {barge} --autopilot {autopilot} --plane {plane} --n {n}"\n'
        f'system = "tug_towline_barge"\n\n'
        f'[base]\nbarge.preset = "{barge}"\n\n'
        f'[[axes]]\npath = "autopilot.engaged"\nvalues = [{flags}]\n\n'
        f'[[axes]]\npath = "{RATIO_PATHS[yname]}"\nrange = {{start = {num(y0)}, stop = {num(y1)}, num = {int(n)}}}\n\n'
        f'[[axes]]\npath = "{RATIO_PATHS[xname]}"\nrange = {{start = {num(x0)}, stop = {num(x1)}, num = {int(n)}}}\n\n'
        f'[analysis]\nkind = "stability"\nrudder_derivatives = "{rudder_derivatives}"\n'
    )


def option_errors(errors: list[tuple[str, str]]) -> list[str]:
    """The sweep's (path, message) errors named by the command's options (``axes[2].range.start``
    -> ``--x-range MIN``)."""
    out = []
    for path, msg in errors:
        for k, option in enumerate(AXIS_OPTIONS):
            prefix = f"axes[{k}]"
            if path.startswith(prefix):
                rest = path[len(prefix) :]
                path = option + {".range.start": " MIN", ".range.stop": " MAX"}.get(rest, "")
                break
        else:
            if path == "axes":  # the design as a whole: its size is --n squared
                path, msg = "--n", msg.replace("; split the sweep into several files", "; use a smaller --n")
        out.append(f"{path}: {msg}")
    return out


def diagram_table(
    results_dir: str | os.PathLike[str], barge: str, plane: str, n: int
) -> tuple[pd.DataFrame, dict[bool, np.ndarray]]:
    """The diagram's rows from the engine's results in ``results_dir`` (``pyarrow.dataset`` of
    its case parts, in case order), and per autopilot setting the (n, n) eq. (50) margin
    [1/s], [i_y, i_x] (x fastest, as ``linear.plane_grid``). Ratios are the lengths [m] over
    the hull lengths, as the old command computed them from the batched system."""
    from towjax.sweep.store import read_cases

    cases = read_cases(results_dir)
    L1, L2 = cases["L1_m"].to_numpy(float), cases["L2_m"].to_numpy(float)
    df = pd.DataFrame(
        {
            "barge": barge,
            "autopilot_engaged": cases["autopilot_engaged"].to_numpy(bool),
            "towline_length_over_L2": cases["towline_length_m"].to_numpy(float) / L2,
            "tow_point_tug_over_L1": cases["tow_point_tug_m"].to_numpy(float) / L1,
            "tow_point_barge_over_L2": cases["tow_point_barge_m"].to_numpy(float) / L2,
            "towline_length_m": cases["towline_length_m"].to_numpy(float),
            "tow_point_tug_m": cases["tow_point_tug_m"].to_numpy(float),
            "tow_point_barge_m": cases["tow_point_barge_m"].to_numpy(float),
            "speed_mps": cases["speed_mps"].to_numpy(float),
            "margin_eq50_per_s": cases["margin_eq50_per_s"].to_numpy(float),
            "stable_eq50": cases["stable_eq50"].to_numpy(bool),
            "margin_eq50_steering_per_s": cases["margin_eq50_steering_per_s"].to_numpy(float),
            **{k: cases[k].to_numpy(float) for k in ("D0", "D1", "D2", "D3", "D4", "D_hurwitz")},
            "stable_towed_alone": cases["stable_towed_alone"].to_numpy(bool),
        }
    )
    maps = {}
    for engaged in dict.fromkeys(df["autopilot_engaged"].tolist()):
        rows = df["autopilot_engaged"].to_numpy() == engaged
        maps[bool(engaged)] = df["margin_eq50_per_s"].to_numpy()[rows].reshape(n, n)
    return df, maps
