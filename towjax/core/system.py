"""The system interface: what every coupled towing model offers the engine.

A *system* is an ``equinox.Module`` of parameters (every physical number an array leaf, only
structure static: node counts, model choices) that also knows how to move. The analysis layer
(``towjax.analysis``) and the sweep engine (``towjax.sweep``) talk to a system only through the
methods and tables below, never through its fields, so a new system is a folder of its own under
``towjax/systems/`` plus one registry line (``towjax.core.registry``).

The state ``y`` is a pytree of the system's own design (named parts: bodies, line, controller
memory; no index arithmetic outside the system). Methods, all pure and traceable
(``jit``/``vmap``/``grad``):

- ``vector_field(t, y) -> dy/dt`` [SI per second], the continuous dynamics (diffrax's
  ``f(t, y, args)`` with ``args`` the system itself);
- ``outputs(t, y) -> {channel: array}``: the saved channels, SI and radians, keyed as
  ``channels`` (the channel table: SI unit, display column and factor, description);
- ``diverged(channels) -> bool``: the divergence test on a saved run (channels with the time
  axis first); ``out_of_range(channels) -> bool``: the working-range test, a finite run that
  has left the range the model (or the instrument it models) is meant for: status
  ``out_of_range``, its metrics kept (default: never);
- ``sample_period`` (static, seconds, or ``None``) and ``discrete_update(t, y) -> y``: the
  digital part (zero-order holds, quantisers, PID memory). The engine integrates the continuous
  field between sample instants t_k = k * sample_period (k = 0, 1, ...) and applies
  ``discrete_update`` at each t_k, before the field is integrated from t_k; so a held command
  is exactly the one computed at the last sample instant;
- ``metrics(ts, channels, window_start) -> {name: scalar}``: reductions of one run, SI;
  ``metric_table(raw, systems) -> {column: (n,) array}`` turns a batch of them into display
  columns (``metric_columns`` gives each column's unit and description);
- ``derived_inputs(y0) -> {column: array}``: inputs that are only known after the case is built
  (a calibrated pitch, a length from a ratio), columns in ``derived_columns``;
- ``precomputed() -> system``: the system with what depends only on its leaves (a propeller's
  open-water tables) computed once; the engine (``simulate``, ``fixed_step``) calls it at the
  start of a run, inside the traced program, so that the loop's right-hand sides read it instead
  of recomputing it (a smaller program: less to compile and run, issue 32). Every method must
  give the same values on the system and on its ``precomputed()`` (default: the system itself);
- ``equilibrium() -> y``: a state about which ``towjax.analysis.linear`` linearises, where the
  system has one (the default raises ``NotImplementedError``);
- ``consistent_initial_state(y0) -> y0``: the initial state made consistent with the system's
  current leaves: every part of ``y0`` that the system's builder derives from parameter leaves
  (a trim held by the controller's integrators, a calibrated offset) recomputed, traceably. The
  tuner (``towjax.analysis.tune``) calls it inside the differentiated objective after it sets the
  tuned leaves, so that a trial and a case built with those values start from the same state.
  It must return a state built for the system's own leaves unchanged (bit for bit); the default
  returns ``y0`` (an initial state that depends on no leaf).

- ``fixed_step_method``: None (the default: the fixed-step path takes classical RK4 steps of
  ``vector_field``), or a callable ``(t, y, dt) -> y`` that the fixed-step path
  (``towjax.analysis.fixed_step``) calls for each step instead, for a system with its own
  integrator (issue 31: the seed 001 tow's implicit elastic line, ``simulation.integrator``).

``broadcasts = True`` declares that ``vector_field`` and ``outputs`` also run on a batch laid out
with the case axis *last* (state leaves (..., B), parameter leaves (..., B)): the fixed-step batch
path then runs the whole batch as one array program without ``vmap`` (the fastest layout on a
CPU, ``towjax.analysis.fixed_step``); otherwise that path vmaps the case axis. It may be a
property where it depends on the system's structure (the tug system's elastic line runs vmapped,
its rigid chain broadcasts). How to add a system is ``docs/adding_a_system.md``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import equinox as eqx
import jax.numpy as jnp
import numpy as np
from jax import Array


@dataclass(frozen=True)
class Channel:
    """One saved channel of a system: its SI ``unit``, its display ``column`` (with the unit in
    the name, e.g. ``psi1_deg``), the ``factor`` from SI to display units, the display ``display_unit``
    and a ``description``."""

    unit: str
    column: str
    factor: float
    display_unit: str
    description: str


@dataclass(frozen=True)
class Column:
    """A table column other than a channel (a metric or a derived input): display ``unit`` and
    ``description``."""

    unit: str
    description: str


DEG = 180.0 / np.pi


def angle(column: str, description: str) -> Channel:
    """A channel in radians shown in degrees."""
    return Channel("rad", column, DEG, "deg", description)


def angular_rate(column: str, description: str) -> Channel:
    """A channel in rad/s shown in deg/s."""
    return Channel("rad/s", column, DEG, "deg/s", description)


def si(unit: str, column: str, description: str) -> Channel:
    """A channel shown in its SI unit."""
    return Channel(unit, column, 1.0, unit, description)


class System(eqx.Module):
    """Base of every system (module docstring). Subclasses are equinox modules of parameters."""

    # class tables (plain class attributes, not dataclass fields): channel -> Channel,
    # metric column -> Column, derived input column -> Column
    channels = {}  # type: ignore[misc]
    metric_columns = {}  # type: ignore[misc]
    derived_columns = {}  # type: ignore[misc]
    metric_units = {}  # type: ignore[misc]  # raw metric of ``metrics`` -> its SI unit
    broadcasts = False  # vector_field and outputs broadcast over a trailing case axis

    def vector_field(self, t: Array, y: Any) -> Any:
        """dy/dt at time ``t`` [s] and state ``y``."""
        raise NotImplementedError

    def outputs(self, t: Array, y: Any) -> dict[str, Array]:
        """The saved channels (SI, radians), keyed as ``channels``."""
        raise NotImplementedError

    def diverged(self, channels: Mapping[str, Array]) -> Array:
        """True where a saved run has diverged (channels (n_save, ...) -> bool (...)). Default:
        never (non-finite values are caught by the engine for every system)."""
        first = next(iter(channels.values()))
        return jnp.zeros(first.shape[1:], dtype=bool)

    def out_of_range(self, channels: Mapping[str, Array]) -> Array:
        """True where a saved run (finite, not diverged) has left the system's working range
        (channels (n_save, ...) -> bool (...)): the run gets the status ``out_of_range`` and keeps
        its metrics. Default: never."""
        first = next(iter(channels.values()))
        return jnp.zeros(first.shape[1:], dtype=bool)

    @property
    def fixed_step_method(self) -> Any:
        """None (the fixed-step path takes RK4 steps of ``vector_field``) or the system's own step
        ``(t, y, dt) -> y`` (module docstring)."""
        return None

    @property
    def sample_period(self) -> float | None:
        """The period [s] of ``discrete_update`` (static), or None for a purely continuous system."""
        return None

    def discrete_update(self, t: Array, y: Any) -> Any:
        """The state after the sample instant ``t`` [s] (zero-order holds, PID memory)."""
        return y

    def metrics(self, ts: Array, channels: Mapping[str, Array], window_start: Array | float) -> dict[str, Array]:
        """Scalar reductions (SI) of one run; ``ts`` (n_save,), channels (n_save,)."""
        return {}

    def metric_table(self, raw: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
        """Display columns (``metric_columns``) of a batch of ``metrics`` (numpy, (n,) each);
        ``self`` is the batch's parameters (numpy leaves with a leading case axis)."""
        return {}

    def derived_inputs(self, y0: Any) -> dict[str, np.ndarray]:
        """``derived_columns`` of a batch (``self`` and ``y0`` numpy with a leading case axis; ``y0``
        is None for an analysis of the parameters alone, ``Analysis.parameters_only``)."""
        return {}

    def consistent_initial_state(self, y0: Any) -> Any:
        """``y0`` with every part that the builder derives from this system's leaves recomputed
        from them (module docstring); traceable; identity on a state built for these leaves.
        Default: ``y0`` (nothing in the initial state depends on a leaf)."""
        return y0

    def precomputed(self) -> Any:
        """The system with its leaf-only quantities computed once for a run (module docstring);
        traceable; the same values from every method. Default: the system itself."""
        return self

    def equilibrium(self) -> Any:
        """A state y_eq with dy/dt = 0 (or steady in a moving frame) to linearise about."""
        raise NotImplementedError(f"{type(self).__name__} declares no equilibrium")
