"""Command line (Typer): ``towjax simulate`` runs one scenario, ``sweep`` a sweep file, ``tune``,
``plot``, ``verify``, ``presets`` and ``stability``; ``main`` is the entry point.

This module only parses arguments, prints, writes files and chooses exit codes; the physics,
the case building lives in ``towjax.api``, each system's checks in its folder, the metrics in
``towjax.analysis``.

Exit codes: 0 success; 1 a file could not be written; 2 invalid scenario or usage (nothing is
written); 3 the integration did not end "ok" or "out_of_range" (outputs are still written, with a
warning; an ``out_of_range`` run, finite but beyond the system's working range, warns only), or
``verify`` found chunks missing or damaged; 130 interrupted (Ctrl-C; a sweep resumes).
"""

from __future__ import annotations

import io
import json
import math
import sys
from collections.abc import Mapping
from pathlib import Path
from types import SimpleNamespace
from typing import Annotated, Any

import typer

from towjax.io import atomic_write, output_problem, write_bytes
from towjax.io import json_safe as _json_safe

# Only the standard library, typer and towjax.io at import: ``towjax --help`` starts without JAX,
# pandas or matplotlib; each command imports what it needs.

EXIT_OK = 0
EXIT_IO = 1
EXIT_USAGE = 2
EXIT_NOT_OK = 3
EXIT_INTERRUPTED = 130  # Ctrl-C (128 + SIGINT), as shells report it


def _columns(system_type: type | None = None) -> dict[str, tuple[str, float, str]]:
    """parquet column -> (channel, factor from SI/radians, unit) of ``system_type``'s channel
    table (default: the default system's); the column name ends with its unit. One table for
    the simulate files and the sweep time series (towjax.sweep.analyses)."""
    if system_type is None:
        from towjax.core import registry

        system_type = registry.get(registry.DEFAULT_SYSTEM).system_type
    return {c.column: (ch, c.factor, c.display_unit) for ch, c in system_type.channels.items()}


CONVENTIONS: dict[str, Any] = {
    "units": "SI, except angles in degrees, angular rates in deg/s and tensions in kN in this file; "
    "every column name ends with its unit",
    "axes": "earth X north, Y east; ship x forward, y starboard; psi from X clockwise; beta=-atan(v/u)",
}


def metric_rows(system: Any, metrics: Mapping[str, Any]) -> tuple[dict[str, float], dict[str, tuple[str, str]]]:
    """(display values, column -> (unit, description)) of one run's ``metrics`` (SI), by the
    system's ``metric_table`` and ``metric_columns``; values stay floats (NaN where undefined)."""
    import numpy as np

    table = system.metric_table({k: np.asarray(v) for k, v in metrics.items()})
    cols = type(system).metric_columns
    return {k: float(np.asarray(v)) for k, v in table.items()}, {k: (c.unit, c.description) for k, c in cols.items()}


def format_table(
    display: Mapping[str, float], extra: Mapping[str, Any], labels: Mapping[str, tuple[str, str]] | None = None
) -> str:
    """The metrics as an aligned text table (``labels``: column -> (unit, description), default
    the default system's), then ``extra`` (status, solver steps)."""
    if labels is None:
        from towjax.core import registry

        cols = registry.get(registry.DEFAULT_SYSTEM).system_type.metric_columns
        labels = {k: (c.unit, c.description) for k, c in cols.items()}
    rows = [("metric", "value", "unit", "")]
    for key, (unit, label) in labels.items():
        value = display[key]
        rows.append((key, "n/a" if not math.isfinite(value) else f"{value:.4g}", unit, label))
    for key, value in extra.items():
        rows.append((key, str(value), "", ""))
    w = [max(len(r[i]) for r in rows) for i in range(3)]
    return "\n".join(f"{a:<{w[0]}}  {b:>{w[1]}}  {c:<{w[2]}}  {d}".rstrip() for a, b, c, d in rows)


def trajectory_table(
    ts: Any, channels: Mapping[str, Any], metadata: Mapping[str, Any], system_type: type | None = None
) -> Any:
    """A pyarrow Table of the run, columns ``t_s`` and the system's channel columns (``COLUMNS``
    for the default system), ``metadata`` as JSON under the schema key ``b"towjax"``."""
    import numpy as np
    import pandas as pd
    import pyarrow as pa

    data = {"t_s": np.asarray(ts, dtype=float)}
    for col, (name, factor, _) in _columns(system_type).items():
        data[col] = np.asarray(channels[name], dtype=float) * factor
    table = pa.Table.from_pandas(pd.DataFrame(data), preserve_index=False)
    meta = dict(table.schema.metadata or {})
    meta[b"towjax"] = json.dumps(_json_safe(dict(metadata)), default=str).encode()
    return table.replace_schema_metadata(meta)


# ---------------------------------------------------------------------------------------------
# the command line (Typer): options and help here, the work in the cmd_* functions below
# ---------------------------------------------------------------------------------------------

app = typer.Typer(
    name="towjax",
    add_completion=False,
    no_args_is_help=True,
    rich_markup_mode=None,  # plain help text: square brackets such as "[run] chunk_size" are text
    pretty_exceptions_enable=False,
    context_settings={"help_option_names": ["-h", "--help"]},
)


def _show_version(value: bool) -> None:
    if value:
        from towjax import __version__

        print(f"towjax {__version__}")
        raise typer.Exit(EXIT_OK)


@app.callback(epilog="Run 'towjax simulate --help' for the scenario format and outputs.")
def _towjax(
    version: Annotated[
        bool, typer.Option("--version", callback=_show_version, is_eager=True, help="show the version and exit")
    ] = False,
) -> None:
    """Simulate towing systems in JAX: any registered system (towjax presets lists them); the default is a tug
    towing a barge through a lumped-mass towline (Fitriadhy & Yasukawa 2011)."""


# The engine's options, one definition for every command that runs the sweep engine (sweep, tune,
# stability). "The run's directory" is -o RESULTS_DIR of towjax sweep, -o OUT_DIR of towjax tune
# (per_case mode) and --results-dir of towjax stability.
ResumeOption = Annotated[
    bool,
    typer.Option(
        "--resume",
        help="require the run's directory to hold an unfinished run of these inputs and finish it (rerunning "
        "without --resume also resumes)",
    ),
]
ChunkSizeOption = Annotated[
    int | None,
    typer.Option(
        metavar="N",
        show_default=False,
        help="cases per jit(vmap) call (default: the file's [run] chunk_size; towjax stability: 10000 grid points)",
    ),
]
SchedulerOption = Annotated[
    str | None,
    typer.Option(
        metavar="tcp://HOST:PORT", show_default=False, help="run the chunks on this Dask cluster (not with --workers)"
    ),
]
WorkersOption = Annotated[
    int | None,
    typer.Option(
        metavar="N",
        show_default=False,
        help="run the chunks on a local Dask cluster of N processes (not with --scheduler)",
    ),
]
QuietOption = Annotated[bool, typer.Option("--quiet", help="no progress bar")]



def _start_jax() -> None:
    """Before a command computes anything: the persistent compilation cache
    (``towjax.use_compilation_cache``; ``TOWJAX_COMPILATION_CACHE=off`` turns it off), one CPU
    device per core (``towjax.devices.use_cpu_devices``) and JAX's float64 mode (``towjax.enable_x64``), which
    towjax needs and no longer sets at import."""
    from towjax import enable_x64, use_compilation_cache
    from towjax.devices import use_cpu_devices

    use_compilation_cache()
    use_cpu_devices()
    enable_x64()


def _done(code: int) -> None:
    raise typer.Exit(int(code))


@app.command(
    "simulate",
    short_help="run one scenario; write its time series (parquet) and metrics",
    epilog="Exit codes: 0 ok (or out_of_range, warned); 1 a file could not be written; 2 invalid scenario or "
    "arguments (nothing written); 3 the integration did not finish ok (outputs written, warning on stderr). "
    "Example: towjax simulate --set towline.length_over_L2=3 --set barge.preset=2Bs -o run.parquet --plot run.png",
)
def simulate(
    output: Annotated[
        str,
        typer.Option(
            "-o",
            "--output",
            metavar="RUN.parquet",
            help="time series, one row per saved time: t_s and the system's channels (the default system's X1_m, "
            "Y1_m, psi1_deg, ..., tension_barge_kN); scenario, metrics and conventions as JSON in the schema "
            "metadata key 'towjax'",
        ),
    ],
    scenario: Annotated[
        str | None,
        typer.Argument(metavar="SCENARIO.toml", help="scenario file (default: the default case)", show_default=False),
    ] = None,
    set_: Annotated[
        list[str] | None,
        typer.Option(
            "--set",
            metavar="PATH=VALUE",
            show_default=False,
            help="override one key, e.g. --set towline.nodes=20 --set barge.preset=2Bs (VALUE read as TOML, "
            "else as a string; repeatable; applied after the file)",
        ),
    ] = None,
    plot: Annotated[
        str | None,
        typer.Option(metavar="RUN.png", show_default=False, help="also save trajectories and time histories as PNG"),
    ] = None,
    json_: Annotated[
        bool, typer.Option("--json", help="print the metrics as one JSON object instead of a table")
    ] = False,
    seed: Annotated[
        int, typer.Option("--seed", help="the case's seed (its PRNG key), for systems with random inputs")
    ] = 0,
    work_limit: Annotated[
        float,
        typer.Option(
            "--work-limit",
            metavar="ELEMENT_STEPS",
            help="refuse a run whose state elements times its step bound (max_steps, or t_end_s / dt0_s for a "
            "fixed step) exceed this; 1e9 is at most about 10 minutes of one core",
        ),
    ] = 1e9,
) -> None:
    """Run one scenario; write its time series (parquet) and metrics.

    Run one scenario and write its time series to parquet. By default the scenario is the default
    system's default case, that of Fitriadhy & Yasukawa (2011), section 5 (tug SL_0_66, barge 2B,
    l' = 2.0, autopilot on, 650 s), merged with SCENARIO.toml if given, then with each --set.
    Sections: tug, barge, propeller, rudder, towline, tow_points, autopilot, water, initial,
    simulation, metrics (see towjax.systems.tug_towline_barge.scenario). A scenario file with a
    top-level system = "NAME" runs that registered system instead, from its own defaults; the
    columns, metrics and plot are then its own.
    Everything is validated before the run; an invalid scenario writes nothing.
    """
    _start_jax()
    args = SimpleNamespace(scenario=scenario, set=list(set_ or []), output=output, plot=plot, json=json_, seed=seed,
                           work_limit=work_limit)  # fmt: skip
    _done(cmd_simulate(args))


@app.command(
    "sweep",
    short_help="run a sweep file's cases in batches; write a parquet results directory (resumable)",
    epilog="Exit codes: 0 every case ok (or out_of_range: finite but beyond the system's working range, warned); "
    "1 a file could not be written or the Dask cluster could not be started or reached; 2 invalid sweep file or "
    "arguments, RESULTS_DIR belongs to another sweep, or run.precision = \"float32\" was refused by its agreement "
    "check against float64 (nothing written); "
    "3 the run finished but some cases did not end ok (see the status column). On a Slurm or PBS cluster start "
    "Dask workers with dask-jobqueue (spawn, one thread each) and pass --scheduler tcp://HOST:PORT; see "
    "towjax.sweep.execute. Example: towjax sweep sweeps/table5.toml -o results/table5",
)
def sweep(
    output: Annotated[str, typer.Option("-o", "--output", metavar="RESULTS_DIR", help="results directory (created)")],
    sweep: Annotated[
        str | None,
        typer.Argument(
            metavar="SWEEP.toml",
            show_default=False,
            help="the sweep file (default: the embedded Table 5 sweep, a copy of sweeps/table5.toml)",
        ),
    ] = None,
    resume: ResumeOption = False,
    chunk_size: ChunkSizeOption = None,
    scheduler: SchedulerOption = None,
    workers: WorkersOption = None,
    quiet: QuietOption = False,
    json_: Annotated[bool, typer.Option("--json", help="print the run summary as one JSON object")] = False,
) -> None:
    """Run a sweep file's cases in batches; write a parquet results directory (resumable).

    Run every case of SWEEP.toml (a base scenario plus axes: lists, ranges, log ranges, zipped
    groups, Sobol or Latin hypercube designs; see towjax.sweep.spec and sweeps/*.toml) as batched,
    jitted, vmapped chunks, and write RESULTS_DIR: cases/part-*.parquet (one row per case: inputs,
    metrics and status, units in the column names), timeseries/part-*.parquet if the file asks for
    them, and the sweep file, package version and conventions in the parquet metadata. The file is
    validated in full first; an invalid file writes nothing. Each chunk is written atomically, so a
    killed run leaves only complete files, and rerunning the same command resumes it.
    """
    if scheduler is not None and workers is not None:
        _error("--workers: not allowed with --scheduler")
        _done(EXIT_USAGE)
    _start_jax()
    args = SimpleNamespace(sweep=sweep, output=output, resume=resume, chunk_size=chunk_size, scheduler=scheduler,
                           workers=workers, quiet=quiet, json=json_)  # fmt: skip
    _done(cmd_sweep(args))


@app.command(
    "tune",
    short_help="tune a system's parameters (the tug's autopilot gains G1, G2) by gradient descent through the "
    "simulation",
    epilog="Exit codes: 0 every case ok; 1 a file could not be written or the Dask cluster could not be started; "
    "2 invalid file or arguments, or OUT_DIR belongs to another run (nothing written); 3 some case failed "
    "(reported in status). Example: towjax tune sweeps/tune_gain_study.toml -o results/tune_gain_study",
)
def tune(
    spec: Annotated[str, typer.Argument(metavar="SPEC.toml", help='sweep file with [analysis] kind = "tune"')],
    output: Annotated[str, typer.Option("-o", "--output", metavar="OUT_DIR", help="results directory (created)")],
    resume: ResumeOption = False,
    chunk_size: ChunkSizeOption = None,
    scheduler: SchedulerOption = None,
    workers: WorkersOption = None,
    quiet: QuietOption = False,
) -> None:
    """Tune a system's parameters by gradient descent through the simulation.

    Tune the parameters of the system of SPEC.toml (its registry entry's TuneSpec: by default its
    tuned leaves, for the tug-towline-barge system the autopilot gains G1, G2) for the cases of
    SPEC.toml, a sweep file with [analysis] kind = "tune" (settings: mode = "per_case" | "robust",
    learning_rate, max_iterations, patience, rtol, checkpoints, bounds or parameters, and the
    objective's own keys, for the tug weights and references; see towjax.sweep.analysis_tune).
    Each case starts from its own values of the tuned leaves. mode = "per_case" runs through the
    sweep engine like towjax sweep (chunks, one parquet part per chunk, resume, Dask): OUT_DIR is
    then a sweep results directory (manifest.json, cases/part-*.parquet with each case's
    objective history, _chunks/, summary.json). mode = "robust" (one set of values for the mean
    objective of all cases) couples the cases, so it runs in one batch in this process (no
    chunks, resume or Dask). Both write OUT_DIR/tuned.parquet (values and objective before and
    after, simulations used, status), OUT_DIR/history.parquet (objective per iteration) and
    OUT_DIR/history.png.
    """
    if scheduler is not None and workers is not None:
        _error("--workers: not allowed with --scheduler")
        _done(EXIT_USAGE)
    _start_jax()
    args = SimpleNamespace(spec=spec, output=output, resume=resume, chunk_size=chunk_size, scheduler=scheduler,
                           workers=workers, quiet=quiet)  # fmt: skip
    _done(cmd_tune(args))


@app.command(
    "plot",
    short_help="plot a sweep's results: a metric against an input, or a heat map over two inputs",
    epilog="Exit codes: 0 ok; 1 the figure could not be written; 2 unknown column or bad arguments (nothing "
    "written). Example: towjax plot results/grid --x tow_points_barge_over_L2 --y autopilot_G1 --color "
    "psi2_amplitude_deg -o grid.png",
)
def plot(
    results: Annotated[str, typer.Argument(metavar="RESULTS_DIR", help="a directory written by towjax sweep")],
    x: Annotated[str, typer.Option("--x", metavar="COL", help="input on the horizontal axis")],
    output: Annotated[str, typer.Option("-o", "--output", metavar="FIG.png", help="the figure (PNG)")],
    y: Annotated[
        str | None,
        typer.Option(
            "--y", metavar="COL", show_default=False, help="a metric (line plot) or a second input (heat map)"
        ),
    ] = None,
    color: Annotated[
        str | None,
        typer.Option(
            metavar="COL", show_default=False, help="line plot: input, one line per value; heat map: the metric"
        ),
    ] = None,
    metric: Annotated[
        str | None,
        typer.Option(metavar="COL", show_default=False, help="the metric to plot (instead of --y or --color)"),
    ] = None,
    where: Annotated[
        list[str] | None,
        typer.Option(
            metavar="COL=VALUE",
            show_default=False,
            help="keep only rows with COL equal to VALUE (repeatable), e.g. --where barge_preset=2Bs",
        ),
    ] = None,
) -> None:
    """Plot a sweep's results: a metric against an input, or a heat map over two inputs.

    Line plot: --x INPUT [--y METRIC | --metric METRIC] [--color INPUT] draws the metric (default:
    the system's ``plot_metric``, psi2_amplitude_deg for the default system) against one input,
    one line per value of --color. Heat map: --x INPUT --y INPUT --color METRIC (or --metric
    METRIC) colours the (x, y) plane by the metric. Columns
    are named as in cases/*.parquet (e.g. towline_length_over_L2, autopilot_G1,
    psi2_amplitude_deg); scenario paths such as towline.length_over_L2 work too. Points shared by
    several cases show their mean; cases that did not end ok have no metric and are left out
    (grey cells).
    """
    args = SimpleNamespace(results=results, x=x, y=y, color=color, metric=metric, where=list(where or []),
                           output=output)  # fmt: skip
    _done(cmd_plot(args))


@app.command(
    "verify",
    short_help="check a sweep results directory against its checksums (reads only)",
    epilog="Exit codes: 0 complete and intact; 2 not a results directory; 3 chunks missing or damaged "
    "(named; 'towjax sweep SWEEP.toml -o DIR --resume' recomputes them). Example: towjax verify results/table5",
)
def verify(
    results: Annotated[str, typer.Argument(metavar="RESULTS_DIR", help="a directory written by towjax sweep")],
) -> None:
    """Check a sweep results directory against its own records.

    Every chunk of the directory's plan must have its completion marker, and every part file the
    marker names the size and SHA-256 recorded when it was written; part files without a marker
    are listed too. Nothing is written: run towjax sweep with --resume to recompute what is named.
    """
    _done(cmd_verify(SimpleNamespace(results=results)))


def cmd_verify(args: SimpleNamespace) -> int:
    """``towjax verify``: the integrity report of a results directory (``sweep.store.verify``)."""
    from towjax.sweep.store import StoreError
    from towjax.sweep.store import verify as verify_store

    try:
        report = verify_store(args.results)
    except StoreError as exc:
        _error(str(exc))
        return EXIT_USAGE
    for problem in report["problems"]:
        print(f"{args.results}: {problem}")
    state = "complete and intact" if report["complete"] else "NOT complete or damaged"
    print(f"{args.results}: {report['ok_chunks']} of {report['n_chunks']} chunks intact; {state}")
    return EXIT_OK if report["complete"] else EXIT_NOT_OK


@app.command("presets", short_help="list the presets of every registered system")
def presets() -> None:
    """List the presets of every registered system.

    List each system's named presets (SystemEntry.configuration.presets), the default system first (its ship
    presets: Table 1 of Fitriadhy & Yasukawa 2011).
    """
    _start_jax()
    _done(cmd_presets(SimpleNamespace()))


@app.command(
    "stability",
    short_help="linear stability diagram of a system over a plane of its parameters",
    context_settings={"allow_extra_args": True, "ignore_unknown_options": True},
    epilog="Exit codes: 0 ok; 1 a file could not be written or the Dask cluster could not be started; 2 invalid "
    "arguments, or --results-dir belongs to another run (nothing written). "
    "Example: towjax stability --barge 2Bs --plane lT-lB --n 200 -o stab.parquet --plot stab.png",
)
def stability(
    ctx: typer.Context,
    output: Annotated[
        str,
        typer.Option(
            "-o",
            "--output",
            metavar="STABILITY.parquet",
            help="one row per grid point and variant: inputs and margins, units in the column names",
        ),
    ],
    system: Annotated[
        str | None,
        typer.Option(
            metavar="NAME",
            show_default=False,
            help="the system whose diagram to draw (default: the default system); its own options "
            "(e.g. --barge, --autopilot) follow, listed by --system-options",
        ),
    ] = None,
    system_options: Annotated[
        bool, typer.Option("--system-options", help="list the options of the system's diagram and exit")
    ] = False,
    plane: Annotated[
        str | None,
        typer.Option(metavar="PLANE", show_default=False, help="the plane of parameters (default: the system's)"),
    ] = None,
    n: Annotated[int, typer.Option("--n", help="grid points per axis")] = 200,
    x_range: Annotated[
        tuple[float, float] | None,
        typer.Option(metavar="MIN MAX", show_default=False, help="x axis range (default: the plane's)"),
    ] = None,
    y_range: Annotated[
        tuple[float, float] | None,
        typer.Option(metavar="MIN MAX", show_default=False, help="y axis range (default: the plane's)"),
    ] = None,
    plot: Annotated[
        str | None,
        typer.Option(metavar="STABILITY.png", show_default=False, help="also save the margin map(s) as PNG"),
    ] = None,
    results_dir: Annotated[
        str | None,
        typer.Option(
            metavar="DIR",
            show_default=False,
            help="keep the engine's results directory here (manifest.json, cases/part-*.parquet, _chunks/, "
            "summary.json; rerunning the same command resumes it); default: a temporary directory, removed",
        ),
    ] = None,
    resume: ResumeOption = False,
    chunk_size: ChunkSizeOption = None,
    scheduler: SchedulerOption = None,
    workers: WorkersOption = None,
    quiet: QuietOption = False,
) -> None:
    """Linear stability diagram of a system over a plane of its parameters.

    The margin (largest real part of the eigenvalues of the system's linear stability analysis)
    over an N x N grid of one of the system's planes, for each of its variants, as the system's
    registry entry declares it (SystemEntry.stability.diagram). The default system's diagram is
    that of Figs. 11 and 12 of Fitriadhy & Yasukawa (2011): eq. (50) over (l', l'B) at
    l'T = -0.44 (--plane lprime-lB) or (l'T, l'B) at l' = 2.0 (--plane lT-lB), tug SL_0_66, with
    and/or without the autopilot (--autopilot on|off|both), towed ship --barge 2B|2Bs, rudder
    derivatives --rudder-derivatives model|table2 (docs/stability.md). The grid runs through the
    sweep engine as a sweep of the stability analysis (chunks, parquet parts, resume, Dask;
    towjax.sweep.stability_run), whose results are then gathered into STABILITY.parquet.
    """
    if scheduler is not None and workers is not None:
        _error("--workers: not allowed with --scheduler")
        _done(EXIT_USAGE)
    _start_jax()
    args = SimpleNamespace(system=system, system_options=system_options, extra=list(ctx.args), plane=plane, n=n,
                           x_range=x_range, y_range=y_range, output=output, plot=plot, results_dir=results_dir,
                           resume=resume, chunk_size=chunk_size,
                           scheduler=scheduler, workers=workers, quiet=quiet)  # fmt: skip
    _done(cmd_stability(args))


def _diagram_of(name: str | None) -> tuple[Any, Any]:
    """(entry, StabilityDiagram) of system ``name`` (default the default system); a ValueError
    naming --system if it is unknown or has no diagram."""
    from towjax.core import registry

    name = registry.DEFAULT_SYSTEM if name is None else name
    if name not in registry.names():
        raise ValueError(f"--system: unknown system {name!r}; choose one of {registry.names()}")
    entry = registry.get(name)
    if entry.diagram is None:
        with_diagram = [k for k in registry.names() if registry.get(k).diagram is not None]
        raise ValueError(f"--system: system {name!r} has no stability diagram (SystemEntry.stability.diagram); "
                         f"systems with one: {with_diagram}")  # fmt: skip
    return entry, entry.diagram


def _diagram_flag(name: str) -> str:
    """The command-line flag of a diagram's option or variant ``name`` (``barge`` -> ``--barge``)."""
    return f"--{name}"


def _diagram_choices(diagram: Any, extra: list[str]) -> tuple[dict[str, str], str]:
    """The values of the diagram's own options (by name, defaults filled in) and its variant,
    parsed from the command's extra arguments (``--NAME VALUE`` or ``--NAME=VALUE``, one flag per
    option of ``diagram.options`` and one for its variant); a ValueError naming the flag for an
    unknown option or value."""
    options = {_diagram_flag(o.name): o for o in diagram.options}
    choices: dict[str, Any] = {o.name: o.default for o in diagram.options}
    variant = diagram.variant_default
    known = [*options, _diagram_flag(diagram.variant_name)]
    i = 0
    while i < len(extra):
        arg = extra[i]
        flag, eq, value = arg.partition("=")
        if flag not in known:
            raise ValueError(f"{flag}: no such option of this system's diagram; its options: {', '.join(known)}")
        if not eq:
            if i + 1 >= len(extra):
                raise ValueError(f"{flag}: needs a value")
            value = extra[i + 1]
            i += 1
        i += 1
        allowed = list(options[flag].choices) if flag in options else list(diagram.variants)
        if value not in allowed:
            raise ValueError(f"{flag}: {value!r} is not one of {', '.join(repr(a) for a in allowed)}")
        if flag in options:
            choices[options[flag].name] = value
        else:
            variant = value
    return choices, variant


def _diagram_command(diagram: Any, choices: dict[str, str], variant: str, plane: str, n: int) -> str:
    """The ``towjax stability`` command line of a diagram's sweep (its description)."""
    flags = [f"{_diagram_flag(o.name)} {choices[o.name]}" for o in diagram.options if o.kind == "base"]
    flags += [f"{_diagram_flag(diagram.variant_name)} {variant}", f"--plane {plane}", f"--n {n}"]
    return "towjax stability " + " ".join(flags)


def _diagram_errors(diagram: Any, errors: list[tuple[str, str]]) -> list[str]:
    """The diagram sweep's (path, message) errors named by the command's options: its axes are the
    variant, --y-range and --x-range in that order (``axes[2].range.start`` -> ``--x-range MIN``);
    the design's size is --n squared."""
    axis_flags = (_diagram_flag(diagram.variant_name), "--y-range", "--x-range")
    out = []
    for path, msg in errors:
        for k, option in enumerate(axis_flags):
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


def cmd_stability(args: SimpleNamespace) -> int:
    """``towjax stability``: the grid as an in-memory sweep of the stability analysis, run by the
    sweep engine into ``--results-dir`` (default a temporary directory, removed), then gathered
    into one parquet file (+ PNG), each written atomically. Options are checked first (exit 2,
    nothing run or written)."""
    try:
        entry, diagram = _diagram_of(getattr(args, "system", None))
        choices, variant = _diagram_choices(diagram, list(getattr(args, "extra", [])))
        plane = diagram.default_plane if args.plane is None else args.plane
        if plane not in diagram.planes:
            raise ValueError(f"--plane: {plane!r} is not one of {', '.join(repr(k) for k in diagram.planes)}")
    except ValueError as exc:
        _error(str(exc))
        return EXIT_USAGE
    if getattr(args, "system_options", False):
        print(f"towjax stability --system {entry.name}: options of its diagram")
        print(f"  --plane {'|'.join(diagram.planes)}  (default {diagram.default_plane})")
        print(f"  {_diagram_flag(diagram.variant_name)} {'|'.join(diagram.variants)}  {diagram.variant_help} "
              f"(default {diagram.variant_default})")  # fmt: skip
        for o in diagram.options:
            print(f"  {_diagram_flag(o.name)} {'|'.join(o.choices)}  {o.help} (default {o.default})")
        return EXIT_OK
    output = Path(args.output)
    plot = Path(args.plot) if args.plot else None
    for p in (output, plot):  # before anything runs (issue 16): an unwritable path fails at once
        problem = output_problem(p) if p is not None else None
        if problem:
            _error(problem)
            return EXIT_USAGE
    if args.results_dir is not None:
        problem = output_problem(args.results_dir, directory=True)
        if problem:
            _error(f"--results-dir: {problem}")
            return EXIT_USAGE
    if args.n < 2:
        _error(f"--n: must be an integer >= 2, got {args.n}")
        return EXIT_USAGE
    for name, r in (("--x-range", args.x_range), ("--y-range", args.y_range)):
        if r is not None and not (math.isfinite(r[0]) and math.isfinite(r[1]) and r[0] < r[1]):
            _error(f"{name}: expected MIN < MAX (finite), got {r[0]} {r[1]}")
            return EXIT_USAGE
    if args.workers is not None and args.workers < 1:
        _error(f"--workers: must be an integer >= 1, got {args.workers}")
        return EXIT_USAGE
    if args.resume and args.results_dir is None:
        _error("--resume: needs --results-dir DIR (the directory of the run to finish)")
        return EXIT_USAGE
    import numpy as np
    import pyarrow as pa
    import pyarrow.parquet as pq

    from towjax import __version__
    from towjax.core import registry, tables
    from towjax.sweep import spec as sweep_spec
    from towjax.sweep import stability_run
    from towjax.sweep.execute import BackendError, run_sweep
    from towjax.sweep.store import StoreError

    text = stability_run.sweep_text(entry.name, diagram, choices, variant, plane, args.n, args.x_range, args.y_range,
                                    description=_diagram_command(diagram, choices, variant, plane, args.n))
    try:
        chunk_size = stability_run.DEFAULT_CHUNK_SIZE if args.chunk_size is None else args.chunk_size
        spec = sweep_spec.parse(text, source="towjax stability", chunk_size=chunk_size)
    except sweep_spec.SweepError as exc:
        for line in _diagram_errors(diagram, exc.errors):
            _error(line)
        return EXIT_USAGE
    if args.scheduler or args.workers:
        try:
            import dask.distributed  # noqa: F401
        except ImportError:
            _error("--scheduler and --workers need Dask: pip install 'towjax[dask]'")
            return EXIT_USAGE
    import shutil
    import tempfile

    results_dir = args.results_dir or tempfile.mkdtemp(prefix="towjax-stability-")
    try:
        try:
            summary = run_sweep(spec, results_dir, resume=args.resume, scheduler=args.scheduler, workers=args.workers,
                                progress=not args.quiet)  # fmt: skip
        except StoreError as exc:
            _error(f"--results-dir: {exc}")
            return EXIT_USAGE
        except BackendError as exc:
            _error(str(exc))
            return EXIT_IO
        except OSError as exc:
            _error(f"cannot write results: {exc}")
            return EXIT_IO
        df, margins = stability_run.diagram_table(results_dir, diagram, choices, args.n)
    finally:
        if args.results_dir is None:
            shutil.rmtree(results_dir, ignore_errors=True)
    (xaxis, xr), (yaxis, yr) = stability_run.plane_ranges(diagram, plane, args.x_range, args.y_range)
    coords = {"x": np.linspace(*xr, args.n), "y": np.linspace(*yr, args.n)}
    config = tables.merge(dict(entry.configuration.defaults), {})  # the base of the last variant, as resolved
    for o in diagram.options:
        if o.kind == "base":
            config = tables.set_path(config, o.path, stability_run.option_value(choices[o.name]))
    config = tables.set_path(config, diagram.variant_path, diagram.variants[variant][-1])
    config = tables.without_system(config, registry.DEFAULT_SYSTEM)
    maps = {diagram.variant_labels.get(k, f"{diagram.variant_path} = {k}"): m for k, m in margins.items()}
    compile_s = sum(sum(v) for v in summary.compile_s.values())
    timings = {"wall_s": summary.wall_s, "build_s": summary.build_s, "compile_s": compile_s, "run_s": summary.run_s,
               "write_s": summary.write_s}  # fmt: skip
    metadata = {
        "towjax_version": __version__,
        "analysis": diagram.analysis,
        "plane": plane,
        "x": xaxis.name,
        "y": yaxis.name,
        "n": args.n,
        **{o.path: stability_run.option_value(choices[o.name]) for o in diagram.options if o.kind == "setting"},
        "scenario": config,
        "units": dict(diagram.units),
        "compute_seconds": timings,
        "conventions": CONVENTIONS,
        "engine": {
            "sweep_text": spec.text, "sweep_fingerprint": spec.fingerprint, "n_chunks": summary.n_chunks,
            "chunk_size": spec.chunk_size, "chunks_run": summary.chunks_run,
            "chunks_skipped": summary.chunks_skipped, "backend": summary.backend,
            "results_dir": args.results_dir,
        },
    }  # fmt: skip
    if entry.name != registry.DEFAULT_SYSTEM:
        metadata["system"] = entry.name
    table = pa.Table.from_pandas(df, preserve_index=False)
    meta = dict(table.schema.metadata or {})
    meta[b"towjax"] = json.dumps(_json_safe(metadata), default=str).encode()
    table = table.replace_schema_metadata(meta)

    png: bytes | None = None
    if plot is not None:
        from towjax.plots_stability import close, figure_stability_maps

        title, hlines = diagram.annotate(config, plane, choices)
        fig = figure_stability_maps(
            coords["x"], coords["y"], maps, x_label=xaxis.label, y_label=yaxis.label, title=title, hlines=hlines
        )
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=90)
        close(fig)
        png = buf.getvalue()

    try:
        atomic_write(output, lambda tmp: pq.write_table(table, tmp))
        if plot is not None and png is not None:
            atomic_write(plot, write_bytes(png))
    except OSError as exc:
        _error(f"cannot write output: {exc}")
        return EXIT_IO
    lead = " ".join(str(choices[o.name]) for o in diagram.options if o.kind == "base")
    for label, m in maps.items():
        print(f"{lead} {plane} {label}: {100 * float(np.mean(m < 0)):.1f} % stable, "
              f"margin {float(np.min(m)):.3g} .. {float(np.max(m)):.3g} 1/s".lstrip())  # fmt: skip
    print(f"engine: {summary.n_cases} cases in {summary.n_chunks} chunks ({summary.chunks_run} run, "
          f"{summary.chunks_skipped} already complete; {summary.backend}); time [s]: "
          + ", ".join(f"{k} {v:.2f}" for k, v in timings.items()))  # fmt: skip
    return EXIT_OK


def cmd_sweep(args: SimpleNamespace) -> int:
    """``towjax sweep``: validate, run (in-process or Dask), write the results directory, summarise."""
    from towjax.sweep import spec as sweep_spec
    from towjax.sweep.store import StoreError

    if args.workers is not None and args.workers < 1:
        _error(f"--workers: must be an integer >= 1, got {args.workers}")
        return EXIT_USAGE
    if args.sweep is None:
        from importlib import resources

        args.sweep = str(resources.files("towjax.sweep").joinpath("default_sweep.toml"))
    try:
        spec = sweep_spec.load(args.sweep, chunk_size=args.chunk_size)
    except sweep_spec.SweepError as exc:
        _error(str(exc))
        return EXIT_USAGE
    if args.scheduler or args.workers:
        try:
            import dask.distributed  # noqa: F401
        except ImportError:
            _error("--scheduler and --workers need Dask: pip install 'towjax[dask]'")
            return EXIT_USAGE
    from towjax.sweep.execute import BackendError, PrecisionError, run_sweep

    print(
        f"towjax sweep: {spec.name!r}, {spec.n_cases} cases ({spec.design_summary()}), chunk size "
        f"{spec.chunk_size} -> {args.output}",
        file=sys.stderr,
    )
    try:
        summary = run_sweep(
            spec,
            args.output,
            resume=args.resume,
            scheduler=args.scheduler,
            workers=args.workers,
            progress=not args.quiet,
        )
    except (StoreError, PrecisionError) as exc:
        _error(str(exc))
        return EXIT_USAGE
    except BackendError as exc:
        _error(str(exc))
        return EXIT_IO
    except OSError as exc:
        _error(f"cannot write results: {exc}")
        return EXIT_IO
    except KeyboardInterrupt:
        print(f"\ntowjax: interrupted; the chunks written so far are kept; continue with: towjax sweep "
              f"{args.sweep} -o {args.output} --resume", file=sys.stderr)  # fmt: skip
        return EXIT_INTERRUPTED
    if args.json:
        print(json.dumps(_json_safe(summary.as_dict())))
    else:
        print(format_sweep_summary(summary))
    return EXIT_OK if summary.all_measured else EXIT_NOT_OK


def cmd_tune(args: SimpleNamespace) -> int:
    """``towjax tune``: validate the file, tune (per_case through the engine), write OUT_DIR, print
    gains before and after."""
    from towjax.sweep import spec as sweep_spec
    from towjax.sweep.store import StoreError
    from towjax.sweep.tune_run import TuneRunError, run_tune

    if getattr(args, "workers", None) is not None and args.workers < 1:
        _error(f"--workers: must be an integer >= 1, got {args.workers}")
        return EXIT_USAGE
    problem = output_problem(args.output, directory=True)  # before the tuning starts (issue 16)
    if problem:
        _error(problem)
        return EXIT_USAGE
    try:
        spec = sweep_spec.load(args.spec, chunk_size=getattr(args, "chunk_size", None))
        if spec.analysis != "tune":
            raise TuneRunError(f'analysis.kind: towjax tune needs kind = "tune", got {spec.analysis!r}')
    except (sweep_spec.SweepError, TuneRunError) as exc:
        _error(str(exc))
        return EXIT_USAGE
    scheduler, workers = getattr(args, "scheduler", None), getattr(args, "workers", None)
    if scheduler or workers:
        try:
            import dask.distributed  # noqa: F401
        except ImportError:
            _error("--scheduler and --workers need Dask: pip install 'towjax[dask]'")
            return EXIT_USAGE
    from towjax.sweep.execute import BackendError

    print(f"towjax tune: {spec.name!r}, {spec.n_cases} cases -> {args.output}", file=sys.stderr)
    try:
        result = run_tune(spec, args.output, resume=getattr(args, "resume", False), scheduler=scheduler,
                          workers=workers, progress=not getattr(args, "quiet", False))  # fmt: skip
    except (TuneRunError, StoreError) as exc:
        _error(str(exc))
        return EXIT_USAGE
    except BackendError as exc:
        _error(str(exc))
        return EXIT_IO
    except OSError as exc:
        _error(f"cannot write results: {exc}")
        return EXIT_IO
    tuned = result["tuned"]
    pairs = result.get("value_pairs", [])  # (initial, tuned) columns of the tuned values
    cols = [i for i, _ in pairs] + ["objective_initial"] + [t for _, t in pairs] + ["objective_tuned", "simulations"]
    print(tuned[[c for c in ("case_id", *cols, "status") if c in tuned.columns]].to_string(index=False))
    if result.get("summary") is not None:
        print(format_sweep_summary(result["summary"]))
    print(f"wall {result['wall_s']:.1f} s ({result['mode']}, {result['cases']} cases); results in {result['out']}")
    statuses = tuned["status"] if "status" in tuned.columns else []
    return EXIT_OK if all(s in ("ok", "out_of_range") for s in statuses) else EXIT_NOT_OK


def format_sweep_summary(summary: Any) -> str:
    """The run summary of ``towjax sweep`` as text: chunks, counts per status, compile and run times."""
    lines = [
        f"results: {summary.results_dir} ({summary.n_cases} cases in {summary.n_chunks} chunks; "
        f"{summary.chunks_run} run now, {summary.chunks_skipped} already complete; {summary.backend})"
    ]
    total = sum(summary.status_counts.values())
    lines.append(f"cases by status ({total} of {summary.n_cases} written):")
    for status, n in summary.status_counts.items():
        lines.append(f"  {status:<10} {n:>8}")
    for group, times in summary.compile_s.items():
        lines.append(f"compile {group}: " + ", ".join(f"{t:.1f} s" for t in times))
    if summary.cases_run:
        lines.append(
            f"wall {summary.wall_s:.1f} s for {summary.cases_run} cases, {summary.cases_per_s:.3g} cases/s "
            f"(building cases {summary.build_s:.1f} s, running chunks {summary.run_s:.1f} s, writing "
            f"{summary.write_s:.1f} s)"
        )
    else:
        lines.append("nothing to run: every chunk was already complete")
    outside = summary.status_counts.get("out_of_range", 0)
    not_ok = total - summary.status_counts.get("ok", 0) - outside
    if outside:
        lines.append(f"warning: {outside} case(s) left the system's working range (status out_of_range; "
                     "their metrics are kept)")  # fmt: skip
    if not_ok:
        lines.append(f"warning: {not_ok} case(s) did not end ok; their metrics are NaN (see the status column)")
    return "\n".join(lines)


def _default_plot_metric(meta: Mapping[str, Any]) -> str | None:
    """The results' system's ``SystemEntry.outputs.plot_metric`` (None for an unknown system or none set)."""
    from towjax.core import registry

    name = meta.get("system", registry.DEFAULT_SYSTEM)
    return registry.get(name).outputs.plot_metric if name in registry.names() else None


def cmd_plot(args: SimpleNamespace) -> int:
    """``towjax plot``: a line plot or heat map of a sweep's cases table, saved as PNG."""
    from towjax.core import tables
    from towjax.core.registry import ConfigError
    from towjax.sweep import store as sweep_store

    output = Path(args.output)
    if output.is_dir():
        _error(f"output path {str(output)!r} is a directory")
        return EXIT_USAGE
    try:
        df = sweep_store.read_cases(args.results)
        meta = sweep_store.read_metadata(args.results)
    except (FileNotFoundError, OSError, ValueError, KeyError) as exc:
        _error(f"cannot read sweep results in {args.results!r}: {exc}")
        return EXIT_USAGE
    units: dict[str, str] = meta.get("columns", {})
    by_path = {p: c for c, p in meta.get("input_paths", {}).items()}
    inputs = set(meta.get("input_paths", {})) | set(meta.get("derived_columns", {})) | {"seed"}
    outputs = [c for c in df.columns if c not in inputs and c not in ("case_index", "case_id", "group", "status")]

    def column(name: str | None, flag: str) -> str | None:
        if name is None:
            return None
        col = by_path.get(name, name)
        if col not in df.columns:
            raise ValueError(f"{flag}: no column {name!r}; inputs: {sorted(c for c in inputs if c in df.columns)}; "
                             f"metrics: {outputs}")  # fmt: skip
        return col

    try:
        x, y, color, metric = (column(getattr(args, k), f"--{k}") for k in ("x", "y", "color", "metric"))
        for text in args.where:
            key, value = tables.parse_assignment(text)
            col = column(key, "--where")
            df = df[df[col].astype(str) == str(value)] if not isinstance(value, int | float) else df[df[col] == value]
        if df.empty:
            raise ValueError("no rows left after --where")
        heat = y is not None and y in inputs
        if heat:
            if metric is not None and color is not None:
                raise ValueError("a heat map takes the metric once: --color METRIC or --metric METRIC")
            metric = metric or color
            if metric is None:
                raise ValueError(f"a heat map over {x} and {y} needs its metric: --color METRIC (one of {outputs})")
        else:
            if y is not None and metric is not None:
                raise ValueError("give the metric once: --y METRIC or --metric METRIC")
            metric = y or metric or _default_plot_metric(meta)
            if metric is None:
                raise ValueError(f"name the metric to plot: --y METRIC (one of {outputs})")
            if color is not None and color not in inputs:
                raise ValueError(f"--color {color!r}: in a line plot --color names an input (one line per value)")
        if metric not in outputs:
            raise ValueError(f"{metric!r} is not a metric; metrics: {outputs}")
        if x not in inputs:
            raise ValueError(f"--x {x!r} is not an input column")
    except (ValueError, ConfigError) as exc:
        _error(str(exc))
        return EXIT_USAGE

    from towjax.plots_sweep import close, figure_sweep_heatmap, figure_sweep_line

    sweep = meta.get("sweep", {})
    title = f"sweep {sweep.get('name', '')!r}: {sweep.get('design', '')}"
    fig = (
        figure_sweep_heatmap(df, x, y, metric, units=units, title=title)
        if heat
        else figure_sweep_line(df, x, metric, color=color, units=units, title=title)
    )
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=120)
    close(fig)
    try:
        atomic_write(output, write_bytes(buf.getvalue()))
    except OSError as exc:
        _error(f"cannot write {str(output)!r}: {exc}")
        return EXIT_IO
    print(f"wrote {output} ({'heat map' if heat else 'line plot'} of {metric})")
    return EXIT_OK


def cmd_presets(args: SimpleNamespace) -> int:
    """``towjax presets``: every registered system's presets (``SystemEntry.configuration.presets``), the
    default system first, each under a line naming the system; a section whose defaults have a
    ``preset`` key shows the ``--set`` that picks one."""
    from towjax.core import registry

    names = registry.names()
    names = [registry.DEFAULT_SYSTEM] + [n for n in names if n != registry.DEFAULT_SYSTEM]
    for k, name in enumerate(names):
        entry = registry.get(name)
        sections = entry.configuration.presets()
        if not sections:
            continue
        print(("" if k == 0 else "\n") + f'system {name} (system = "{name}"): {entry.description}')
        for section, choices in sections.items():
            defaults = entry.configuration.defaults.get(section)
            pick = f" (--set {section}.preset=NAME)" if isinstance(defaults, Mapping) and "preset" in defaults else ""
            print(f"{section} presets{pick}:")
            describe = entry.configuration.preset_details
            for choice in choices:
                details = describe(section, choice) if describe is not None else ""
                print(f"  {choice:<8}  {details}" if details else f"  {choice}")
    return EXIT_OK


def _error(msg: str) -> None:
    print(f"towjax: error: {msg}", file=sys.stderr)


def build_scenario(config: dict[str, Any] | None, overrides: list[str], seed: int = 0) -> tuple[Any, Any]:
    """(registry entry, built case) of a scenario (``towjax.api.build``: the system it names,
    default the CLI's ``registry.DEFAULT_SYSTEM``, its defaults merged with ``config`` then each
    ``--set`` override, every error at once as ``ConfigError``). Nothing is compiled before the
    checks pass."""
    from towjax import api

    return api.build(config, overrides=overrides, seed=seed)


def cmd_simulate(args: SimpleNamespace) -> int:
    from towjax.core import registry, tables

    output = Path(args.output)
    plot = Path(args.plot) if args.plot else None
    for p in (output, plot):
        problem = output_problem(p) if p is not None else None
        if problem:  # before anything runs: no output, or none of them
            _error(problem)
            return EXIT_USAGE
    config: dict[str, Any] | None = None
    try:
        if args.scenario is not None:
            try:
                text = Path(args.scenario).read_text(encoding="utf-8")
            except OSError as exc:
                _error(f"cannot read scenario file {args.scenario!r}: {exc.strerror or exc}")
                return EXIT_USAGE
            config = tables.load_toml(text)
        entry, case = build_scenario(config, args.set, getattr(args, "seed", 0))
    except registry.ConfigError as exc:
        source = f" ({args.scenario})" if args.scenario else ""
        _error(f"{exc}{source}")
        return EXIT_USAGE
    import numpy as np

    from towjax import __version__
    from towjax.analysis.run import simulate_and_measure
    from towjax.analysis.simulate import STATUS_NAMES

    system_type = type(case.system)
    from towjax.core.registry import DEFAULT_WORK_LIMIT, work_problem

    limit = float(getattr(args, "work_limit", DEFAULT_WORK_LIMIT))
    if not (limit > 0 and np.isfinite(limit)):
        _error(f"--work-limit: must be a number > 0, got {limit!r}")
        return EXIT_USAGE
    from towjax import api

    problem = work_problem(case.initial_state, case.options, limit, "--work-limit") or api.memory_problem(case)
    if problem:
        _error(problem)
        return EXIT_USAGE
    traj, metrics = simulate_and_measure(case.system, case.initial_state, case.window_start, case.options)
    ts = np.asarray(traj.ts)
    channels = {k: np.asarray(v) for k, v in traj.channels.items()}
    status = STATUS_NAMES.get(int(traj.status), f"unknown ({int(traj.status)})")
    display, labels = metric_rows(case.system, metrics)
    solver = {
        "num_steps": int(traj.num_steps),
        "num_accepted_steps": int(traj.num_accepted_steps),
        "num_rejected_steps": int(traj.num_rejected_steps),
    }
    metadata = {
        "towjax_version": __version__,
        "system": entry.name,
        "scenario": case.config,
        "seed": getattr(args, "seed", 0),
        "status": status,
        "solver_stats": solver,
        "metrics": display,
        "metrics_si": {k: float(v) for k, v in metrics.items()},
        "metric_units_si": dict(getattr(system_type, "metric_units", {})),
        "columns": {"t_s": "s", **{c: u for c, (_, _, u) in _columns(system_type).items()}},
        "conventions": {**CONVENTIONS, **entry.outputs.conventions},
    }

    # Everything is rendered in memory first, so that nothing is written if any step fails.
    table = trajectory_table(ts, channels, metadata, system_type)
    png: bytes | None = None
    if plot is not None:
        summary = entry.configuration.summary
        title = (summary(case.config) + ", " if summary is not None else f"{entry.name}, ") + f"status {status}"
        if "run" in entry.outputs.plots:
            fig = entry.outputs.plots["run"](ts, channels, title=title)
        else:
            from towjax.plots import figure_channels

            fig = figure_channels(ts, channels, system_type.channels, title=title)
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=120)
        fig.clear()
        png = buf.getvalue()

    import pyarrow.parquet as pq

    try:
        atomic_write(output, lambda tmp: pq.write_table(table, tmp))
        if plot is not None and png is not None:
            atomic_write(plot, write_bytes(png))
    except OSError as exc:
        _error(f"cannot write output: {exc}")
        return EXIT_IO

    if args.json:
        print(json.dumps(_json_safe({**display, "status": status, **solver})))
    else:
        print(format_table(display, {"status": status, **solver}, labels))
    if status == "out_of_range":
        print("towjax: warning: the run left the system's working range (status 'out_of_range'); outputs "
              "written, metrics computed", file=sys.stderr)  # fmt: skip
    elif status != "ok":
        print(
            f"towjax: warning: integration status {status!r} (not 'ok'); outputs written but the run is "
            "incomplete or invalid",
            file=sys.stderr,
        )
        return EXIT_NOT_OK
    return EXIT_OK


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``towjax`` command (``argv``: the arguments, default ``sys.argv[1:]``);
    returns the exit code. Help, ``--version`` and usage errors (exit 2) are handled by Typer;
    JAX is imported only by the commands that compute."""
    command = typer.main.get_command(app)
    try:
        command.main(args=argv, prog_name="towjax", standalone_mode=True)
    except SystemExit as exc:
        if exc.code is None:
            return EXIT_OK
        return exc.code if isinstance(exc.code, int) else EXIT_USAGE
    return EXIT_OK


if __name__ == "__main__":
    sys.exit(main())
