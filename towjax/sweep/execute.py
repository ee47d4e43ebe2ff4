"""Running a sweep: chunks of cases as single jitted batch calls, in-process or on a Dask cluster.

``run_sweep(spec, results_dir)`` builds the case table, plans the chunks (per structural group,
``chunk_size`` cases each, every chunk of a group the same shape so the group compiles once;
the last chunk is padded by repeating its last case and the padding is dropped), skips chunks
already complete in ``results_dir`` (resume), runs the rest and writes each one as it finishes.
A case's results do not depend on the chunk it runs in, on the other cases there, or on the
order of the chunks; with the same chunk size and CPU device count they are bitwise equal
in-process and on Dask (split over two devices, each device runs half a chunk, and the results
agree with a one-device run to rounding, ~1e-13).

In-process, a chunk is split over this process's CPU devices (``_place``): ``towjax``'s CLI
asks XLA for one device per core (``towjax.devices.use_cpu_devices``; ``TOWJAX_CPU_DEVICES=1`` turns it
off), which ran the default fixed-step sweep 1.8 times faster on 2 cores than one device with
XLA's own threading (benchmarks/results/suite.md). Dask workers keep one device each.

float32 sweeps (``[run] precision = "float32"``, issue 31): ``float32_check`` first runs a
sample of the sweep's own cases in float64 and float32 in this process and raises
``PrecisionError`` (before any file is written) where an output differs beyond
``run.float32_rtol``; the chunks then run in float32 (``compute_chunk``: inputs cast by
``single_precision``, the program traced, compiled and run with JAX's 64-bit mode off in that
thread, its outputs checked to be float32), their columns built from the float64 inputs.

Execution backends:

- in-process (default, no Dask needed): chunks one after another; the next chunk's cases are
  built and stacked in a helper thread while the current one runs;
- ``scheduler="tcp://HOST:PORT"``: a ``dask.distributed.Client`` on an existing cluster; each
  chunk is one task (``run_chunk``), retried if it raises, and rescheduled by Dask if its worker
  is lost; results come back to this process, which alone writes files. The workers need
  towjax installed (same version) and should be started with the spawn method, e.g.
  ``DASK_DISTRIBUTED__WORKER__MULTIPROCESSING_METHOD=spawn dask worker tcp://HOST:PORT
  --nthreads 1 --nworkers 4``;
- ``workers=N``: a ``LocalCluster`` of N worker processes (spawn, 1 thread each).

On a Slurm or PBS cluster, start the workers with dask-jobqueue and pass the scheduler's
address, for example (Slurm)::

    from dask_jobqueue import SLURMCluster          # or PBSCluster
    import dask
    dask.config.set({"distributed.worker.multiprocessing-method": "spawn"})
    cluster = SLURMCluster(cores=1, processes=1, memory="4GB", walltime="02:00:00",
                           job_extra_directives=["--cpus-per-task=1"])
    cluster.scale(jobs=32)
    print(cluster.scheduler_address)    # then: towjax sweep SWEEP.toml -o OUT --scheduler tcp://...

(or ``Client(cluster)`` and ``run_sweep(..., client=client)`` from Python). Each worker compiles
each structural group once (about 10 s per group on a CPU core), so give workers many chunks.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import os
import socket
import sys
import threading
import time
import uuid
from collections import Counter
from collections.abc import Callable, Iterator
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Any, TextIO

import numpy as np
import pyarrow as pa
from tqdm import tqdm

from towjax.core import registry
from towjax.sweep.analyses import (
    ANALYSES,
    STATUS_INVALID,
    AnalysisOutput,
    derived_inputs,
)
from towjax.sweep.cases import CaseTable, Chunk, build_table, plan_chunks
from towjax.sweep.spec import SweepSpec
from towjax.sweep.store import Store, arrow_type

# ---------------------------------------------------------------------------------------------
# one chunk (runs in this process or on a Dask worker)
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class ChunkTask:
    """Everything a worker needs to run one chunk (picklable, no arrays)."""

    chunk: int
    group: str
    shape: int
    configs: tuple[dict[str, dict[str, Any]], ...]
    analysis: str
    settings: dict[str, Any]
    timeseries_every_s: float | None
    timeseries_channels: tuple[str, ...] | None
    seeds: tuple[int, ...] = ()  # per case: the PRNG key of a system with randomness (``registry.case_key``)
    system: str = ""  # the registered system of every case (always given: ``tasks_for``)
    system_module: str = ""  # the module that registers it (imported by a worker that lacks it)
    precision: str = "float64"  # "float32": run in single precision (``[run] precision``, ``compute_chunk``)


@dataclass
class PreparedChunk:
    task: ChunkTask
    systems: Any
    y0s: Any
    window_starts: np.ndarray
    options: Any
    valid: np.ndarray  # (n,) bool: the case was built; invalid ones ran as a copy of a valid one
    errors: list[str]
    build_s: float


@dataclass
class ChunkResult:
    """What a chunk returns: per-case ``output`` and ``derived`` columns for its real cases,
    timings [s] and where it ran."""

    chunk: int
    output: AnalysisOutput
    derived: dict[str, np.ndarray]
    valid: np.ndarray
    build_s: float
    compile_s: float
    run_s: float
    compiled: bool
    worker: str
    output_dtypes: dict[str, str] = field(default_factory=dict)  # the program's raw outputs: name -> dtype


def prepare_chunk(task: ChunkTask) -> PreparedChunk:
    """Build every case of the chunk (its system's ``build_case(config, seed)``), stack them along a
    leading axis and pad to ``task.shape`` by repeating the last valid case."""
    import jax

    from towjax.core import registry

    entry = registry.ensure(task.system, task.system_module)
    t0 = time.perf_counter()
    if ANALYSES[task.analysis].parameters_only:
        return _prepare_parameters(task, entry, t0)
    built: list[Any] = []
    errors: list[str] = []
    seeds = task.seeds or (0,) * len(task.configs)
    for result in entry.configuration.build_many(list(task.configs), list(seeds)):  # the system may batch its builds
        if isinstance(result, ValueError):  # ScenarioError / ConfigError carry every (path, message)
            built.append(None)
            errs = getattr(result, "errors", None) or [("case", str(result))]
            errors.append("; ".join(f"{p}: {m}" for p, m in errs))
        else:
            built.append(result)
            errors.append("")
    valid = np.array([b is not None for b in built])
    if not valid.any():
        return PreparedChunk(task, None, None, np.zeros(0), None, valid, errors, time.perf_counter() - t0)
    fill = next(b for b in reversed(built) if b is not None)
    cases = [b if b is not None else fill for b in built]
    cases += [cases[-1]] * (task.shape - len(cases))
    options = cases[0].options
    treedef = jax.tree.structure(cases[0].system)
    for c in cases:
        if c.options != options or jax.tree.structure(c.system) != treedef:
            raise RuntimeError(f"chunk {task.chunk}: cases of group {task.group} differ in static structure")
    systems = jax.tree.map(lambda *x: np.stack([np.asarray(v) for v in x]), *[c.system for c in cases])
    y0s = jax.tree.map(lambda *x: np.stack([np.asarray(v) for v in x]), *[c.initial_state for c in cases])
    window = np.array([c.window_start for c in cases], dtype=float)
    return PreparedChunk(task, systems, y0s, window, options, valid, errors, time.perf_counter() - t0)


def _prepare_parameters(task: ChunkTask, entry: Any, t0: float) -> PreparedChunk:
    """``prepare_chunk`` of an analysis of the parameters alone (``Analysis.parameters_only``):
    the chunk's parameter pytrees from ``towjax.sweep.batch.parameters_batch`` (one build per distinct
    configuration outside the entry's ``leaf_paths``), padded to ``task.shape`` by repeating the
    last case; no initial states (None), window starts 0 and no simulation options (None)."""
    import jax

    from towjax.sweep.batch import parameters_batch

    n = len(task.configs)
    systems, errors = parameters_batch(entry.configuration, task.configs, task.seeds or None)
    valid = np.array([not e for e in errors], dtype=bool)
    if systems is None:
        return PreparedChunk(task, None, None, np.zeros(0), None, valid, errors, time.perf_counter() - t0)
    if task.shape > n:
        pad = np.concatenate([np.arange(n), np.full(task.shape - n, n - 1)])
        systems = jax.tree.map(lambda x: np.take(x, pad, axis=0), systems)
    window = np.zeros(task.shape)
    return PreparedChunk(task, systems, None, window, None, valid, errors, time.perf_counter() - t0)


# compiled programs of this process: (analysis, static options, settings, timeseries, structure) -> executable
_COMPILED: dict[Any, Any] = {}
_COMPILE_LOCK = threading.Lock()


def _place(systems: Any, y0s: Any, window_starts: np.ndarray) -> tuple[Any, ...]:
    """The chunk's arrays on this process's devices: with several (``jax_num_cpu_devices``, set by
    ``towjax``'s CLI to the number of cores), padded to a multiple of their count by repeating the
    last case and split along the case axis, so each device runs its share of the chunk in
    parallel (benchmarks/suite.py measures the gain); with one device, as they are."""
    import jax
    from jax.sharding import NamedSharding, PartitionSpec

    args = (systems, y0s, window_starts)
    mesh = _cases_mesh()
    if mesh is None:
        return args
    pad = -len(window_starts) % mesh.size
    if pad:
        args = jax.tree.map(lambda x: np.concatenate([x, np.repeat(x[-1:], pad, axis=0)]), args)
    return jax.device_put(args, NamedSharding(mesh, PartitionSpec("cases")))


def _cases_mesh() -> Any:
    """A one-axis ("cases") mesh over this process's devices, or None with a single device."""
    import jax
    from jax.sharding import Mesh

    devices = jax.devices()
    return Mesh(np.array(devices), ("cases",)) if len(devices) > 1 else None


def _timeseries(task: ChunkTask, options: Any) -> tuple[int, tuple[str, ...]] | None:
    """(stride in saved samples, channels) of the time series the task keeps, or None (also for
    an analysis of the parameters alone, which has no simulation options)."""
    if task.timeseries_channels is None or options is None:
        return None
    every = task.timeseries_every_s
    return (1 if every is None else int(round(every / options.save_dt)), tuple(task.timeseries_channels))


def _compiled(prep: PreparedChunk, args: tuple[Any, ...]) -> tuple[Any, float, bool]:
    import jax

    from towjax.sweep.cases import canonical_json

    task = prep.task
    analysis = ANALYSES[task.analysis]
    ts = _timeseries(task, prep.options)
    leaves = jax.tree.leaves(args)
    key = (
        task.analysis,
        task.precision,
        prep.options,
        canonical_json(task.settings),
        ts,
        jax.tree.structure((prep.systems, prep.y0s)),
        tuple((x.shape, x.dtype.str) for x in leaves),
        len(jax.devices()),
    )
    with _COMPILE_LOCK:
        if key in _COMPILED:
            return _COMPILED[key], 0.0, False
        t0 = time.perf_counter()
        batched = analysis.batched(prep.options, task.settings, ts)
        mesh = _cases_mesh() if analysis.split_over_devices else None
        if mesh is not None and analysis.independent_cases:
            from jax.sharding import PartitionSpec

            cases = PartitionSpec("cases")
            # check_vma off: diffrax starts its loops from constants that shard_map would type as
            # replicated; the cases are independent (``independent_cases``), so nothing mixes them
            batched = jax.shard_map(
                batched, mesh=mesh, in_specs=(cases, cases, cases), out_specs=cases, check_vma=False
            )
        import towjax.sweep.program_cache as program_cache

        if program_cache.cache_folder() is not None:  # the command's cache: the exported program
            module = registry.get(task.system).registering_module
            key_text = repr((task.system, key[:5], str(key[5]), key[6], key[7]))
            exe = program_cache.exported_program(key_text, batched, args, (module,))
        else:
            exe = jax.jit(batched).lower(*args).compile()
        _COMPILED[key] = exe
        return exe, time.perf_counter() - t0, True


def compute_chunk(prep: PreparedChunk) -> ChunkResult:
    """Run a prepared chunk with its group's compiled program; drop the padding; turn invalid
    cases into rows with status "invalid" and NaN results."""
    import jax

    task = prep.task
    n = len(task.configs)
    analysis = ANALYSES[task.analysis]
    worker = f"{socket.gethostname()}:{os.getpid()}"
    if prep.systems is None:
        columns: dict[str, np.ndarray] = {"status": np.array([STATUS_INVALID] * n, dtype=object)}
        from towjax.core import registry

        system_type = registry.get(task.system).system_type
        outputs = analysis.outputs(system_type, task.settings)
        columns.update({c: _no_value(c, u, np.zeros(n), np.ones(n, bool)) for c, u in outputs.items()})
        derived = {c: np.full(n, np.nan) for c in system_type.derived_columns}
        return ChunkResult(task.chunk, AnalysisOutput(columns, None), derived, prep.valid, prep.build_s, 0.0, 0.0,
                           False, worker)  # fmt: skip
    single = task.precision == "float32"
    inputs = (prep.systems, prep.y0s, prep.window_starts)
    if single:
        inputs = single_precision(inputs)
    # float32: traced, compiled and run with 64-bit mode off in this thread, so that no float64
    # constant (a Python or numpy float, diffrax's times) can promote the computation back
    with jax.enable_x64(False) if single else contextlib.nullcontext():
        args = _place(*inputs) if analysis.split_over_devices else inputs
        exe, compile_s, compiled = _compiled(prep, args)
        t0 = time.perf_counter()
        out = exe(*args)
        raw = {k: np.asarray(v)[:n] for k, v in jax.device_get(out).items()}
        if "ts" in raw:
            raw["ts"] = raw["ts"][0]
        systems = jax.tree.map(lambda x: x[:n], inputs[0])
        y0s = jax.tree.map(lambda x: x[:n], inputs[1])
        if analysis.retry is not None:
            raw = analysis.retry(raw, systems, y0s, inputs[2][:n], prep.options, _timeseries(task, prep.options))
        run_s = time.perf_counter() - t0
    if single:
        wide = sorted(k for k, v in raw.items() if np.issubdtype(v.dtype, np.floating) and v.dtype != np.float32)
        if wide:
            raise PrecisionError(f"system {task.system!r} cannot run in float32: its outputs {wide} came out "
                                 f"{raw[wide[0]].dtype}; run it with run.precision = \"float64\"")  # fmt: skip
    dtypes = {k: str(v.dtype) for k, v in raw.items()}
    systems = jax.tree.map(lambda x: x[:n], prep.systems)  # the inputs as given (float64) for the columns
    y0s = jax.tree.map(lambda x: x[:n], prep.y0s)
    output = analysis.finish(raw, systems)
    derived = derived_inputs(systems, y0s)
    if not prep.valid.all():
        bad = ~prep.valid
        output.columns["status"] = np.where(bad, STATUS_INVALID, output.columns["status"]).astype(object)
        for col, unit in analysis.outputs(type(systems), task.settings).items():
            if col in output.columns:
                output.columns[col] = _no_value(col, unit, output.columns[col], bad)
        for col in derived:
            derived[col] = np.where(bad, np.nan, derived[col])
    return ChunkResult(task.chunk, output, derived, prep.valid, prep.build_s, compile_s, run_s, compiled, worker,
                       dtypes)  # fmt: skip


class PrecisionError(ValueError):
    """A float32 sweep refused: a sample of its cases disagrees with float64 beyond
    ``run.float32_rtol`` (every disagreement named), or its system cannot run in float32. Raised
    before anything is written (a resumed directory keeps what it had)."""


def single_precision(tree: Any) -> Any:
    """``tree`` with its floating leaves as float32 and its 64-bit integers as int32 (numpy),
    the inputs of a float32 chunk; other leaves (booleans, PRNG key data) unchanged."""
    import jax

    def cast(x: Any) -> Any:
        if x is None:
            return None
        a = np.asarray(x)
        if np.issubdtype(a.dtype, np.floating):
            return a.astype(np.float32)
        if a.dtype == np.int64:
            if a.size and (a.max() > np.iinfo(np.int32).max or a.min() < np.iinfo(np.int32).min):
                raise PrecisionError(f"an integer input ({a.max()}) does not fit int32 for a float32 run")
            return a.astype(np.int32)
        if a.dtype == np.uint64:
            return a.astype(np.uint32)
        return a

    return jax.tree.map(cast, tree)


def _no_value(column: str, unit: str, values: np.ndarray, bad: np.ndarray) -> np.ndarray:
    """``values`` with the ``bad`` cases blanked: NaN for numbers, -1 for counts, None (null)
    for booleans, text and lists (the column types of ``store.arrow_type``)."""
    kind = arrow_type(column, unit)
    values = np.asarray(values)
    if kind == pa.int64():
        return np.where(bad, -1, values).astype(np.int64)
    if kind in (pa.bool_(), pa.string()) or pa.types.is_list(kind):
        out = values.astype(object)
        out[bad] = None
        return out
    return np.where(bad, np.nan, values.astype(float))


def run_chunk(task: ChunkTask) -> ChunkResult:
    """Prepare and compute one chunk: the unit of work of every backend (a Dask task). Turns on
    float64 first (a Dask worker process has not run the CLI that does)."""
    import os

    from towjax import CACHE_ENV, enable_x64, use_compilation_cache

    enable_x64()
    if os.environ.get(CACHE_ENV):  # a worker of a towjax command: the command's compilation cache
        use_compilation_cache()
    return compute_chunk(prepare_chunk(task))


# ---------------------------------------------------------------------------------------------
# progress
# ---------------------------------------------------------------------------------------------


class _Bar(tqdm):
    """tqdm with the rate (and so the time left) of ``Progress.rate``; no monitor thread."""

    monitor_interval = 0
    progress: Progress | None = None

    @property
    def format_dict(self) -> dict[str, Any]:
        d = super().format_dict
        if self.progress is not None:
            d["rate"] = self.progress.rate()
        return d


class _Lines:
    """A stream for tqdm off a terminal: each redraw (``\\r`` + line) becomes one line."""

    def __init__(self, stream: TextIO):
        self.stream = stream

    def write(self, s: str) -> int:
        text = s.replace("\r", "").rstrip()
        if text:
            self.stream.write(text + "\n")
        return len(s)

    def flush(self) -> None:
        self.stream.flush()


class Progress:
    """A tqdm progress bar on ``stream`` (stderr): cases done / total, cases/s, time left, statuses.

    Redrawn in place on a terminal (at most 10 times a second); elsewhere (logs, pipes) a line
    when it starts, at most one every ``log_interval_s`` seconds, and one at the end (the last
    line is drawn once, by ``close``). The rate counts from the end of the first chunk of this
    run, so compile time does not distort the estimate of the time left.
    """

    def __init__(self, total: int, done: int, stream: TextIO | None = None, log_interval_s: float = 10.0):
        self.total, self.done, self.start_done = total, done, done
        self.stream = stream if stream is not None else sys.stderr
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.t0 = time.perf_counter()
        self.t_first: float | None = None
        self.done_at_first = done
        self.counts: Counter[str] = Counter()
        if self.tty:
            fmt = "{desc} {percentage:3.0f}%|{bar:24}| {n_fmt}/{total_fmt} cases "
            fmt += "[{elapsed}<{remaining}, {rate_fmt}{postfix}]"
        else:
            fmt = "{desc} {n_fmt}/{total_fmt} cases ({percentage:.0f}%) | {rate_fmt} | "
            fmt += "{elapsed} elapsed, {remaining} left{postfix}"
        self.bar = _Bar(
            total=total,
            initial=done,
            desc="sweep",
            unit=" cases",
            bar_format=fmt,
            file=self.stream if self.tty else _Lines(self.stream),
            mininterval=0.1 if self.tty else log_interval_s,
            miniters=1,
            ascii=not self.tty,
            dynamic_ncols=self.tty,
            postfix="starting",
            disable=False,
            leave=True,
            delay=0,
        )
        self.bar.progress = self

    def rate(self) -> float | None:
        """Cases per second since the end of the first chunk (until a second one ends: since
        the start); None before the first chunk."""
        now = time.perf_counter()
        if self.t_first is not None and now > self.t_first and self.done > self.done_at_first:
            return (self.done - self.done_at_first) / (now - self.t_first)
        if self.done > self.start_done:
            return (self.done - self.start_done) / max(now - self.t0, 1e-9)
        return None

    def update(self, n: int, statuses: Counter[str]) -> None:
        self.done += n
        self.counts.update(statuses)
        if self.t_first is None:
            self.t_first, self.done_at_first = time.perf_counter(), self.done
        self.bar.set_postfix_str(", ".join(f"{k} {v}" for k, v in sorted(self.counts.items())), refresh=False)
        if self.done < self.total:
            self.bar.update(n)
        else:
            self.bar.n = self.done  # the final line is drawn once, by close()

    def close(self) -> None:
        self.bar.close()


# ---------------------------------------------------------------------------------------------
# backends
# ---------------------------------------------------------------------------------------------


def _run_local(tasks: list[ChunkTask]) -> Iterator[ChunkResult]:
    """In order, in this process; the next chunk is prepared in a helper thread meanwhile."""
    if not tasks:
        return
    with ThreadPoolExecutor(max_workers=1, thread_name_prefix="towjax-prepare") as pool:
        pending = pool.submit(prepare_chunk, tasks[0])
        for i in range(len(tasks)):
            prep = pending.result()
            if i + 1 < len(tasks):
                pending = pool.submit(prepare_chunk, tasks[i + 1])
            yield compute_chunk(prep)


def local_cluster_client(workers: int) -> Any:
    """A ``dask.distributed.Client`` on a new ``LocalCluster`` of ``workers`` processes started
    with spawn, one thread each (close it with ``client.close(); client.cluster.close()``)."""
    import logging

    import dask
    from dask.distributed import Client, LocalCluster

    dask.config.set({"distributed.worker.multiprocessing-method": "spawn"})
    cluster = LocalCluster(
        n_workers=workers,
        threads_per_worker=1,
        processes=True,
        dashboard_address=":0",  # a free port: never collide with another cluster's 8787
        silence_logs=logging.ERROR,
    )
    return Client(cluster)


def _run_dask(client: Any, tasks: list[ChunkTask], retries: int) -> Iterator[ChunkResult]:
    """Each chunk one task, at most ~2 per worker thread in flight; results as they finish."""
    from dask.distributed import as_completed

    if not tasks:
        return
    token = uuid.uuid4().hex[:8]
    nthreads = max(1, sum(client.nthreads().values()))
    window = max(2, 2 * nthreads)
    queue = list(reversed(tasks))

    def submit(task: ChunkTask) -> Any:
        return client.submit(run_chunk, task, key=f"towjax-chunk-{token}-{task.chunk:05d}", retries=retries,
                             pure=False)  # fmt: skip

    futures = as_completed([submit(queue.pop()) for _ in range(min(window, len(queue)))])
    for fut in futures:
        result = fut.result()
        fut.release()
        if queue:
            futures.add(submit(queue.pop()))
        yield result


# ---------------------------------------------------------------------------------------------
# the sweep
# ---------------------------------------------------------------------------------------------


@dataclass
class RunSummary:
    """Outcome of ``run_sweep``. ``status_counts`` counts the whole dataset (earlier runs
    included); ``compile_s`` lists the compile times [s] of each group (one per process that
    compiled it)."""

    results_dir: str
    n_cases: int
    n_chunks: int
    chunks_run: int
    chunks_skipped: int
    cases_run: int
    resumed: bool
    status_counts: dict[str, int]
    wall_s: float
    compile_s: dict[str, list[float]] = field(default_factory=dict)
    build_s: float = 0.0
    run_s: float = 0.0
    write_s: float = 0.0
    backend: str = "in-process"
    recomputed_damaged: list[str] = field(default_factory=list)  # damaged parts found and run again
    backends: list[str] = field(default_factory=list)  # the backends that wrote the directory's chunks
    precision: str = "float64"  # the precision the chunks of this run computed in ([run] precision)
    float32_check: dict[str, Any] | None = None  # a float32 run's agreement check (``float32_check``)

    @property
    def cases_per_s(self) -> float:
        return self.cases_run / self.wall_s if self.wall_s > 0 else math.nan

    @property
    def all_ok(self) -> bool:
        return set(self.status_counts) <= {"ok"}

    @property
    def all_measured(self) -> bool:
        """Every case ok or out_of_range (finite, its metrics kept; ``simulate.MEASURED_STATUSES``)."""
        return set(self.status_counts) <= {"ok", "out_of_range"}

    def as_dict(self) -> dict[str, Any]:
        d = {k: getattr(self, k) for k in self.__dataclass_fields__}
        d["cases_per_s"] = self.cases_per_s
        return d


class BackendError(Exception):
    """The Dask backend could not be started or reached (nothing has been written)."""


def _connect(scheduler: str | None, workers: int | None) -> Any:
    try:
        from dask.distributed import Client
    except ImportError as exc:
        raise BackendError(f"--scheduler and --workers need Dask (pip install 'towjax[dask]'): {exc}") from None
    try:
        return Client(scheduler, timeout="30s") if scheduler else local_cluster_client(int(workers or 1))
    except (OSError, TimeoutError, ValueError, RuntimeError) as exc:
        where = f"the Dask scheduler at {scheduler}" if scheduler else f"a local Dask cluster of {workers} workers"
        raise BackendError(f"cannot start or reach {where}: {exc}") from None


def _close(client: Any, workers: int | None) -> None:
    if client is None:
        return
    cluster = getattr(client, "cluster", None)
    client.close()
    if workers and cluster is not None:
        cluster.close()


def tasks_for(spec: SweepSpec, table: CaseTable, chunks: list[Chunk]) -> list[ChunkTask]:
    ts = spec.timeseries
    module = registry.get(spec.system).registering_module
    seeds = table.frame["seed"].to_numpy().tolist()
    return [
        ChunkTask(
            chunk=c.index,
            group=c.group,
            shape=c.shape,
            configs=tuple(table.configs[i] for i in c.case_indices),
            analysis=spec.analysis,
            settings=dict(spec.analysis_settings),
            timeseries_every_s=None if ts is None else ts.every_s,
            timeseries_channels=None if ts is None else tuple(ts.channels),
            seeds=tuple(int(seeds[i]) for i in c.case_indices),
            system=spec.system,
            system_module=module,
            precision=spec.precision,
        )
        for c in chunks
    ]


# ---------------------------------------------------------------------------------------------
# float32 sweeps: the agreement check
# ---------------------------------------------------------------------------------------------

# a metric's difference is measured against max(|float64 value|, FLOAT32_FLOOR x the largest
# |float64 value| of that metric over the check's cases): a value near zero among larger ones
# (a mean sway of 1e-4 m beside 10 m) is held to the metric's scale, not to its own size
FLOAT32_FLOOR = 1e-2
_MAX_NAMED_DISAGREEMENTS = 8


def check_sample(n_cases: int, k: int, groups: list[str]) -> list[int]:
    """The case indices of the float32 agreement check: ``k`` cases spread evenly over the
    design (first and last included), plus the first case of every structural group not yet
    among them (each group runs its own program)."""
    picked = sorted({int(round(x)) for x in np.linspace(0, n_cases - 1, min(k, n_cases))})
    have = {groups[i] for i in picked}
    for i, g in enumerate(groups):
        if g not in have:
            picked.append(i)
            have.add(g)
    return sorted(picked)


def float32_check(spec: SweepSpec, table: CaseTable, chunks: list[Chunk]) -> dict[str, Any]:
    """Run the ``check_sample`` of the sweep's own cases in float64 and in float32 (in this
    process, nothing written) and compare every output column but the solver's statistics:
    statuses, booleans and counts must be equal, numbers within ``spec.float32_rtol`` of the
    float64 value relative to max(|float64|, ``FLOAT32_FLOOR`` x the metric's largest |float64|
    over the sample); NaN matches only NaN. Raises ``PrecisionError`` naming each disagreement
    (metric, case, both values); returns the check's record (cases, worst relative difference
    per metric, times). The float32 run of each group has the group's chunk shape, so its
    compiled program is the one the rest of the sweep then reuses."""
    from towjax.sweep.analyses import RERUN_COLUMN, SOLVER_COLUMNS

    t0 = time.perf_counter()
    groups = table.frame["group"].tolist()
    sample = check_sample(len(groups), spec.float32_check_cases, groups)
    shape_of = {c.group: c.shape for c in chunks}
    (template,) = tasks_for(spec, table, [chunks[0]])
    seeds = table.frame["seed"].to_numpy().tolist()
    ids = table.frame["case_id"].tolist()
    by_group: dict[str, list[int]] = {}
    for i in sample:
        by_group.setdefault(groups[i], []).append(i)
    results: dict[str, list[tuple[list[int], ChunkResult, ChunkResult]]] = {}
    for g, idx in by_group.items():
        common = {"group": g, "configs": tuple(table.configs[i] for i in idx),
                  "seeds": tuple(int(seeds[i]) for i in idx)}  # fmt: skip
        t64 = dataclasses.replace(template, chunk=-1, shape=len(idx), precision="float64", **common)
        t32 = dataclasses.replace(template, chunk=-1, shape=max(len(idx), shape_of[g]), precision="float32", **common)
        results.setdefault(g, []).append((idx, compute_chunk(prepare_chunk(t64)), compute_chunk(prepare_chunk(t32))))
    skip = set(SOLVER_COLUMNS) | {RERUN_COLUMN[0]}
    problems: list[tuple[float, str]] = []
    worst: dict[str, float] = {}
    rtol = spec.float32_rtol
    for runs in results.values():
        for idx, r64, r32 in runs:
            c64, c32 = r64.output.columns, r32.output.columns
            for col in c64:
                if col in skip:
                    continue
                a, b = np.asarray(c64[col]), np.asarray(c32[col])
                numeric = a.dtype.kind == "f"
                if numeric:
                    a, b = a.astype(float), b.astype(float)
                    finite = np.isfinite(a)
                    scale = FLOAT32_FLOOR * (np.max(np.abs(a[finite])) if finite.any() else 0.0)
                    ref = np.maximum(np.abs(a), scale)
                    with np.errstate(divide="ignore", invalid="ignore"):
                        rel = np.where(a == b, 0.0, np.abs(b - a) / ref)
                    same_nan = np.isnan(a) & np.isnan(b)
                    rel = np.where(same_nan, 0.0, np.where(np.isnan(a) | np.isnan(b), np.inf, rel))
                    worst[col] = max(worst.get(col, 0.0), float(np.max(rel)))
                    bad = rel > rtol
                else:
                    rel = np.zeros(len(a))
                    bad = np.array([x != y for x, y in zip(a.tolist(), b.tolist(), strict=True)])
                for j in np.flatnonzero(bad):
                    i = idx[j]
                    inputs = ", ".join(f"{p} = {v!r}" for p, v in spec.case_overrides[i].items()) or "the base case"
                    how = (f"relative difference {rel[j]:.3g} > run.float32_rtol = {rtol:g}" if numeric
                           else "not equal")  # fmt: skip
                    problems.append((float(rel[j]) if numeric else math.inf,
                                     f"{col} of case {i} (case_id {ids[i]}; {inputs}): float64 {a[j]!r}, "
                                     f"float32 {b[j]!r} ({how})"))  # fmt: skip
    if problems:
        problems.sort(key=lambda x: -x[0])
        lines = [m for _, m in problems[:_MAX_NAMED_DISAGREEMENTS]]
        if len(problems) > _MAX_NAMED_DISAGREEMENTS:
            lines.append(f"... and {len(problems) - _MAX_NAMED_DISAGREEMENTS} more")
        raise PrecisionError(
            f"run.precision = \"float32\" refused: {len(problems)} output(s) of the {len(sample)} check cases "
            f"differ from float64 beyond run.float32_rtol = {rtol:g} (nothing was written):\n  " + "\n  ".join(lines)
            + "\nrun in float64, or raise run.float32_rtol if that difference is acceptable"
        )
    return {
        "cases": sample,
        "rtol": rtol,
        "floor": FLOAT32_FLOOR,
        "max_relative_difference": dict(sorted(worst.items())),
        "check_s": time.perf_counter() - t0,  # its compiles included (the float32 ones serve the sweep)
        "compile_s": {"float64": sum(r64.compile_s for runs in results.values() for _, r64, _ in runs),
                      "float32": sum(r32.compile_s for runs in results.values() for _, _, r32 in runs)},  # fmt: skip
    }


def run_sweep(
    spec: SweepSpec,
    results_dir: str | os.PathLike[str],
    *,
    resume: bool = False,
    scheduler: str | None = None,
    workers: int | None = None,
    client: Any = None,
    progress: bool | TextIO = True,
    retries: int = 2,
    on_chunk: Callable[[ChunkResult], None] | None = None,
) -> RunSummary:
    """Run (or resume) ``spec`` into ``results_dir`` and return the summary.

    An existing directory made by the same sweep file is resumed (its complete chunks are
    skipped); ``resume=True`` insists on one. Backend: in-process unless ``client`` (a Dask
    Client), ``scheduler`` (its address) or ``workers`` (a local cluster) is given. ``progress``
    True draws a bar on stderr, or give a stream, or False. Raises ``store.StoreError`` when
    the directory belongs to something else.
    """
    t0 = time.perf_counter()
    table = build_table(spec)
    chunks = plan_chunks(table, spec.chunk_size)
    store, resumed = Store.open(results_dir, spec, table, chunks, resume=resume)
    try:
        return _run_opened(spec, store, resumed, table, chunks, t0, scheduler, workers, client, progress, retries,
                           on_chunk)  # fmt: skip
    finally:
        store.close()


def _run_opened(spec, store, resumed, table, chunks, t0, scheduler, workers, client, progress, retries, on_chunk):
    """``run_sweep`` once the results directory is open and locked."""
    results_dir = store.root
    done = store.completed()
    for problem in store.damaged:
        print(f"towjax: {results_dir}: {problem}; recomputing that chunk", file=sys.stderr)
    todo = [c for c in chunks if c.index not in done]
    tasks = tasks_for(spec, table, todo)
    by_index = {c.index: c for c in chunks}
    n_done_cases = sum(len(by_index[i].case_indices) for i in done)
    check = None
    if spec.precision == "float32" and tasks:  # before any file or worker: a refusal leaves nothing new
        try:
            check = float32_check(spec, table, chunks)
        except PrecisionError:
            if not resumed:
                store.discard_new()
            raise

    own_client = None
    mesh = _cases_mesh()
    if not ANALYSES[spec.analysis].split_over_devices:
        mesh = None
    backend = "in-process" if mesh is None else f"in-process (each chunk split over {mesh.size} CPU devices)"
    if client is None and (scheduler or workers) and tasks:
        own_client = _connect(scheduler, workers)
        client = own_client
    if not resumed:
        try:
            store.create()
        except BaseException:
            _close(own_client, workers)
            raise
    if client is not None:
        backend = f"dask ({sum(client.nthreads().values())} worker threads)"
        results = _run_dask(client, tasks, retries)
    else:
        results = _run_local(tasks)

    bar = None
    if progress and tasks:
        bar = Progress(len(table.frame), n_done_cases, stream=None if progress is True else progress)
    summary = RunSummary(str(results_dir), len(table.frame), len(chunks), 0, len(done), 0, resumed, {}, 0.0,
                         backend=backend, recomputed_damaged=list(store.damaged), precision=spec.precision,
                         float32_check=check)  # fmt: skip
    try:
        for res in results:
            chunk = by_index[res.chunk]
            tw = time.perf_counter()
            cases_tbl = store.cases_frame(chunk, res.output, res.derived)
            ts_tbl = store.timeseries_frame(chunk, res.output, res.valid)
            statuses = Counter(res.output.columns["status"].tolist())
            info = {
                "status_counts": dict(statuses),
                "backend": backend,
                "worker": res.worker,
                "build_s": res.build_s,
                "compile_s": res.compile_s,
                "run_s": res.run_s,
                "precision": spec.precision,
            }
            store.write_chunk(chunk, cases_tbl, ts_tbl, info)
            summary.write_s += time.perf_counter() - tw
            summary.chunks_run += 1
            summary.cases_run += len(chunk.case_indices)
            summary.build_s += res.build_s
            summary.run_s += res.run_s
            if res.compiled:
                summary.compile_s.setdefault(chunk.group, []).append(res.compile_s)
            if bar is not None:
                bar.update(len(chunk.case_indices), statuses)
            if on_chunk is not None:
                on_chunk(res)
    finally:
        if bar is not None:
            bar.close()
        _close(own_client, workers)
    summary.status_counts = dict(sorted(store.status_counts().items()))
    summary.backends = store.backends()
    if len({b.split(" (")[0] for b in summary.backends}) > 1:
        print(f"towjax: warning: {results_dir} holds chunks computed by {' and '.join(summary.backends)}; their "
              "results agree to round-off (about 1e-12), not bitwise", file=sys.stderr)  # fmt: skip
    summary.wall_s = time.perf_counter() - t0
    store.write_summary(
        {
            **summary.as_dict(),
            "complete": sum(summary.status_counts.values()) == summary.n_cases,
            "groups": table.groups,
        }
    )
    return summary


__all__ = [
    "ChunkResult",
    "ChunkTask",
    "PrecisionError",
    "Progress",
    "RunSummary",
    "compute_chunk",
    "float32_check",
    "local_cluster_client",
    "prepare_chunk",
    "run_chunk",
    "run_sweep",
]
