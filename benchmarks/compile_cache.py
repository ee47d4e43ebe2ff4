"""Compile time cold and warm (issue 17: no recompiles for users).

Runs the default ``towjax sweep`` of a sweep file (default ``sweeps/quick.toml``) twice, each in
a fresh subprocess (``python -m towjax.cli sweep FILE -o DIR``), into two empty results folders,
with ``TOWJAX_COMPILATION_CACHE`` pointing at an empty temporary folder: the first run is cold
(it compiles and fills JAX's persistent compilation cache and the sweep engine's program cache,
``towjax/sweep/program_cache.py``), the second warm (it loads them). Reported per run: the
compile seconds the sweep itself records (``summary.json`` ``compile_s``: per structural group,
summed), the sweep's wall and the subprocess's wall (Python and JAX start-up included), each with
its load record. Target (issue 17): warm compile under 1 s.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import load_monitor as lm

ROOT = Path(__file__).resolve().parents[1]
WARM_TARGET_S = 1.0


def sweep_twice(sweep_file: Path, timeout_s: float = 600.0) -> dict[str, Any]:
    out: dict[str, Any] = {"sweep_file": str(sweep_file.relative_to(ROOT) if sweep_file.is_relative_to(ROOT)
                                              else sweep_file), "runs": []}  # fmt: skip
    with tempfile.TemporaryDirectory(prefix="towjax-cache-bench-") as tmp:
        env = dict(os.environ)
        env["TOWJAX_COMPILATION_CACHE"] = str(Path(tmp) / "cache")
        env["PYTHONPATH"] = os.pathsep.join([str(ROOT), env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
        for label in ("cold", "warm"):
            res_dir = Path(tmp) / f"results_{label}"
            cmd = [sys.executable, "-m", "towjax.cli", "sweep", str(sweep_file), "-o", str(res_dir)]
            mon = lm.Monitor()
            t0 = time.perf_counter()
            proc = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=timeout_s, cwd=ROOT)
            wall = time.perf_counter() - t0
            load = mon.stop()
            run: dict[str, Any] = {"run": label, "returncode": proc.returncode, "process_wall_s": wall, "load": load}
            if proc.returncode != 0:
                run["error"] = proc.stderr[-2000:]
            else:
                s = json.loads((res_dir / "summary.json").read_text())
                run.update(compile_s=sum(sum(v) for v in s["compile_s"].values()), compile_s_by_group=s["compile_s"],
                           sweep_wall_s=s["wall_s"], n_cases=s["n_cases"],
                           status_counts=s["status_counts"])  # fmt: skip
            out["runs"].append(run)
    warm = out["runs"][-1]
    out["warm_compile_s"] = warm.get("compile_s")
    out["cold_compile_s"] = out["runs"][0].get("compile_s")
    out["warm_under_1s"] = warm.get("compile_s") is not None and warm["compile_s"] < WARM_TARGET_S
    return out


def markdown(sec: dict[str, Any], fmt) -> list[str]:
    L = ["", f"Compile time cold and warm: `towjax sweep {sec['sweep_file']}` twice in fresh processes sharing an "
         "empty TOWJAX_COMPILATION_CACHE:", "",
         "| run | compile [s] (sweep's summary) | sweep wall [s] | process wall [s] | load 1 min start/end | "
         "other cores | contended |", "|---|---|---|---|---|---|---|"]  # fmt: skip
    for r in sec["runs"]:
        ld = r["load"]
        if "error" in r:
            L.append(f"| {r['run']} | failed (exit {r['returncode']}) | | | | | |")
            continue
        L.append(f"| {r['run']} | {fmt(r['compile_s'])} | {fmt(r['sweep_wall_s'])} | {fmt(r['process_wall_s'])} | "
                 f"{ld['load_1min_start']:.2f}/{ld['load_1min_end']:.2f} | {fmt(ld.get('other_cores'))} | "
                 f"{'**yes**' if ld.get('contended') else 'no'} |")  # fmt: skip
    return L
