"""Process-wide device setup of the ``towjax`` command: one XLA CPU device per core.

The sweep engine splits each chunk over the devices it finds (``towjax.sweep.execute``); on a CPU
XLA makes one device unless asked before its backend starts, which only the process's entry
point can do (``towjax.cli`` calls ``use_cpu_devices`` first thing; a Python user may).
"""

from __future__ import annotations

import os

__all__ = ["CPU_DEVICES_ENV", "use_cpu_devices"]

CPU_DEVICES_ENV = "TOWJAX_CPU_DEVICES"


def use_cpu_devices() -> int:
    """Give XLA one CPU device per core this process may use (``TOWJAX_CPU_DEVICES`` overrides),
    so that the sweep engine splits each chunk over them (``sweep.execute._place``). Takes effect
    only before JAX starts its backend, and not when ``XLA_FLAGS`` already sets a device count
    or JAX runs on an accelerator. Returns the count asked for (1: left as it is)."""
    import jax

    wanted = os.environ.get(CPU_DEVICES_ENV)
    try:
        count = int(wanted) if wanted else len(os.sched_getaffinity(0))
    except (ValueError, AttributeError):
        count = os.cpu_count() or 1
    if (
        count < 2
        or "xla_force_host_platform_device_count" in os.environ.get("XLA_FLAGS", "")
        or os.environ.get("JAX_PLATFORMS", "cpu") not in ("", "cpu")
    ):
        return 1
    try:
        jax.config.update("jax_num_cpu_devices", count)
    except RuntimeError:  # JAX's backend already started (JAX refuses the setting then): left as it is
        return 1
    return count
