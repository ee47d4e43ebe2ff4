"""The results store: a directory of parquet files, written chunk by chunk, safe against a kill.

Layout of ``RESULTS_DIR``::

    manifest.json                 what made the directory: sweep fingerprint, package version,
                                  chunk plan; a rerun of a different sweep file is refused
    sweep.toml                    the sweep file's text
    cases/part-00000.parquet      one row per case (see ``towjax.sweep.cases`` and ``analyses``)
    timeseries/part-00000.parquet only when [output] timeseries is set: long format, one row
                                  per case and saved time (case_index, case_id, t_s, X1_m, ...)
    _chunks/part-00000.json       completion marker of chunk 0 (its case ids, files, timings)
    summary.json                  counts per status, written when the run ends

Every file is written by ``towjax.io.atomic_write``: to a hidden temporary file beside its
final name (``.part-...tmp``), flushed to disk, and renamed into place, so a file under its
final name is always complete (a kill or a full disk leaves at most a temporary file, removed
on the next run; the readers here take only ``part-*.parquet``, read as one
``pyarrow.dataset``). A chunk counts as done only once its marker
exists, and the marker is written after its parquet files, so a resumed run redoes exactly
the chunks without one and the final dataset is the same as an uninterrupted run's.

Integrity: each marker records the size and the SHA-256 of every part file of its chunk (and
the SHA-256 of its own other fields, ``marker_sha256``); a
resumed run recomputes (and names, ``Store.damaged``) every chunk whose files are missing or
do not match, so a flipped bit or a truncated or unreadable part is never kept, and
``verify`` (``towjax verify RESULTS_DIR``) checks a whole directory the same way. A run holds
an exclusive lock (``fcntl.flock`` on ``RESULTS_DIR/.towjax.lock``) from opening the directory
to its end, so a second run into the same directory is refused while the first runs.

Every parquet file carries, under the schema metadata key ``towjax`` (JSON): the sweep file's
text and fingerprint, the package version, the conventions (units, axes, wave direction), the
unit of every column, the scenario path of every input column and the structural groups.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
from collections import Counter
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.dataset as ds
import pyarrow.parquet as pq

from towjax.core import registry
from towjax.io import atomic_write
from towjax.io import json_safe as _json_safe
from towjax.io import write_text as _write_text
from towjax.sweep.analyses import ANALYSES, AnalysisOutput, channel_columns
from towjax.sweep.cases import CaseTable, Chunk, canonical_json
from towjax.sweep.spec import SweepSpec

FORMAT = "towjax-sweep-results/1"
METADATA_KEY = b"towjax"

CONVENTIONS: dict[str, str] = {
    "units": "SI, except angles in degrees, angular rates in deg/s and tensions in kN; every column name "
    "ends with its unit, ratios (_over_L1, _over_L2) and coefficients are dimensionless; the unit of each "
    "column is under 'columns'",
    "axes": "earth X north, Y east; ship x forward, y starboard; psi from X clockwise; beta=-atan(v/u)",
    "wave_direction": "waves and current: the direction they travel to, measured like psi (from X north, "
    "clockwise); waves coming from the west have heading 90 deg",
    "status": "ok | out_of_range | max_steps | nan | failed | diverged | invalid; metrics are NaN unless status "
    "is ok or out_of_range (finite, but beyond the system's working range)",
    "case_id": "first 16 hex digits of sha256 of the canonical JSON of the resolved scenario and seed",
}


LOCK_NAME = ".towjax.lock"


def file_sha256(path: Path) -> str:
    """Hex SHA-256 of a file's bytes (read in 1 MiB blocks)."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _lock(root: Path) -> Any:
    """An exclusive, non-blocking ``flock`` on ``root/.towjax.lock`` (the open file, to keep
    until the run ends); StoreError if another run holds it."""
    import fcntl

    fh = open(root / LOCK_NAME, "a+")  # noqa: SIM115  (held for the run, closed by Store.close)
    try:
        fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        fh.close()
        raise StoreError(f"{str(root)!r} is in use by another towjax run (its lock {LOCK_NAME} is held); wait for "
                         "it to end or choose another directory") from None  # fmt: skip
    return fh


# the key of a marker's own checksum (of the rest of the marker): a changed field of a marker
# (a timing, its backend) is damage too; markers without it (older runs) are read as they are
MARKER_CHECKSUM = "marker_sha256"
# the keys of a marker written before it had its checksum
_UNCHECKED_MARKER_KEYS = frozenset({"chunk", "group", "shape", "case_ids", "bytes", "sha256", "status_counts",
                                    "backend", "worker", "build_s", "compile_s", "run_s"})  # fmt: skip


def marker_sha256(marker: dict[str, Any]) -> str:
    """Hex SHA-256 of a marker's canonical JSON (sorted keys), its own checksum left out."""
    rest = {k: v for k, v in marker.items() if k != MARKER_CHECKSUM}
    return hashlib.sha256(json.dumps(rest, sort_keys=True).encode()).hexdigest()


def read_marker(path: Path) -> dict[str, Any] | str:
    """The completion marker at ``path`` (a JSON object), or why it cannot be one: unreadable, not
    JSON, JSON of another shape (``case_ids`` not a list, ``bytes`` or ``sha256`` not tables;
    issue 30's fuzzing: a marker holding ``[]`` ended ``towjax verify`` in a traceback), or a
    marker that does not match its own checksum (``MARKER_CHECKSUM``)."""
    name = f"_chunks/{path.name}"
    try:
        info = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return f"{name} is unreadable"
    if not isinstance(info, dict):
        return f"{name} is not a completion marker (a JSON {type(info).__name__}, not an object)"
    for key, kind in (("case_ids", list), ("bytes", dict), ("sha256", dict)):
        if key in info and not isinstance(info[key], kind):
            return f"{name} is not a completion marker ({key} is {info[key]!r}, not a {kind.__name__})"
    if MARKER_CHECKSUM in info and info[MARKER_CHECKSUM] != marker_sha256(info):
        return f"{name} does not match its own checksum (damaged)"
    strange = sorted(set(info) - _UNCHECKED_MARKER_KEYS) if MARKER_CHECKSUM not in info else []
    if strange:  # e.g. the checksum's own key changed
        return f"{name} is damaged (no {MARKER_CHECKSUM}, and keys no marker has: {strange})"
    return info


def chunk_problem(root: Path, name: str, info: dict[str, Any], subs: Iterable[str]) -> str | None:
    """Why the files of chunk ``name`` do not match its marker ``info`` (None when they do): a
    missing file, another size, or another SHA-256 (a damaged or substituted part)."""
    for sub in subs:
        path = root / sub / f"{name}.parquet"
        if not path.exists():
            return f"{sub}/{name}.parquet is missing"
        size, want = path.stat().st_size, info.get("bytes", {}).get(sub)
        if size != want:
            return f"{sub}/{name}.parquet has {size} bytes, its marker says {want}"
        digest = info.get("sha256", {}).get(sub)
        if digest is None:
            return f"{sub}/{name}.parquet has no checksum in its marker"
        if file_sha256(path) != digest:
            return f"{sub}/{name}.parquet does not match its checksum (damaged)"
    return None


def arrow_type(column: str, unit: str) -> pa.DataType:
    """Parquet type of an analysis output column from its unit: 'bool' -> boolean (null where a
    case has no value), 'count' and solver step counts -> int64, 'text' -> string, 'list[UNIT]'
    -> a list of float64 per case (e.g. a loss history; null where a case has none), else
    float64."""
    if unit.startswith("list["):
        return pa.list_(pa.float64())
    if unit == "bool":
        return pa.bool_()
    if unit == "count" or column.startswith("num_"):
        return pa.int64()
    if unit == "text":
        return pa.string()
    return pa.float64()


class StoreError(Exception):
    """The directory cannot take this run (made by another sweep, not a results directory, ...)."""


# ---------------------------------------------------------------------------------------------
# the store
# ---------------------------------------------------------------------------------------------


def _plan_digest(chunks: Iterable[Chunk], table: CaseTable) -> str:
    import hashlib

    ids = table.frame["case_id"].tolist()
    plan = [[c.index, c.group, c.shape, [ids[i] for i in c.case_indices]] for c in chunks]
    return hashlib.sha256(canonical_json(plan).encode()).hexdigest()


class Store:
    """A results directory opened for one run of one sweep (see module docstring)."""

    def __init__(self, root: Path, spec: SweepSpec, table: CaseTable, chunks: list[Chunk]):
        self.root = root
        self.spec = spec
        self.table = table
        self.chunks = chunks
        self.analysis = ANALYSES[spec.analysis]
        from towjax.core import registry

        self.system_type = registry.get(spec.system).system_type
        self.derived_columns = {c: (col.unit, col.description) for c, col in self.system_type.derived_columns.items()}
        self.channel_columns = channel_columns(self.system_type)
        self.outputs = dict(self.analysis.outputs(self.system_type, spec.analysis_settings))
        self.cases_schema, self.timeseries_schema = self._schemas()
        self.damaged: list[str] = []  # chunks found with a marker whose files do not match it
        self._lock_file: Any = None
        self._made_root = False
        self._made_lock = False

    def close(self) -> None:
        """Release the directory's lock (the end of the run)."""
        if self._lock_file is not None:
            with contextlib.suppress(OSError):
                self._lock_file.close()
            self._lock_file = None

    def discard_new(self) -> None:
        """Undo ``open`` of a run refused before ``create`` (a float32 sweep whose agreement check
        failed): release the lock and remove the lock file and the directory this open made, so
        the refused run leaves nothing behind."""
        self.close()
        if self._made_lock:
            with contextlib.suppress(OSError):
                (self.root / LOCK_NAME).unlink()
        if self._made_root:
            with contextlib.suppress(OSError):
                self.root.rmdir()

    def __enter__(self) -> Store:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    # -- opening --------------------------------------------------------------------------
    @classmethod
    def open(
        cls, root: str | os.PathLike[str], spec: SweepSpec, table: CaseTable, chunks: list[Chunk], *, resume: bool
    ) -> tuple[Store, bool]:
        """Open ``root`` for this sweep; returns (store, resumed). An existing results directory
        must have been made by the same sweep file (same fingerprint, package version and chunk
        plan) and is resumed; otherwise ``root`` must be new or empty, and nothing is written
        until ``create()``. ``resume=True`` requires an existing run. The directory (made if
        new) is locked for the run (``close`` releases it); a refused open leaves nothing."""
        root = Path(root)
        if root.exists() and not root.is_dir():
            raise StoreError(f"{str(root)!r} exists and is not a directory")
        made = not root.exists()
        if made and resume:
            raise StoreError(f"nothing to resume: {str(root)!r} does not exist")
        try:
            root.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise StoreError(f"cannot create the results directory {str(root)!r}: {exc.strerror or exc}") from None
        had_lock = (root / LOCK_NAME).exists()
        lock = _lock(root)
        try:
            store, resumed = cls._open_locked(root, spec, table, chunks, resume=resume)
        except BaseException:
            lock.close()
            # leave nothing behind for a refused run: the lock file it made, and the directory
            # if it made that too (a folder of the user's that holds no results keeps its contents)
            if not had_lock:
                with contextlib.suppress(OSError):
                    (root / LOCK_NAME).unlink()
            if made:
                with contextlib.suppress(OSError):
                    root.rmdir()
            raise
        store._lock_file, store._made_root = lock, made
        store._made_lock = not had_lock
        return store, resumed

    @classmethod
    def _open_locked(
        cls, root: Path, spec: SweepSpec, table: CaseTable, chunks: list[Chunk], *, resume: bool
    ) -> tuple[Store, bool]:
        from towjax import __version__

        manifest_path = root / "manifest.json"
        digest = _plan_digest(chunks, table)
        if manifest_path.exists():
            try:
                manifest = json.loads(manifest_path.read_text(encoding="utf-8"))
            except (OSError, ValueError) as exc:
                raise StoreError(f"cannot read {str(manifest_path)!r}: {exc}") from None
            if manifest.get("format") != FORMAT:
                raise StoreError(f"{str(root)!r} is not a towjax sweep results directory (format "
                                 f"{manifest.get('format')!r})")  # fmt: skip
            if manifest.get("sweep_fingerprint") != spec.fingerprint:
                raise StoreError(
                    f"{str(root)!r} was made by a different sweep file ({manifest.get('sweep_source')!r}, "
                    f"sha256 {str(manifest.get('sweep_fingerprint'))[:12]}...; this one is {spec.source!r}, "
                    f"sha256 {spec.fingerprint[:12]}...); refusing to mix their results: choose another -o "
                    "directory or remove this one"
                )
            if manifest.get("towjax_version") != __version__:
                raise StoreError(f"{str(root)!r} was made by towjax {manifest.get('towjax_version')}, this is "
                                 f"{__version__}; refusing to mix results of two versions")  # fmt: skip
            if manifest.get("plan_digest") != digest:
                raise StoreError(
                    f"{str(root)!r} was started with chunk size {manifest.get('chunk_size')}, not "
                    f"{spec.chunk_size}; resume with --chunk-size {manifest.get('chunk_size')} (the chunk files "
                    "depend on it, and the results too, at round-off: bitwise equality holds for one chunk size)"
                )
            store = cls(root, spec, table, chunks)
            store._remove_temporaries()
            if not (root / "sweep.toml").exists():
                atomic_write(root / "sweep.toml", _write_text(spec.text))
            return store, True
        if resume:
            raise StoreError(f"nothing to resume: {str(root)!r} holds no sweep results (no manifest.json)")
        if any(p.name != LOCK_NAME for p in root.iterdir()):
            raise StoreError(f"{str(root)!r} is not empty and holds no sweep results; choose an empty or new "
                             "directory")  # fmt: skip
        return cls(root, spec, table, chunks), False

    def create(self) -> None:
        """Make the directory of a new run: its manifest, then a copy of the sweep file."""
        from towjax import __version__

        root, spec, table, chunks = self.root, self.spec, self.table, self.chunks
        root.mkdir(parents=True, exist_ok=True)
        manifest = {
            "format": FORMAT,
            "towjax_version": __version__,
            "sweep_source": spec.source,
            "sweep_name": spec.name,
            "sweep_fingerprint": spec.fingerprint,
            "n_cases": len(table.frame),
            "chunk_size": spec.chunk_size,
            "n_chunks": len(chunks),
            "plan_digest": _plan_digest(chunks, table),
            "groups": table.groups,
        }
        atomic_write(root / "manifest.json", _write_text(json.dumps(manifest, indent=1) + "\n"))
        atomic_write(root / "sweep.toml", _write_text(spec.text))

    def _remove_temporaries(self) -> None:
        for d in (self.root, self.root / "cases", self.root / "timeseries", self.root / "_chunks"):
            if d.is_dir():
                for p in d.glob(".*.tmp"):
                    with contextlib.suppress(OSError):
                        p.unlink()

    # -- schemas and metadata -------------------------------------------------------------
    def metadata(self, table_name: str) -> dict[str, Any]:
        from towjax import __version__

        spec = self.spec
        columns = dict(self.table.units)
        columns.update({c: u for c, (u, _) in self.derived_columns.items()})
        columns["status"] = "text"
        columns.update(self.outputs)
        if table_name == "timeseries":
            columns = {"case_index": "-", "case_id": "text", "t_s": "s"}
            columns.update({col: unit for col, _, unit in self.channel_columns.values()})
        return {
            "format": FORMAT,
            "table": table_name,
            "towjax_version": __version__,
            "sweep": {
                "name": spec.name,
                "description": spec.description,
                "source": Path(spec.source).name,
                "fingerprint": spec.fingerprint,
                "text": spec.text,
                "base_file": spec.base_file,
                "base_text": spec.base_text,
                "design": spec.design_summary(),
                "n_cases": spec.n_cases,
            },
            "analysis": {
                "kind": spec.analysis,
                "settings": spec.analysis_settings,
                "description": self.analysis.description,
            },
            "conventions": {**CONVENTIONS, **registry.get(spec.system).outputs.conventions},
            "columns": columns,
            "input_paths": self.table.paths,
            "axis_columns": [c for c, p in self.table.paths.items() if p in spec.axis_paths],
            "derived_columns": {c: d for c, (_, d) in self.derived_columns.items()},
            "system": spec.system,
            "groups": self.table.groups,
            "precision": spec.precision,  # [run] precision: what the metrics were computed in
        }

    def _schemas(self) -> tuple[pa.Schema, pa.Schema | None]:
        inputs = pa.Schema.from_pandas(self.table.frame, preserve_index=False)
        fields = list(inputs)
        fields += [pa.field(c, pa.float64()) for c in self.derived_columns]
        fields.append(pa.field("status", pa.string()))
        for col, unit in self.outputs.items():
            fields.append(pa.field(col, arrow_type(col, unit)))
        meta = {METADATA_KEY: json.dumps(_json_safe(self.metadata("cases")), default=str).encode()}
        cases = pa.schema(fields, metadata=meta)
        ts = None
        if self.spec.timeseries is not None:
            tfields = [pa.field("case_index", pa.int64()), pa.field("case_id", pa.string()),
                       pa.field("t_s", pa.float64())]  # fmt: skip
            tfields += [pa.field(self.channel_columns[c][0], pa.float64()) for c in self.spec.timeseries.channels]
            tmeta = {METADATA_KEY: json.dumps(_json_safe(self.metadata("timeseries")), default=str).encode()}
            ts = pa.schema(tfields, metadata=tmeta)
        return cases, ts

    # -- chunks ---------------------------------------------------------------------------
    @staticmethod
    def part_name(index: int) -> str:
        return f"part-{index:05d}"

    def completed(self) -> set[int]:
        """Chunks whose marker exists, names the planned case ids and whose files match the sizes
        and SHA-256 it records; a chunk with a marker whose files do not match is listed in
        ``damaged`` (file and reason) and, like one without a marker, is run again."""
        done: set[int] = set()
        self.damaged = []
        ids = self.table.frame["case_id"].tolist()
        subs = ["cases"] + (["timeseries"] if self.spec.timeseries is not None else [])
        for chunk in self.chunks:
            name = self.part_name(chunk.index)
            marker = self.root / "_chunks" / f"{name}.json"
            if not marker.exists():
                continue
            info = read_marker(marker)
            if isinstance(info, str):
                self.damaged.append(info)
                continue
            if info.get("case_ids") != [ids[i] for i in chunk.case_indices]:
                self.damaged.append(f"_chunks/{name}.json names other cases than planned")
                continue
            problem = chunk_problem(self.root, name, info, subs)
            if problem is None:
                done.add(chunk.index)
            else:
                self.damaged.append(problem)
        return done

    def cases_frame(self, chunk: Chunk, output: AnalysisOutput, derived: dict[str, np.ndarray]) -> pa.Table:
        rows = self.table.frame.iloc[list(chunk.case_indices)].reset_index(drop=True)
        data = {c: rows[c] for c in rows.columns}
        data.update({c: derived[c] for c in self.derived_columns})
        data.update(output.columns)
        df = pd.DataFrame(data)
        return pa.Table.from_pandas(df, schema=self.cases_schema, preserve_index=False)

    def timeseries_frame(self, chunk: Chunk, output: AnalysisOutput, keep: np.ndarray) -> pa.Table | None:
        if self.timeseries_schema is None or output.timeseries is None:
            return None
        t, chans = output.timeseries
        idx = np.asarray(chunk.case_indices)[keep]
        ids = self.table.frame["case_id"].to_numpy()[idx]
        n_t = len(t)
        data: dict[str, Any] = {
            "case_index": np.repeat(idx.astype(np.int64), n_t),
            "case_id": np.repeat(ids.astype(object), n_t),
            "t_s": np.tile(t, len(idx)),
        }
        for c in self.spec.timeseries.channels if self.spec.timeseries else ():
            col = self.channel_columns[c][0]
            data[col] = np.asarray(chans[col])[keep].reshape(-1)
        return pa.Table.from_pandas(pd.DataFrame(data), schema=self.timeseries_schema, preserve_index=False)

    def write_chunk(self, chunk: Chunk, cases: pa.Table, timeseries: pa.Table | None, info: dict[str, Any]) -> None:
        """Write the chunk's parquet files, then its marker (each atomically)."""
        name = self.part_name(chunk.index)
        sizes: dict[str, int] = {}
        digests: dict[str, str] = {}
        targets = [("cases", cases)]
        if self.timeseries_schema is not None:
            if timeseries is None:
                timeseries = self.timeseries_schema.empty_table()
            targets.append(("timeseries", timeseries))
        for sub, tbl in targets:
            path = self.root / sub / f"{name}.parquet"
            atomic_write(path, lambda tmp, tbl=tbl: pq.write_table(tbl, tmp))
            sizes[sub] = path.stat().st_size
            digests[sub] = file_sha256(path)
        ids = self.table.frame["case_id"].tolist()
        marker = {
            "chunk": chunk.index,
            "group": chunk.group,
            "shape": chunk.shape,
            "case_ids": [ids[i] for i in chunk.case_indices],
            "bytes": sizes,
            "sha256": digests,
            **info,
        }
        marker = _json_safe(marker)
        marker[MARKER_CHECKSUM] = marker_sha256(marker)
        atomic_write(self.root / "_chunks" / f"{name}.json", _write_text(json.dumps(marker) + "\n"))

    def backends(self) -> list[str]:
        """The backends recorded in the chunk markers (sorted, each once)."""
        found: set[str] = set()
        for marker in sorted((self.root / "_chunks").glob("part-*.json")):
            info = read_marker(marker)
            if isinstance(info, dict):
                found.add(str(info.get("backend", "unrecorded")))
        return sorted(found)

    def status_counts(self) -> Counter[str]:
        counts: Counter[str] = Counter()
        data = _dataset(self.root / "cases")
        if data is not None:
            counts.update(data.to_table(columns=["status"]).column("status").to_pylist())
        return counts

    def write_summary(self, summary: dict[str, Any]) -> None:
        atomic_write(self.root / "summary.json", _write_text(json.dumps(_json_safe(summary), indent=1) + "\n"))


# ---------------------------------------------------------------------------------------------
# verifying
# ---------------------------------------------------------------------------------------------


def verify(root: str | os.PathLike[str]) -> dict[str, Any]:
    """Check a results directory against its own records, reading but never writing: every
    chunk of the manifest's plan has a marker, and every part file its marker names has the
    recorded size and SHA-256; part files without a marker are listed. Returns
    ``{"n_chunks", "ok_chunks", "problems": [text, ...], "complete": bool}``; StoreError if
    ``root`` is not a sweep results directory."""
    root = Path(root)
    manifest_path = root / "manifest.json"
    try:
        manifest = json.loads(manifest_path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise StoreError(f"{str(root)!r} is not a towjax sweep results directory (no manifest.json)") from None
    except (OSError, ValueError) as exc:
        raise StoreError(f"cannot read {str(manifest_path)!r}: {exc}") from None
    if manifest.get("format") != FORMAT:
        raise StoreError(f"{str(root)!r} is not a towjax sweep results directory (format {manifest.get('format')!r})")
    n_chunks = int(manifest.get("n_chunks", 0))
    problems: list[str] = []
    ok = 0
    marked: set[str] = set()
    for k in range(n_chunks):
        name = Store.part_name(k)
        marker = root / "_chunks" / f"{name}.json"
        if not marker.exists():
            problems.append(f"chunk {k} was not computed (no _chunks/{name}.json)")
            continue
        info = read_marker(marker)
        if isinstance(info, str):
            problems.append(info)
            continue
        if info.get("chunk", k) != k:  # a whole chunk's files and marker swapped with another's (issue 30)
            problems.append(f"_chunks/{name}.json is the marker of chunk {info.get('chunk')!r}, not of chunk {k}")
            continue
        subs = sorted(info.get("bytes", {})) or ["cases"]
        marked.update(f"{sub}/{name}.parquet" for sub in subs)
        problem = chunk_problem(root, name, info, subs)
        if problem is None:
            ok += 1
        else:
            problems.append(problem)
    for sub in ("cases", "timeseries"):
        for part in _parts(root / sub):
            rel = f"{sub}/{Path(part).name}"
            if rel not in marked:
                problems.append(f"{rel} has no completion marker (an interrupted chunk; --resume recomputes it)")
    return {"n_chunks": n_chunks, "ok_chunks": ok, "problems": problems, "complete": ok == n_chunks and not problems}


# ---------------------------------------------------------------------------------------------
# reading
# ---------------------------------------------------------------------------------------------


def _parts(directory: Path) -> list[str]:
    """The complete part files of ``directory``, by name (temporary files start with '.')."""
    return [str(p) for p in sorted(directory.glob("part-*.parquet"))] if directory.is_dir() else []


def _dataset(directory: Path) -> ds.Dataset | None:
    """A ``pyarrow.dataset`` over the part files of ``directory`` (schema of the first part,
    metadata included), or None when there are none."""
    parts = _parts(directory)
    return ds.dataset(parts, format="parquet") if parts else None


def _read_parts(directory: Path) -> pd.DataFrame | None:
    data = _dataset(directory)
    return None if data is None else data.to_table().to_pandas()


def read_cases(root: str | os.PathLike[str]) -> pd.DataFrame:
    """The ``cases`` table of a results directory, rows sorted by ``case_index``; FileNotFoundError
    when the directory holds no case files."""
    df = _read_parts(Path(root) / "cases")
    if df is None:
        raise FileNotFoundError(f"no cases/part-*.parquet in {str(root)!r}")
    return df.sort_values("case_index", kind="stable").reset_index(drop=True)


def read_timeseries(root: str | os.PathLike[str]) -> pd.DataFrame:
    """The ``timeseries`` table (long format), sorted by case then time."""
    df = _read_parts(Path(root) / "timeseries")
    if df is None:
        raise FileNotFoundError(f"no timeseries/part-*.parquet in {str(root)!r}")
    return df.sort_values(["case_index", "t_s"], kind="stable").reset_index(drop=True)


def read_metadata(root: str | os.PathLike[str], table: str = "cases") -> dict[str, Any]:
    """The ``towjax`` metadata of the first part of ``table``."""
    parts = _parts(Path(root) / table)
    if not parts:
        raise FileNotFoundError(f"no {table}/part-*.parquet in {str(root)!r}")
    meta = pq.read_schema(parts[0]).metadata or {}
    return json.loads(meta[METADATA_KEY])
