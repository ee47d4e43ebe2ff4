"""The sweep engine: TOML case tables, batched jitted runs, a parquet results dataset, resume,
and Dask.

- ``spec``: the sweep file format and its validation (``load``, ``SweepError``);
- ``cases``: the case table (pandas), stable case ids, structural groups, chunk plans;
- ``analyses``: the registry of per-case analyses: ``simulate`` here, ``stability``
  (``analysis_stability``) and ``tune`` (``analysis_tune``; ``tune_run`` for ``towjax tune``);
- ``execute``: ``run_sweep`` in-process or on Dask, with a progress bar;
- ``store``: the results directory (parquet parts, completion markers, metadata, reading).

Python use::

    from towjax.sweep import load, run_sweep, read_cases
    spec = load("sweeps/table5.toml")
    summary = run_sweep(spec, "results/table5")
    df = read_cases("results/table5")      # one row per case, inputs and metrics with units
"""

from towjax.sweep import analysis_stability, analysis_tune  # noqa: F401  (register the analyses)
from towjax.sweep.execute import RunSummary, run_sweep
from towjax.sweep.spec import SweepError, SweepSpec, load, parse
from towjax.sweep.store import StoreError, read_cases, read_metadata, read_timeseries

__all__ = [
    "RunSummary",
    "StoreError",
    "SweepError",
    "SweepSpec",
    "load",
    "parse",
    "read_cases",
    "read_metadata",
    "read_timeseries",
    "run_sweep",
]
