"""PID tuning of the towfish: automated Ziegler-Nichols, and the objective of the gradient tuner.

Ziegler-Nichols (the paper's section VI, after Astrom & Hagglund 1995): pure proportional
feedback in one channel (the other held at its trim), the gain raised until the loop sustains
its oscillation; then Kc = 0.25 Kcr, Ti = 0.5 Pcr, Td = 0.12 Pcr (the paper's factors). Here it
is found by simulation vmapped over trial gains: from the trimmed tow in calm water, with the
quantisers, the dead zone and the servo's rate limit off (a linear loop apart from the hold, the
servo lag and the foils), a 0.2 deg step of the channel's angle. Each trial is read while it is
linear (the angle within 2 deg of its start, the planes short of their limit; a loop that
saturates its planes oscillates in a bounded limit cycle whatever the gain, with the cycle's
period, not the loop's), and its growth rate is the log ratio of the oscillation's amplitude (the
largest sample-to-sample change of the angle, which leaves out the slow sway-yaw drift of the tow)
in a 3 s window at the end of that stretch over that in the first 3 s, per second between them
(``growth_rates``). Kcr is where the growth rate first crosses 0 -- the first sustained
oscillation -- interpolated in log gain between trial gains (refined by a second pass of as many
gains between the bracketing two), and Pcr the period of the rate's upward zero crossings
interpolated there. The growth curve is checked: from its lowest value (below that, more gain damps
the loop) through the second pass it should rise; where it falls, the gains are reported
(``non_monotonic_gains``).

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


FALL_TOLERANCE = 0.01  # 1/s: the growth rate's resolution (the rate's peaks sampled at T_s, a few % each)


def growth_rates(
    angle: np.ndarray,
    planes: np.ndarray,
    limit: float,
    save_dt: float,
    window_s: float = 3.0,
    linear_deg: float = 2.0,
) -> dict[str, np.ndarray]:
    """The oscillation's growth rate of each trial of a P-only run (module docstring): ``angle``
    (n, m) the channel's angle [rad] saved every ``save_dt`` [s] from the step, ``planes``
    (n, m, 2) the stern planes [rad], ``limit`` their position limit [rad]. Each trial is read
    while it is linear: up to the first sample where the angle has left its start by more than
    ``linear_deg`` (10 times the 0.2 deg step) or a plane is within 5 % of its limit. The
    oscillation's amplitude is the largest sample-to-sample change of the angle (its rate, which
    leaves out the tow's slow drift) over a window of ``window_s`` at the start and one at the end
    of that linear stretch (each at most half the stretch); the growth rate [1/s] is the log of
    their ratio over the time between the windows' centres: < 0 a decaying oscillation, >= 0 a
    sustained or growing one. Returns {rate (n,) [1/s], linear_s (n,) [s] the length of the
    linear stretch, period (n,) [s] the mean period of the rate's upward zero crossings in it,
    NaN with fewer than two}."""
    angle, planes = np.asarray(angle, dtype=float), np.asarray(planes, dtype=float)
    n, m = angle.shape
    rate = np.diff(angle, axis=1)
    out = (np.abs(angle - angle[:, :1]) > np.radians(linear_deg)) | np.any(np.abs(planes) >= 0.95 * limit, axis=-1)
    stop = np.where(out.any(axis=1), out.argmax(axis=1), m)  # samples of the linear stretch
    stop = np.minimum(stop, m - 1)  # rate samples
    rates, periods = np.full(n, np.nan), np.full(n, np.nan)
    for k in range(n):
        w = max(1, min(int(round(window_s / save_dt)), stop[k] // 2))
        a0, a1 = np.max(np.abs(rate[k, :w])), np.max(np.abs(rate[k, stop[k] - w : stop[k]]))
        rates[k] = np.log(max(a1, 1e-300) / max(a0, 1e-300)) / max((stop[k] - w) * save_dt, save_dt)
        r = rate[k, : stop[k]]
        up = np.nonzero((r[1:] > 0) & (r[:-1] <= 0))[0]
        times = (up + r[up] / (r[up] - r[up + 1])) * save_dt  # interpolated between samples
        if len(up) > 1:
            periods[k] = float(np.mean(np.diff(times)))
    return {"rate": rates, "linear_s": stop * save_dt, "period": periods}


def ziegler_nichols(
    system: Any, channel: str, gains: np.ndarray, t_end: float = 30.0, dt: float = 0.01, step_deg: float = 0.2
) -> dict[str, Any]:
    """Kcr, Pcr and the ZN gains of ``channel`` ("pitch" | "roll") of ``system`` (module docstring),
    trying ``gains`` (increasing, (n,)) in one vmapped simulation, then as many between the two
    that bracket the first sustained oscillation (the first trial whose growth rate,
    ``growth_rates``, is >= 0). Kcr: where the growth rate crosses 0, interpolated linearly in log
    gain between the bracketing trials of the second pass; Pcr: their periods interpolated to Kcr.
    Returns {Kcr, Pcr, Kc, Ti, Td, gains (2n,), growth (2n,) [1/s] the growth rate of each trial,
    periods (2n,) [s], linear_s (2n,) [s] how long each stayed linear, monotonic (whether the
    growth rate rises with the gain from its lowest value below Kcr through the second pass: below
    that lowest value more gain damps the loop, the usual root locus), non_monotonic_gains (the
    trial gains on that branch where the growth rate falls from the trial before by more than
    ``FALL_TOLERANCE``), onset_unambiguous (no such fall below Kcr)}."""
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
    save_dt = base.period

    @jax.jit
    def run(g: jax.Array) -> tuple[jax.Array, jax.Array]:
        s = _p_only(base, channel, g)
        tr = simulate(s, y0, t_end=t_end, save_dt=save_dt, solver="rk4", dt0=dt)
        return tr.channels[channel], jnp.stack([tr.channels["plane_starboard"], tr.channels["plane_port"]], -1)

    def trials(g: np.ndarray) -> dict[str, np.ndarray]:
        x, p = jax.vmap(run)(jnp.asarray(g, dtype=float))
        return growth_rates(np.asarray(x), np.asarray(p), float(base.actuator.limit), save_dt)

    def crossing(trial: np.ndarray, rate: np.ndarray) -> int:
        sustained = np.nonzero(rate >= 0.0)[0]
        if len(sustained) == 0 or sustained[0] == 0:
            raise ValueError(
                f"ziegler_nichols: no onset of a sustained oscillation inside the trial gains "
                f"[{trial[0]:g}, {trial[-1]:g}] (growth rates {np.nanmin(rate):.3g} ... {np.nanmax(rate):.3g} 1/s)"
            )
        return int(sustained[0])

    gains = np.asarray(gains, dtype=float)
    coarse = trials(gains)
    i = crossing(gains, coarse["rate"])
    fine_g = np.geomspace(gains[i - 1], gains[i], len(gains))  # a second pass between the bracketing gains
    fine = trials(fine_g)
    rate = fine["rate"].copy()
    rate[0], rate[-1] = min(rate[0], coarse["rate"][i - 1]), max(rate[-1], coarse["rate"][i])  # the same gains
    j = crossing(fine_g, rate)
    lg = np.log(fine_g)
    f = (0.0 - rate[j - 1]) / (rate[j] - rate[j - 1])
    kcr = float(np.exp(lg[j - 1] + f * (lg[j] - lg[j - 1])))
    p0, p1 = fine["period"][j - 1], fine["period"][j]
    pcr = float(p0 + f * (p1 - p0)) if np.isfinite(p0) and np.isfinite(p1) else float(p1 if np.isfinite(p1) else p0)
    # the growth curve ZN reads, in gain order: from its lowest growth rate below Kcr (below that the
    # rising gain damps the loop) up through the second pass it should rise; a fall by more than
    # FALL_TOLERANCE is reported
    all_g = np.concatenate([gains, fine_g])
    all_r = np.concatenate([coarse["rate"], fine["rate"]])
    keep = all_g <= fine_g[-1]
    g_sorted, r_sorted = all_g[keep], all_r[keep]
    order = np.lexsort((r_sorted, g_sorted))
    g_sorted, r_sorted = g_sorted[order], r_sorted[order]
    lowest = int(np.argmin(np.where(g_sorted < kcr, r_sorted, np.inf)))
    falls = sorted({float(g_sorted[k]) for k in range(lowest + 1, len(g_sorted))
                    if r_sorted[k] < r_sorted[k - 1] - FALL_TOLERANCE})  # fmt: skip
    return {
        "Kcr": kcr,
        "Pcr": pcr,
        "Kc": 0.25 * kcr,
        "Ti": 0.5 * pcr,
        "Td": 0.12 * pcr,
        "gains": all_g,
        "growth": all_r,
        "periods": np.concatenate([coarse["period"], fine["period"]]),
        "linear_s": np.concatenate([coarse["linear_s"], fine["linear_s"]]),
        "monotonic": not falls,
        "non_monotonic_gains": falls,
        "onset_unambiguous": all(g > kcr for g in falls),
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
    systems' own ``nonlinearity``, "exact" from the configuration), each from ``y0s`` made
    consistent with its gains (``TowfishSystem.consistent_initial_state``: gains set on cases
    built for others start from their own trim, as the tuner scored them)."""
    from towjax.analysis.run import simulate_and_measure_batch

    y0s = jax.vmap(lambda s, y: s.consistent_initial_state(y))(systems, y0s)
    _, metrics = simulate_and_measure_batch(systems, y0s, window_start, sim_options)
    return {k: np.asarray(v) for k, v in metrics.items()}
