"""PID tuning of the towfish: automated Ziegler-Nichols, and the objective of the gradient tuner.

Ziegler-Nichols (the paper's section VI, after Astrom & Hagglund 1995): pure proportional
feedback in one channel (the other held at its trim), the gain raised until the loop sustains
its oscillation; then Kc = 0.25 Kcr, Ti = 0.5 Pcr, Td = 0.12 Pcr (the paper's factors). Here it
is found by simulation vmapped over trial gains: from the trimmed tow in calm water, with the
quantisers, the dead zone and the servo's rate limit off (a linear loop apart from the hold, the
servo lag and the foils), a 0.2 deg step of the channel's angle; the growth ratio of the
oscillation (peak-to-peak range of the angle's sample-to-sample change, which leaves out the slow
sway-yaw drift of the tow, in the last third of the run over that in the middle third; 0 where it
has decayed below 2 % of the first third) crosses 1 at Kcr (interpolated in log gain between trial
gains, refined by a second pass of as many gains between the bracketing two), and Pcr is the mean
period between upward zero crossings of the angle's rate in the first oscillating trial of that
pass.

Objective (``objective_terms``, the ``TuneSpec`` of the registry entry): the spec as smooth
terms over the metrics window, J = w_half * T(0.5 deg) + w_one * T(1 deg) + w_rms * RMS tilt /
1 deg + w_effort * mean square plane deflection / (10 deg)^2, where T(a) is the fraction of
the window with |pitch| or |roll| above a, counted by a logistic indicator of width 0.05 deg (the
exact count has no gradient; the forward run itself keeps the exact hardware nonlinearities when
the system's ``nonlinearity`` is "ste", which ``prepare`` sets).
"""

from __future__ import annotations

import dataclasses
from typing import Any

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from towjax.analysis.metrics import masked_mean, window_mask
from towjax.analysis.simulate import simulate
from towjax.core.system import DEG

ONE_DEG = 1.0 / DEG


@dataclasses.dataclass(frozen=True)
class Weights:
    """Weights of the objective's terms (module docstring)."""

    half: float = 1.0
    one: float = 4.0
    rms: float = 1.0
    effort: float = 0.05


jax.tree_util.register_pytree_node(Weights, lambda w: ((w.half, w.one, w.rms, w.effort), None),
                                   lambda _, c: Weights(*c))  # fmt: skip


def _soft_outside(x: jax.Array, level: float, width: float = 0.05 / DEG) -> jax.Array:
    return jax.nn.sigmoid((jnp.abs(x) - level) / width)


def objective_terms(system: Any, traj: Any, window_start: Any, weights: Weights | None) -> dict[str, jax.Array]:
    """The terms of J (module docstring) of a run."""
    w = weights if weights is not None else Weights()
    m = window_mask(traj.ts, window_start)
    roll, pitch = traj.channels["roll"], traj.channels["pitch"]

    def outside(level: float) -> jax.Array:
        a, b = _soft_outside(roll, level), _soft_outside(pitch, level)
        return masked_mean(a + b - a * b, m)

    planes = traj.channels["plane_starboard"] ** 2 + traj.channels["plane_port"] ** 2
    return {
        "outside_half_deg": w.half * outside(0.5 * ONE_DEG),
        "outside_one_deg": w.one * outside(ONE_DEG),
        "rms_tilt": w.rms * jnp.sqrt(masked_mean(roll**2 + pitch**2, m) + 1e-12) / ONE_DEG,
        "effort": w.effort * masked_mean(0.5 * planes, m) / (10.0 * ONE_DEG) ** 2,
    }


def prepare(system: Any) -> Any:
    """The tuner's hook: exact hardware forward, surrogate gradients (straight-through)."""
    return dataclasses.replace(system, nonlinearity="ste")


GAIN_PATHS = tuple(
    f"controller.{ch}.{k}" for ch in ("pitch", "roll") for k in ("gain", "integral_time", "derivative_time")
)
GAIN_BOUNDS = {"gain": (0.01, 20.0), "integral_time": (0.2, 60.0), "derivative_time": (0.0, 5.0)}


def default_parameters() -> dict[str, tuple[float, float]]:
    """Tuned leaves and bounds of the ``TuneSpec``: Kc, Ti, Td of both channels."""
    return {p: GAIN_BOUNDS[p.rsplit(".", 1)[1]] for p in GAIN_PATHS}


# -- Ziegler-Nichols --------------------------------------------------------------------------


def _linear_loop(system: Any) -> Any:
    from towjax.systems.towfish_two_stage.build import calm

    s = calm(system)
    c = s.controller
    zero = jnp.zeros(())
    c = eqx.tree_at(lambda c: (c.sensor_resolution, c.dead_zone, c.feedback), c, (zero, zero, jnp.ones(())))
    s = eqx.tree_at(
        lambda s: (s.controller, s.actuator.encoder_resolution, s.actuator.rate_limit), s, (c, zero, jnp.asarray(1e3))
    )
    return dataclasses.replace(s, nonlinearity="exact", mode="digital")


def _p_only(system: Any, channel: str, gain: jax.Array) -> Any:
    off = {"gain": jnp.zeros(()), "integral_time": jnp.asarray(1e9), "derivative_time": jnp.zeros(())}
    on = {"gain": gain, "integral_time": jnp.asarray(1e9), "derivative_time": jnp.zeros(())}
    pitch = on if channel == "pitch" else off
    roll = on if channel == "roll" else off
    c = system.controller
    c = eqx.tree_at(lambda c: (c.pitch.gain, c.pitch.integral_time, c.pitch.derivative_time, c.roll.gain,
                               c.roll.integral_time, c.roll.derivative_time), c,
                    (pitch["gain"], pitch["integral_time"], pitch["derivative_time"], roll["gain"],
                     roll["integral_time"], roll["derivative_time"]))  # fmt: skip
    return eqx.tree_at(lambda s: s.controller, system, c)


def ziegler_nichols(
    system: Any, channel: str, gains: np.ndarray, t_end: float = 30.0, dt: float = 0.01, step_deg: float = 0.2
) -> dict[str, Any]:
    """Kcr, Pcr and the ZN gains of ``channel`` ("pitch" | "roll") of ``system`` (module docstring),
    trying ``gains`` (increasing, (n,)) in one vmapped simulation. Returns {Kcr, Pcr, Kc, Ti, Td,
    gains, growth} (growth: the envelope ratio per trial gain)."""
    from towjax.systems.towfish_two_stage.build import static_equilibrium

    base = _linear_loop(system)
    y_trim, _ = static_equilibrium(base, "planes")
    planes = np.asarray(y_trim["planes"])
    de, da = 0.5 * (planes[0] + planes[1]), 0.5 * (planes[0] - planes[1])
    base = eqx.tree_at(lambda s: (s.controller.static_elevator, s.controller.static_aileron), base,
                       (jnp.asarray(de), jnp.asarray(da)))  # fmt: skip
    index = 1 if channel == "pitch" else 0
    y0 = jax.tree.map(jnp.asarray, y_trim)
    euler = y0["fish"]["euler"].at[index].add(step_deg / DEG)
    y0 = {**y0, "fish": {**y0["fish"], "euler": euler}}
    period = base.period
    save_dt = period

    @jax.jit
    def run(g: jax.Array) -> jax.Array:
        s = _p_only(base, channel, g)
        tr = simulate(s, y0, t_end=t_end, save_dt=save_dt, solver="rk4", dt0=dt)
        return tr.channels["roll" if channel == "roll" else "pitch"]

    def growth_of(trial: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        x = np.asarray(jax.vmap(run)(jnp.asarray(trial, dtype=float)))
        n = x.shape[1]
        dx = np.diff(x, axis=1)  # the oscillation without the slow (sway-yaw) drift of the tow
        mid = np.ptp(dx[:, n // 3 : 2 * n // 3], axis=1)
        late = np.ptp(dx[:, 2 * n // 3 :], axis=1)
        decayed = mid < 0.02 * np.ptp(dx[:, : n // 3], axis=1)
        return np.where(decayed, 0.0, late / np.maximum(mid, 1e-300)), x

    def crossing(trial: np.ndarray, growth: np.ndarray) -> int:
        unstable = np.nonzero(growth >= 1.0)[0]
        if len(unstable) == 0 or unstable[0] == 0:
            raise ValueError(
                f"ziegler_nichols: no crossing of sustained oscillation in the trial gains "
                f"[{trial[0]:g}, {trial[-1]:g}] (growth {growth.min():.3g} ... {growth.max():.3g})"
            )
        return int(unstable[0])

    gains = np.asarray(gains, dtype=float)
    growth, _ = growth_of(gains)
    i = crossing(gains, growth)
    fine = np.geomspace(gains[i - 1], gains[i], len(gains))  # a second pass between the bracketing gains
    growth_fine, x = growth_of(fine)
    i = crossing(fine, np.concatenate([[0.0], growth_fine[1:-1], [max(growth_fine[-1], 1.0)]]))
    lg = np.log(fine)
    lr = np.log(np.maximum(growth_fine, 0.05))
    kcr = float(np.exp(lg[i - 1] + (0 - lr[i - 1]) * (lg[i] - lg[i - 1]) / (lr[i] - lr[i - 1] + 1e-300)))
    kcr = min(max(kcr, fine[i - 1]), fine[i])
    n = x.shape[1]
    xs = np.diff(x[i, n // 3 :])  # the rate's zero crossings: the same period, without the drift
    crossings = np.nonzero((xs[1:] > 0) & (xs[:-1] <= 0))[0]
    times = (crossings + xs[crossings] / (xs[crossings] - xs[crossings + 1])) * save_dt  # interpolated
    pcr = float(np.mean(np.diff(times))) if len(crossings) > 1 else float("nan")
    return {
        "Kcr": kcr,
        "Pcr": pcr,
        "Kc": 0.25 * kcr,
        "Ti": 0.5 * pcr,
        "Td": 0.12 * pcr,
        "gains": np.concatenate([gains, fine]),
        "growth": np.concatenate([growth, growth_fine]),
    }


# -- gradient tuning over a batch of seas and speeds ------------------------------------------


def tune_gains(
    systems: Any,
    y0s: Any,
    window_start: float,
    sim_options: Any,
    paths: tuple[str, ...] = GAIN_PATHS,
    options: Any = None,
    weights: Weights | None = None,
) -> Any:
    """One set of the leaves at ``paths`` (default Kc, Ti, Td of both channels) minimising the mean
    objective over the batch (``systems``, ``y0s`` stacked on a leading axis: sea realisations,
    speeds), starting from the first case's values, with the tuning engine
    (``towjax.analysis.tune.tune_leaves_robust``; forward-mode gradients on the fixed-step path).
    The forward runs keep the exact hardware (``prepare``: straight-through surrogate gradients)."""
    from towjax.analysis import tune

    bounds = default_parameters()
    first = jax.tree.map(lambda x: x[0], systems)
    initial = jnp.array([float(tune.get_leaf(first, p)) for p in paths])
    lower = jnp.array([bounds[p][0] for p in paths])
    upper = jnp.array([bounds[p][1] for p in paths])
    return tune.tune_leaves_robust(systems, y0s, window_start, sim_options, paths, initial, lower, upper,
                                   objective_terms, prepare, weights if weights is not None else Weights(),
                                   options)  # fmt: skip


def exact_scores(systems: Any, y0s: Any, window_start: float, sim_options: Any) -> dict[str, np.ndarray]:
    """The spec's exact measures per case (``model.tilt_metrics``: the exact fractions of the
    window outside +-0.5 and +-1 deg, RMS tilt, excursions), by the exact forward model (the
    systems' own ``nonlinearity``, "exact" from the configuration)."""
    from towjax.analysis.run import simulate_and_measure_batch

    _, metrics = simulate_and_measure_batch(systems, y0s, window_start, sim_options)
    return {k: np.asarray(v) for k, v in metrics.items()}
