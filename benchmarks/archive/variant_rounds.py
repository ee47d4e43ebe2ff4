"""Interleaved rounds of benchmark variants, each in its own subprocess (``xla_flags.py``,
``bound_experiments.py``): a patched module global or an ``XLA_FLAGS`` value is only seen by a
fresh process, and rounds (A, B, C, A, B, C, ...) let a change of the machine's load fall on all
variants alike.

A variant's worker prints one line ``RESULT{json}`` with at least ``us_per_case_second`` and
``load`` (a ``load_monitor`` record) and saves its outputs to the ``.npz`` path it is given; the
outputs of every variant are compared with the reference variant's (bitwise, and the largest
difference relative to the largest |value| of each output with a finite value).
"""

from __future__ import annotations

import argparse
import json
import subprocess
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np


def add_arguments(ap: argparse.ArgumentParser, out_default: Path) -> None:
    """The options every rounds script takes: ``--batch`` (1,000), ``--window`` (10 s simulated),
    ``--rounds`` (2) and ``--out`` (the results folder)."""
    ap.add_argument("--batch", type=int, default=1000)
    ap.add_argument("--window", type=float, default=10.0)
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--out", default=str(out_default))


def run_rounds(
    names: Sequence[str], rounds: int, out_dir: Path, prefix: str, command: Callable[[str, Path], list[str]],
    env: Callable[[str], dict[str, str] | None] = lambda name: None, timeout: float = 1200.0,
    inspect: Callable[[str, str, dict], None] = lambda name, stderr, result: None,
) -> dict[str, dict]:  # fmt: skip
    """{name: {"runs": [RESULT dicts], "best_us_per_case_second", "contended", "bitwise_equal",
    "max_rel_difference"}} (or "error": the stderr tail of a failed worker); ``names[0]`` is the
    reference. ``command(name, npz)`` is the worker's argv, ``env(name)`` its environment (None:
    inherited), ``inspect(name, stderr, result)`` may note what a worker printed."""
    res: dict[str, dict] = {name: {"runs": []} for name in names}
    npz = {name: out_dir / f".{prefix}_{i}.npz" for i, name in enumerate(names)}
    for rnd in range(rounds):
        for name in names:
            p = subprocess.run(command(name, npz[name]), env=env(name), capture_output=True, text=True,
                               timeout=timeout)  # fmt: skip
            if p.returncode != 0:
                res[name]["error"] = p.stderr[-1500:]
                print(f"round {rnd} {name}: FAILED", flush=True)
                continue
            inspect(name, p.stderr, res[name])
            line = next(ln for ln in p.stdout.splitlines() if ln.startswith("RESULT"))
            res[name]["runs"].append(json.loads(line[len("RESULT") :]))
            print(f"round {rnd} {name}: {res[name]['runs'][-1]['us_per_case_second']:.1f} us/case-s", flush=True)
    ref = np.load(npz[names[0]]) if res[names[0]]["runs"] else None
    for name, r in res.items():
        if r["runs"]:
            r["best_us_per_case_second"] = min(x["us_per_case_second"] for x in r["runs"])
            r["contended"] = any(x["load"].get("contended") for x in r["runs"])
        if ref is not None and r["runs"]:
            got = np.load(npz[name])
            r["bitwise_equal"] = all(np.array_equal(got[k], ref[k], equal_nan=True) for k in ref.files)
            r["max_rel_difference"] = max(
                float(np.nanmax(np.abs(got[k] - ref[k])) / max(np.nanmax(np.abs(ref[k])), 1e-300))
                for k in ref.files if np.isfinite(ref[k]).any()
            )  # fmt: skip
    for path in npz.values():
        path.unlink(missing_ok=True)
    return res
