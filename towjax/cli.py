"""Command line: ``towjax simulate`` runs one scenario, ``towjax presets`` lists the ships.

This module only parses arguments, prints, writes files and chooses exit codes; the physics,
the scenario checks and the metrics live in ``towjax.scenario`` and ``towjax.analysis``.

Exit codes: 0 success; 1 a file could not be written; 2 invalid scenario or usage (nothing is
written); 3 the integration did not end "ok" (outputs are still written, with a warning).
"""

from __future__ import annotations

import argparse
import io
import json
import math
import os
import sys
import tempfile
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

EXIT_OK = 0
EXIT_IO = 1
EXIT_USAGE = 2
EXIT_NOT_OK = 3

# parquet column -> (channel, factor from SI/radians, unit); the column name ends with its unit
COLUMNS: dict[str, tuple[str, float, str]] = {
    "X1_m": ("X1", 1.0, "m"),
    "Y1_m": ("Y1", 1.0, "m"),
    "psi1_deg": ("psi1", 180.0 / math.pi, "deg"),
    "u1_mps": ("u1", 1.0, "m/s"),
    "v1_mps": ("v1", 1.0, "m/s"),
    "r1_degps": ("r1", 180.0 / math.pi, "deg/s"),
    "delta1_deg": ("delta1", 180.0 / math.pi, "deg"),
    "X2_m": ("X2", 1.0, "m"),
    "Y2_m": ("Y2", 1.0, "m"),
    "psi2_deg": ("psi2", 180.0 / math.pi, "deg"),
    "u2_mps": ("u2", 1.0, "m/s"),
    "v2_mps": ("v2", 1.0, "m/s"),
    "r2_degps": ("r2", 180.0 / math.pi, "deg/s"),
    "tension_tug_kN": ("tension_tug", 1e-3, "kN"),
    "tension_barge_kN": ("tension_barge", 1e-3, "kN"),
}

# display key -> (unit, label) in table order; see ``display_metrics``
DISPLAY_METRICS: dict[str, tuple[str, str]] = {
    "u1_mean_mps": ("m/s", "tug surge speed, mean"),
    "psi1_amplitude_deg": ("deg", "tug heading amplitude"),
    "psi2_amplitude_deg": ("deg", "towed-ship heading amplitude"),
    "delta1_amplitude_deg": ("deg", "tug rudder amplitude"),
    "Y1_amplitude_m": ("m", "tug lateral excursion amplitude"),
    "Y1_over_L1": ("-", "tug lateral amplitude / L1"),
    "Y2_amplitude_m": ("m", "towed-ship lateral excursion amplitude"),
    "Y2_over_L2": ("-", "towed-ship lateral amplitude / L2"),
    "psi2_period_s": ("s", "towed-ship heading period"),
    "tension_tug_peak_kN": ("kN", "tension at tug, peak"),
    "tension_tug_mean_kN": ("kN", "tension at tug, mean"),
    "tension_barge_peak_kN": ("kN", "tension at towed ship, peak"),
    "tension_barge_mean_kN": ("kN", "tension at towed ship, mean"),
}

CONVENTIONS: dict[str, Any] = {
    "units": "SI, except angles in degrees, angular rates in deg/s and tensions in kN in this file; "
    "every column name ends with its unit",
    "axes": "earth X north, Y east; ship x forward, y starboard; psi from X clockwise; beta=-atan(v/u)",
    "subscripts": "1 tug, 2 towed ship",
}


def display_metrics(metrics: Mapping[str, Any], tug_length: float, barge_length: float) -> dict[str, float]:
    """Metrics of ``towing_metrics`` (SI, radians) in display units, keyed as ``DISPLAY_METRICS``.

    Angles [rad] -> [deg], tensions [N] -> [kN]; the lateral amplitudes Y1, Y2 [m] also divided
    by the tug length ``tug_length`` [m] and the towed-ship length ``barge_length`` [m].
    Values stay floats (NaN where the metric is undefined, e.g. no full psi2 period).
    """
    m = {k: float(v) for k, v in metrics.items()}
    deg = 180.0 / math.pi
    return {
        "u1_mean_mps": m["u1_mean"],
        "psi1_amplitude_deg": m["psi1_amplitude"] * deg,
        "psi2_amplitude_deg": m["psi2_amplitude"] * deg,
        "delta1_amplitude_deg": m["delta1_amplitude"] * deg,
        "Y1_amplitude_m": m["Y1_amplitude"],
        "Y1_over_L1": m["Y1_amplitude"] / float(tug_length),
        "Y2_amplitude_m": m["Y2_amplitude"],
        "Y2_over_L2": m["Y2_amplitude"] / float(barge_length),
        "psi2_period_s": m["psi2_period"],
        "tension_tug_peak_kN": m["tension_tug_peak"] * 1e-3,
        "tension_tug_mean_kN": m["tension_tug_mean"] * 1e-3,
        "tension_barge_peak_kN": m["tension_barge_peak"] * 1e-3,
        "tension_barge_mean_kN": m["tension_barge_mean"] * 1e-3,
    }


def _json_safe(x: Any) -> Any:
    """NaN and infinities -> None (strict JSON has no NaN), recursively."""
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, dict):
        return {k: _json_safe(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_json_safe(v) for v in x]
    return x


def format_table(display: Mapping[str, float], extra: Mapping[str, Any]) -> str:
    """The metrics as an aligned text table, then ``extra`` (status, solver steps)."""
    rows = [("metric", "value", "unit", "")]
    for key, (unit, label) in DISPLAY_METRICS.items():
        value = display[key]
        rows.append((key, "n/a" if not math.isfinite(value) else f"{value:.4g}", unit, label))
    for key, value in extra.items():
        rows.append((key, str(value), "", ""))
    w = [max(len(r[i]) for r in rows) for i in range(3)]
    return "\n".join(f"{a:<{w[0]}}  {b:>{w[1]}}  {c:<{w[2]}}  {d}".rstrip() for a, b, c, d in rows)


def _write_atomic(path: Path, write: Callable[[str], None]) -> None:
    """Call ``write(tmp)`` on a temporary file beside ``path``, then rename it onto ``path``.

    The parent directory is created if needed; on any failure the temporary file is removed
    and a previous ``path`` is left as it was.
    """
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    try:
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; give the file the usual mode
        write(tmp)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _write_bytes(data: bytes) -> Callable[[str], None]:
    def write(tmp: str) -> None:
        with open(tmp, "wb") as fh:
            fh.write(data)

    return write


def trajectory_table(ts: Any, channels: Mapping[str, Any], metadata: Mapping[str, Any]) -> Any:
    """A pyarrow Table of the run, columns ``t_s`` and ``COLUMNS``, ``metadata`` as JSON under
    the schema key ``b"towjax"``."""
    import numpy as np
    import pandas as pd
    import pyarrow as pa

    data = {"t_s": np.asarray(ts, dtype=float)}
    for col, (name, factor, _) in COLUMNS.items():
        data[col] = np.asarray(channels[name], dtype=float) * factor
    table = pa.Table.from_pandas(pd.DataFrame(data), preserve_index=False)
    meta = dict(table.schema.metadata or {})
    meta[b"towjax"] = json.dumps(_json_safe(dict(metadata)), default=str).encode()
    return table.replace_schema_metadata(meta)


def build_parser() -> argparse.ArgumentParser:
    from towjax import __version__

    parser = argparse.ArgumentParser(
        prog="towjax",
        description="Simulate a tug towing a barge through a lumped-mass towline (Fitriadhy & Yasukawa 2011), in JAX.",
        epilog="Run 'towjax simulate --help' for the scenario format and outputs.",
    )
    parser.add_argument("--version", action="version", version=f"towjax {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")

    sim = sub.add_parser(
        "simulate",
        help="run one scenario; write its time series (parquet) and metrics",
        description="Run one towing scenario and write its time series to parquet. The scenario is the "
        "default case of Fitriadhy & Yasukawa (2011), section 5 (tug SL_0_66, barge 2B, l' = 2.0, "
        "autopilot on, 650 s), merged with SCENARIO.toml if given, then with each --set. Sections: tug, "
        "barge, propeller, rudder, towline, tow_points, autopilot, water, initial, simulation, metrics "
        "(see towjax.scenario). Everything is validated before the run; an invalid scenario writes nothing.",
        epilog="Exit codes: 0 ok; 1 a file could not be written; 2 invalid scenario or arguments (nothing "
        "written); 3 the integration did not finish ok (outputs written, warning on stderr). "
        "Example: towjax simulate --set towline.length_over_L2=3 --set barge.preset=2Bs -o run.parquet "
        "--plot run.png",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    sim.add_argument("scenario", nargs="?", metavar="SCENARIO.toml", help="scenario file (default: the default case)")
    sim.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="PATH=VALUE",
        help="override one key, e.g. --set towline.nodes=20 --set barge.preset=2Bs (VALUE read as TOML, "
        "else as a string; repeatable; applied after the file)",
    )
    sim.add_argument(
        "-o",
        "--output",
        required=True,
        metavar="RUN.parquet",
        help="time series, one row per saved time: t_s, X1_m, Y1_m, psi1_deg, ..., tension_barge_kN; "
        "scenario, metrics and conventions as JSON in the schema metadata key 'towjax'",
    )
    sim.add_argument("--plot", metavar="RUN.png", help="also save trajectories and time histories as PNG")
    sim.add_argument("--json", action="store_true", help="print the metrics as one JSON object instead of a table")
    sim.set_defaults(func=cmd_simulate)

    pre = sub.add_parser(
        "presets", help="list the tug and barge presets", description="List the ship presets (Table 1 of the paper)."
    )
    pre.set_defaults(func=cmd_presets)
    return parser


def cmd_presets(args: argparse.Namespace) -> int:
    from towjax import presets

    for kind, names in (("tug", presets.tug_names()), ("barge", presets.barge_names())):
        print(f"{kind} presets (--set {kind}.preset=NAME):")
        for name in names:
            f = presets.hull_fields(kind, name)
            print(f"  {name:<8}  L = {f['length']:g} m, B = {f['breadth']:g} m, d = {f['draft']:g} m")
    return EXIT_OK


def _error(msg: str) -> None:
    print(f"towjax: error: {msg}", file=sys.stderr)


def cmd_simulate(args: argparse.Namespace) -> int:
    from towjax import scenario

    output = Path(args.output)
    plot = Path(args.plot) if args.plot else None
    for p in (output, plot):
        if p is not None and p.is_dir():
            _error(f"output path {str(p)!r} is a directory")
            return EXIT_USAGE
    config: dict[str, Any] | None = None
    try:
        if args.scenario is not None:
            try:
                text = Path(args.scenario).read_text(encoding="utf-8")
            except OSError as exc:
                _error(f"cannot read scenario file {args.scenario!r}: {exc.strerror or exc}")
                return EXIT_USAGE
            config = scenario.load_toml(text)
        case = scenario.build_case(config, overrides=args.set)
    except scenario.ScenarioError as exc:
        source = f" ({args.scenario})" if args.scenario else ""
        _error(f"{exc}{source}")
        return EXIT_USAGE
    import numpy as np

    from towjax import __version__
    from towjax.analysis.metrics import METRIC_UNITS
    from towjax.analysis.run import simulate_and_measure
    from towjax.analysis.simulate import STATUS_NAMES

    traj, metrics = simulate_and_measure(case.system, case.initial_state, case.window_start, case.options)
    ts = np.asarray(traj.ts)
    channels = {k: np.asarray(v) for k, v in traj.channels.items()}
    status = STATUS_NAMES.get(int(traj.status), f"unknown ({int(traj.status)})")
    display = display_metrics(metrics, float(case.system.tug.length), float(case.system.barge.length))
    solver = {
        "num_steps": int(traj.num_steps),
        "num_accepted_steps": int(traj.num_accepted_steps),
        "num_rejected_steps": int(traj.num_rejected_steps),
    }
    metadata = {
        "towjax_version": __version__,
        "scenario": case.config,
        "status": status,
        "solver_stats": solver,
        "metrics": display,
        "metrics_si": {k: float(v) for k, v in metrics.items()},
        "metric_units_si": METRIC_UNITS,
        "columns": {"t_s": "s", **{c: u for c, (_, _, u) in COLUMNS.items()}},
        "conventions": CONVENTIONS,
    }

    # Everything is rendered in memory first, so that nothing is written if any step fails.
    table = trajectory_table(ts, channels, metadata)
    png: bytes | None = None
    if plot is not None:
        import matplotlib.pyplot as plt

        from towjax.plots import figure_run

        cfg = case.config
        title = (
            f"tug {cfg['tug']['preset']}, towed ship {cfg['barge']['preset']}, "
            f"l' = {cfg['towline']['length_over_L2']:g}, status {status}"
        )
        fig = figure_run(ts, channels, title=title)
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=120)
        plt.close(fig)
        png = buf.getvalue()

    import pyarrow.parquet as pq

    try:
        _write_atomic(output, lambda tmp: pq.write_table(table, tmp))
        if plot is not None and png is not None:
            _write_atomic(plot, _write_bytes(png))
    except OSError as exc:
        _error(f"cannot write output: {exc}")
        return EXIT_IO

    if args.json:
        print(json.dumps(_json_safe({**display, "status": status, **solver})))
    else:
        print(format_table(display, {"status": status, **solver}))
    if status != "ok":
        print(
            f"towjax: warning: integration status {status!r} (not 'ok'); outputs written but the run is "
            "incomplete or invalid",
            file=sys.stderr,
        )
        return EXIT_NOT_OK
    return EXIT_OK


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``towjax`` command; returns the exit code."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help, --version and usage errors
        return exc.code if isinstance(exc.code, int) else EXIT_USAGE
    if args.command is None:
        parser.print_help(sys.stderr)
        return EXIT_USAGE
    return int(args.func(args))


if __name__ == "__main__":
    sys.exit(main())
