"""towjax: batched, differentiable simulation of ship towing systems in JAX.

Importing towjax changes no global setting (neither JAX's configuration nor Matplotlib's
backend). towjax computes in float64: call ``towjax.enable_x64()`` before using it from Python
(the ``towjax`` command does it itself).

The Python API, for every registered system (``towjax.api``; imported on first use, so that
``import towjax`` stays light):

- ``build_case(config=None, *, system=None, overrides=(), seed=0)``: a validated case;
- ``simulate(case)``: (trajectory, metrics) of one case;
- ``tune(case, parameters=None, *, weights=None, options=None)``: gradient tuning of its gains;
- ``run_sweep(spec, results_dir, ...)``: a sweep into a parquet results directory;
- ``registry``: the systems by name (``registry.names()``, ``registry.get(name)``).
"""

from __future__ import annotations

from typing import Any

__version__ = "0.1.0"

_LAZY = {
    "build_case": ("towjax.api", "build_case"),
    "simulate": ("towjax.api", "simulate"),
    "tune": ("towjax.api", "tune"),
    "run_sweep": ("towjax.api", "run_sweep"),
    "registry": ("towjax.core.registry", None),
}


def __getattr__(name: str) -> Any:
    """The API's names, imported on first use (PEP 562)."""
    if name not in _LAZY:
        raise AttributeError(f"module 'towjax' has no attribute {name!r}")
    import importlib

    module_name, attr = _LAZY[name]
    module = importlib.import_module(module_name)
    value = module if attr is None else getattr(module, attr)
    globals()[name] = value
    return value


def enable_x64() -> None:
    """Turn on JAX's 64-bit mode (``jax_enable_x64``), which towjax's simulations need.

    Idempotent; call it before building cases or arrays. This is a process-wide JAX setting, so
    towjax does not make it at import.
    """
    import jax

    if not jax.config.jax_enable_x64:
        jax.config.update("jax_enable_x64", True)


def require_x64() -> None:
    """Raise ``RuntimeError`` unless JAX's 64-bit mode is on (see ``enable_x64``): for the entry
    points that build cases, so that a float32 run fails loudly instead of running imprecisely."""
    import jax

    if not jax.config.jax_enable_x64:
        raise RuntimeError(
            "towjax computes in float64 but JAX's jax_enable_x64 is off: call towjax.enable_x64() first "
            "(importing towjax no longer turns it on)"
        )


CACHE_ENV = "TOWJAX_COMPILATION_CACHE"  # a folder, or 0 / off to turn the cache off


def default_cache_dir() -> str:
    """``$XDG_CACHE_HOME/towjax/jax`` (``~/.cache/towjax/jax`` when XDG_CACHE_HOME is unset)."""
    import os

    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return os.path.join(base, "towjax", "jax")


def use_compilation_cache(path: str | None = None) -> str | None:
    """Turn on JAX's persistent compilation cache, so that a second process compiling the same
    program (a repeated ``towjax sweep`` or ``simulate`` of the same structure) loads it instead.

    ``path`` None means ``$TOWJAX_COMPILATION_CACHE`` or ``default_cache_dir()``; the variable
    set to ``0``, ``off``, ``false`` or ``no`` turns the cache off (returns None). Programs that
    take under 0.5 s to compile are not stored. The resolved folder is exported in
    ``TOWJAX_COMPILATION_CACHE``, so that worker processes started from here use it too.
    Executables that hold Python callbacks cannot be stored: equinox's runtime error checks are
    such callbacks, so where equinox is not imported yet this sets ``EQX_ON_ERROR=nan`` (unless it
    is set): a failed check inside a simulation then gives NaN, which the run's status reports,
    instead of an exception (towjax validates every input before compiling and runs diffrax with
    ``throw=False``, so no check is expected to fire). A process-wide setting: the ``towjax``
    command calls this; a Python user may.
    """
    import os
    import sys

    setting = os.environ.get(CACHE_ENV, "") if path is None else path
    if setting.strip().lower() in ("0", "off", "false", "no"):
        return None
    folder = setting or default_cache_dir()
    if "equinox" not in sys.modules:
        os.environ.setdefault("EQX_ON_ERROR", "nan")
    import jax

    jax.config.update("jax_compilation_cache_dir", folder)
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.5)
    os.environ[CACHE_ENV] = folder
    return folder


__all__ = [
    "CACHE_ENV", "__version__", "build_case", "default_cache_dir", "enable_x64", "registry", "require_x64",
    "run_sweep", "simulate", "tune", "use_compilation_cache",
]  # fmt: skip
