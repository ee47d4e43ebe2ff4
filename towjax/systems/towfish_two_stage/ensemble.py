"""The paper's findings (seed 004, section VI) judged over an ensemble of sea realisations.

Each finding is a statement about one condition (feedback, sea state, pigtail, gains) at each
towing speed; here every condition runs over the same set of wave seeds (by default 10 seeds,
1000-1009, that no test's other check and no sweep file uses), 250 s runs judged from t >= 50 s
(a 200 s window: the paper's figures show histories of a few hundred seconds; the first 50 s
let the start from the static trim settle, the slow sway-yaw transient of the tow included).
The cases of a call run as one vmapped batch per static structure (one compilation each,
``towjax.analysis.run.simulate_and_measure_batch``: the pigtail's law is static, so the cable-law
pigtails run in a second batch); the static trim does not depend on the
sea (it is solved in calm water), so each condition's case is built once
(``build.build_case``) and its seeds differ only in the waves (``build.parameters``).

Per case it keeps the system's metrics (``model.tilt_metrics``: SI, radians), the run's status,
the tuner's objective J (``tuning.objective_terms`` with the default weights, the exact forward
run) and, from the saved histories, the largest deviation of roll and pitch from their window
means (the fluctuation about the bias). ``Ensemble.stat`` gives mean, min and max over the
seeds; ``judge`` gives each finding's verdict per speed with the rule it applied
(``FINDINGS``), which the tests and ``benchmarks/studies/towfish_ensemble.py`` share.

The tuned gains of the remedy (sea state 3) and of "tuned beats ZN" (sea state 5, where the ZN
gains leave the +-0.5 deg band at every speed; at sea state 3 the tilt stays mostly inside the
dead zone, where the objective has no slope in the gains and the tuner does not move: measured on
3cb70c0's model at every speed, before it at 2-3 m/s) are
found by ``tune_gains`` (the gradient tuner on one sea, ``TUNING_SEED``, per sea state and
speed), then judged on the fresh seeds: they never see the seas they are judged on.

No printing, no files: the report script and the tests do that.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import Any

import jax
import numpy as np

from towjax.systems.towfish_two_stage import build, tuning

DEG = 180.0 / math.pi
SPEEDS = (1.0, 2.0, 3.0)  # m/s, the paper's towing speeds
FRESH_SEEDS = tuple(range(1000, 1010))  # wave seeds used nowhere else (tests, sweep files)
TUNING_SEED = 2000  # the tuner's sea (never judged on)
T_END = 250.0  # s
WINDOW_START = 50.0  # s: a 200 s window
TUNE_T_END = 150.0  # s, the tuner's runs (judged from TUNE_WINDOW_START)
TUNE_WINDOW_START = 30.0
TUNED_PATHS = tuning.GAIN_PATHS[:3]  # the pitch channel's Kc, Ti, Td (Fig. 14's excursions are pitch's)
TUNE_ITERATIONS = 15
TUNE_LEARNING_RATE = 0.08
REMEDY_CATENARY_M = 250.0  # the longer pigtails hang from a 250 m catenary (sweeps/towfish_pigtail_length.toml)
# the longer pigtails follow the cable's chord-tension relation (physics.pigtail_spring_damper): the
# linear law, linearised at the 50 m pigtail's reference tension, has no static trim at 100 m and
# at 75 m a chord (25 m at 1 m/s) shorter than the 50 m pigtail's (35 m)
REMEDY_LAW = "cable"


@dataclasses.dataclass(frozen=True)
class Condition:
    """One condition of the ensemble at one speed: ``name`` (e.g. "pid3"), ``speed`` [m/s],
    ``sections`` the configuration sections laid over the defaults (``build.merged``)."""

    name: str
    speed: float
    sections: dict[str, dict[str, Any]]


def standard_conditions(
    speeds: Sequence[float] = SPEEDS, tuned: dict[float, dict[str, float]] | None = None
) -> list[Condition]:
    """The conditions the six findings need, at each speed: passive at sea state 2 ("passive2"),
    the Ziegler-Nichols PID at sea states 2-5 ("pid2" ... "pid5"), and the remedies at sea
    state 3: the 75 m and 100 m pigtail on a 250 m catenary ("pigtail75", "pigtail100"), on the cable
    law (``REMEDY_LAW``), with the 50 m pigtail on that law as the trend's base ("cable50", not a
    remedy); with
    ``tuned`` ({(sea state, speed): {pitch_Kc: ..., ...}}, ``tune_gains``) also the gains tuned at
    sea state 3 ("tuned3"), with the 75 m pigtail ("tuned3_pigtail75"), and those tuned at sea
    state 5, there ("tuned5")."""
    out = []
    for U in speeds:
        tow = {"speed_mps": float(U)}
        out.append(Condition("passive2", U, {"tow": tow, "controller": {"feedback": False}, "waves": {"sea_state": 2}}))
        for ss in (2, 3, 4, 5):
            out.append(Condition(f"pid{ss}", U, {"tow": tow, "waves": {"sea_state": ss}}))
        for length in (50.0, 75.0, 100.0):  # the pigtails on the cable law (REMEDY_LAW), 50 m the trend's base
            name = "cable50" if length == 50.0 else f"pigtail{length:g}"
            out.append(Condition(name, U, {"tow": {**tow, "catenary_length_m": REMEDY_CATENARY_M},
                                           "pigtail": {"length_m": length, "law": REMEDY_LAW},
                                           "waves": {"sea_state": 3}}))  # fmt: skip
        if tuned is not None:
            g3 = {k: float(v) for k, v in tuned[(3, float(U))].items()}
            out.append(Condition("tuned3", U, {"tow": tow, "controller": g3, "waves": {"sea_state": 3}}))
            out.append(Condition("tuned3_pigtail75", U, {"tow": {**tow, "catenary_length_m": REMEDY_CATENARY_M},
                                                         "pigtail": {"length_m": 75.0, "law": REMEDY_LAW},
                                                         "controller": g3,
                                                         "waves": {"sea_state": 3}}))  # fmt: skip
            if (5, float(U)) in tuned:
                g5 = {k: float(v) for k, v in tuned[(5, float(U))].items()}
                out.append(Condition("tuned5", U, {"tow": tow, "controller": g5, "waves": {"sea_state": 5}}))
    return out


def _config(condition: Condition, t_end: float, window_start: float) -> dict[str, Any]:
    sections = {k: dict(v) for k, v in condition.sections.items()}
    sections["simulation"] = {**sections.get("simulation", {}), "t_end_s": float(t_end)}
    sections["metrics"] = {"window_start_s": float(window_start)}
    return build.merged(sections)


def _stack(trees: Sequence[Any]) -> Any:
    return jax.tree.map(lambda *x: np.stack([np.asarray(v) for v in x]), *trees)


@dataclasses.dataclass
class Ensemble:
    """The runs of ``run``: ``conditions`` (C,), ``seeds`` (S,), ``metrics`` {name: (C, S)} (SI,
    radians; the system's metrics plus ``objective`` J, ``roll_deviation_max`` and
    ``pitch_deviation_max`` [rad], the largest |x - window mean|, ``tilt_outside_half_deg`` the fraction of
    the window with |pitch| or |roll| > 0.5 deg), ``status`` (C, S) the runs'
    status codes, ``t_end``, ``window_start`` [s], ``wall_s`` the wall time of building and
    running the batch [s]."""

    conditions: list[Condition]
    seeds: tuple[int, ...]
    metrics: dict[str, np.ndarray]
    status: np.ndarray
    t_end: float
    window_start: float
    wall_s: float = float("nan")

    def index(self, name: str, speed: float) -> int:
        for i, c in enumerate(self.conditions):
            if c.name == name and c.speed == float(speed):
                return i
        raise KeyError(f"ensemble: no condition {name!r} at {speed} m/s")

    def values(self, metric: str, name: str, speed: float) -> np.ndarray:
        """(S,) the metric over the seeds (SI)."""
        return self.metrics[metric][self.index(name, speed)]

    def stat(self, metric: str, name: str, speed: float, scale: float = 1.0) -> dict[str, float]:
        """{mean, min, max} of ``metric`` over the seeds, times ``scale`` (DEG for degrees)."""
        v = self.values(metric, name, speed) * scale
        return {"mean": float(np.mean(v)), "min": float(np.min(v)), "max": float(np.max(v))}


def run(
    conditions: Sequence[Condition],
    seeds: Sequence[int] = FRESH_SEEDS,
    t_end: float = T_END,
    window_start: float = WINDOW_START,
) -> Ensemble:
    """Every condition over every seed, in one vmapped batch per static structure (module docstring); each condition's
    case is built once (its static trim), its seeds differ in the sea only."""
    import time

    from towjax.analysis.run import simulate_and_measure_batch

    t0 = time.perf_counter()
    conditions, seeds = list(conditions), tuple(int(s) for s in seeds)
    groups: dict[Any, list[int]] = {}  # the conditions of one static structure (the pigtail's law, ...)
    systems, y0s, options = [], [], None
    for i, condition in enumerate(conditions):
        config = _config(condition, t_end, window_start)
        case = build.build_case(config, seeds[0])
        if options is None:
            options = case.options
        elif case.options != options:
            raise ValueError(f"ensemble: condition {condition.name!r} at {condition.speed} m/s has other "
                             f"simulation options ({case.options}) than the first ({options})")  # fmt: skip
        systems.append([case.system if seed == seeds[0] else build.parameters(config, seed) for seed in seeds])
        y0s.append([case.initial_state] * len(seeds))
        groups.setdefault(jax.tree.structure((case.system, case.initial_state)), []).append(i)
    weights = tuning.Weights()
    J_of = jax.jit(jax.vmap(lambda s, tr: sum(tuning.objective_terms(s, tr, window_start, weights).values())))
    rows: list[dict[str, np.ndarray]] = [{} for _ in conditions]
    status: list[np.ndarray] = [np.zeros(0)] * len(conditions)
    for members in groups.values():  # one vmapped batch per static structure
        S = _stack([x for i in members for x in systems[i]])
        Y = _stack([x for i in members for x in y0s[i]])
        traj, metrics = simulate_and_measure_batch(S, Y, window_start, options)
        out = {k: np.asarray(v) for k, v in metrics.items()}
        out["objective"] = np.asarray(J_of(S, traj))
        ts = np.asarray(traj.ts)
        ts = ts[0] if ts.ndim > 1 else ts
        mask = ts >= window_start
        tilt = {}
        for ch in ("roll", "pitch"):
            x = np.asarray(traj.channels[ch])[:, mask]
            out[f"{ch}_deviation_max"] = np.max(np.abs(x - x.mean(axis=1, keepdims=True)), axis=1)
            tilt[ch] = np.abs(x)
        out["tilt_outside_half_deg"] = np.mean((tilt["roll"] > 0.5 / DEG) | (tilt["pitch"] > 0.5 / DEG), axis=1)
        codes = np.asarray(traj.status).reshape(len(members), len(seeds))
        for j, i in enumerate(members):
            rows[i] = {k: v.reshape(len(members), len(seeds))[j] for k, v in out.items()}
            status[i] = codes[j]
    out = {k: np.stack([r[k] for r in rows]) for k in rows[0]}
    return Ensemble(conditions, seeds, out, np.stack(status), float(t_end), float(window_start),
                    time.perf_counter() - t0)  # fmt: skip


def tune_gains(
    speeds: Sequence[float] = SPEEDS,
    sea_states: Sequence[int] = (3, 5),
    seed: int = TUNING_SEED,
    paths: tuple[str, ...] = TUNED_PATHS,
    iterations: int = TUNE_ITERATIONS,
    t_end: float = TUNE_T_END,
    window_start: float = TUNE_WINDOW_START,
) -> dict[tuple[int, float], dict[str, float]]:
    """{(sea state, speed): the tuned gains as ``[controller]`` keys (pitch_Kc, pitch_Ti_s, ...)}:
    the gradient tuner (``towjax.analysis.tune.tune_leaves_per_case`` with ``tuning``'s objective
    and ``prepare``: Adam, straight-through gradients, the exact hardware forward, each trial from
    its own trim) from the Ziegler-Nichols gains, each (sea state, speed) on its own run of the
    sea ``seed``, all in one vmapped optimisation. Gains not in ``paths`` keep their ZN values."""
    import jax.numpy as jnp

    from towjax.analysis import tune

    keys = {"gain": "Kc", "integral_time": "Ti_s", "derivative_time": "Td_s"}
    labels, systems, y0s, options = [], [], [], None
    for ss in sea_states:
        for U in speeds:
            case = build.build_case(_config(Condition("tune", U, {"tow": {"speed_mps": float(U)},
                                                                  "waves": {"sea_state": int(ss)}}),
                                            t_end, window_start), seed)  # fmt: skip
            labels.append((int(ss), float(U)))
            systems.append(case.system)
            y0s.append(case.initial_state)
            options = case.options
    S, Y = _stack(systems), _stack(y0s)
    bounds = tuning.default_parameters()
    initial = jnp.array([[float(tune.get_leaf(s, p)) for p in paths] for s in systems])
    lower = jnp.array([bounds[p][0] for p in paths])
    upper = jnp.array([bounds[p][1] for p in paths])
    res = tune.tune_leaves_per_case(S, Y, window_start, options, paths, initial, lower, upper,
                                    tuning.objective_terms, tuning.prepare, tuning.Weights(),
                                    tune.TuneOptions(learning_rate=TUNE_LEARNING_RATE, max_iterations=iterations,
                                                     patience=iterations))  # fmt: skip
    values = np.asarray(res.parameters)
    out = {}
    for i, (ss, U) in enumerate(labels):
        gains = build.zn_gains(U)
        for path, value in zip(paths, values[i], strict=True):
            _, channel, leaf = path.split(".")
            gains[f"{channel}_{keys[leaf]}"] = float(value)
        out[(ss, U)] = gains
    return out


# -- the findings' rules ------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class Verdict:
    """One finding at one speed: ``finding`` (its key in ``FINDINGS``), ``speed`` [m/s],
    ``holds``, ``measured`` {label: {mean, min, max} in deg or per 100 s} the numbers the rule
    read, ``note`` a line on what decided it."""

    finding: str
    speed: float
    holds: bool
    measured: dict[str, dict[str, float]]
    note: str


# key: (the paper's statement, the rule applied to the ensemble and why)
FINDINGS: dict[str, tuple[str, str]] = {
    "passive_roll_bias": (
        "Fig. 9: the passive system (planes at zero, sea state 2) fails the tilt spec because of a roll bias due "
        "to the offset CG; the roll fluctuations are too small to be resolved",
        "every seed: |roll mean| > 1 deg (the bias alone breaks the +-1 deg spec) and the largest |roll - mean| < "
        "0.05 deg (a twentieth of the spec: not resolved at the figure's scale of tens of degrees)",
    ),
    "passive_pitch_bias": (
        "Fig. 10: the passive system fails the spec because of static pitch biases, with only small fluctuations",
        "every seed: |pitch mean| > 1 deg (the bias alone breaks the spec) and the largest |pitch - mean| < 0.5 deg "
        "(trimming the bias out would leave the tilt inside the +-0.5 deg regulation band, the paper's inference "
        "that feedback 'should easily meet the performance specification')",
    ),
    "pid_spec_ss2": (
        "Figs. 11, 12: with the Ziegler-Nichols PID the system meets the +-1 deg spec at all towing speeds "
        "(sea state 2)",
        "every seed: max |pitch| and max |roll| < 1 deg over the window",
    ),
    "pid_roll_half_deg_ss2": (
        "Fig. 11: no roll excursions beyond +-0.5 deg (sea state 2, PID)",
        "every seed: max |roll| < 0.5 deg over the window",
    ),
    "ss5_roll_held": (
        "Fig. 13: the roll performance specification is still met even in sea state code 5",
        "every seed: max |roll| < 1 deg",
    ),
    "ss5_pitch_lost": (
        "Fig. 13: in sea state 5 the pitch specification is not met",
        "more than half of the seeds: max |pitch| > 1 deg (the +-1 deg spec broken; the paper shows one history)",
    ),
    "ss3_excursions_rare": (
        "Fig. 14: at sea state code 3 the system rarely violates the pitch specification (excursions beyond "
        "+-0.5 deg per 100 s)",
        "mean over the seeds <= 2 pitch excursions per 100 s (at most one in 50 s)",
    ),
    "ss4_excursions_regular": (
        "Fig. 14: at higher sea states the system regularly exceeds the tilt regulation requirements (sea state 4)",
        "mean over the seeds >= 5 pitch excursions per 100 s (one in 20 s or more often: a few wave groups in ten) "
        "and at least one in every seed",
    ),
    "ss5_excursions_regular": (
        "Fig. 14: at higher sea states the system regularly exceeds the tilt regulation requirements (sea state 5)",
        "as at sea state 4: mean >= 5 per 100 s, at least one in every seed",
    ),
    "ss3_remedy": (
        "The tilt regulation requirements can be met, in sea state 3 conditions, by using a longer pigtail length "
        "and/or by tuning the control parameters",
        "at least one remedy (pigtail 75 m or 100 m on a 250 m catenary, on the cable law; the tuned gains; both) "
        "keeps |pitch| and |roll| within +-0.5 deg over the whole window in every seed (cable50: the 50 m pigtail "
        "on the cable law, the longer pigtails' base, not a remedy)",
    ),
    "tuned_beats_zn": (
        "Section VI: 'in practice, one would next tune the control gains' (the issue: gradient-tuned gains better "
        "than Ziegler-Nichols on fresh seas)",
        "sea state 5 (where ZN leaves the band), fresh seeds: the tuned gains' mean J (the tuner's objective, "
        "exact forward run) is lower than "
        "ZN's, and their mean fraction of time with |pitch| or |roll| > 0.5 deg is not higher",
    ),
}

REMEDIES = ("pigtail75", "pigtail100", "tuned3", "tuned3_pigtail75")


def judge(ens: Ensemble, speeds: Sequence[float] = SPEEDS) -> list[Verdict]:
    """Each finding of ``FINDINGS`` at each speed (the rules there), from ``ens`` (``run`` of
    ``standard_conditions``; without the tuned conditions the last finding is left out and the
    remedy uses the pigtails only)."""
    names = {c.name for c in ens.conditions}
    out = []
    for U in speeds:
        d = lambda metric, name, U=U: ens.stat(metric, name, U, DEG)  # noqa: E731
        v = lambda metric, name, U=U: ens.values(metric, name, U)  # noqa: E731
        one, half = 1.0 / DEG, 0.5 / DEG

        m = {"roll mean": d("roll_mean", "passive2"), "max |roll - mean|": d("roll_deviation_max", "passive2")}
        ok = bool(np.all(np.abs(v("roll_mean", "passive2")) > one) and np.all(v("roll_deviation_max", "passive2")
                                                                              < 0.05 / DEG))  # fmt: skip
        out.append(Verdict("passive_roll_bias", U, ok, m, ""))

        m = {"pitch mean": d("pitch_mean", "passive2"), "max |pitch - mean|": d("pitch_deviation_max", "passive2"),
             "pitch std": d("pitch_std", "passive2")}  # fmt: skip
        bias = np.abs(v("pitch_mean", "passive2")) > one
        small = v("pitch_deviation_max", "passive2") < half
        out.append(Verdict("passive_pitch_bias", U, bool(bias.all() and small.all()), m,
                           f"bias beyond 1 deg in {bias.sum()}/{bias.size} seeds, fluctuation within 0.5 deg in "
                           f"{small.sum()}/{small.size}"))  # fmt: skip

        m = {"max |pitch|": d("pitch_max_abs", "pid2"), "max |roll|": d("roll_max_abs", "pid2")}
        met = (v("pitch_max_abs", "pid2") < one) & (v("roll_max_abs", "pid2") < one)
        out.append(Verdict("pid_spec_ss2", U, bool(met.all()), m, f"spec met in {met.sum()}/{met.size} seeds"))

        inside = v("roll_max_abs", "pid2") < half
        out.append(Verdict("pid_roll_half_deg_ss2", U, bool(inside.all()), {"max |roll|": d("roll_max_abs", "pid2")},
                           f"within 0.5 deg in {inside.sum()}/{inside.size} seeds"))  # fmt: skip

        held = v("roll_max_abs", "pid5") < one
        out.append(Verdict("ss5_roll_held", U, bool(held.all()), {"max |roll|": d("roll_max_abs", "pid5")},
                           f"roll within 1 deg in {held.sum()}/{held.size} seeds"))  # fmt: skip
        lost = v("pitch_max_abs", "pid5") > one
        out.append(Verdict("ss5_pitch_lost", U, bool(lost.sum() > lost.size / 2),
                           {"max |pitch|": d("pitch_max_abs", "pid5")},
                           f"pitch beyond 1 deg in {lost.sum()}/{lost.size} seeds"))  # fmt: skip

        rate = lambda name, U=U: ens.stat("pitch_excursions_per_100s", name, U)  # noqa: E731
        r3 = rate("pid3")
        out.append(Verdict("ss3_excursions_rare", U, r3["mean"] <= 2.0, {"excursions / 100 s": r3,
                                                                          "max |pitch|": d("pitch_max_abs", "pid3")},
                           ""))  # fmt: skip
        for ss in (4, 5):
            r = rate(f"pid{ss}")
            ok = r["mean"] >= 5.0 and r["min"] > 0.0
            out.append(Verdict(f"ss{ss}_excursions_regular", U, ok, {"excursions / 100 s": r}, ""))

        m, best = {}, []
        for name in ("pid3",) + tuple(n for n in ("cable50", *REMEDIES) if n in names):
            tilt = np.maximum(v("pitch_max_abs", name), v("roll_max_abs", name))
            m[f"{name}: max tilt"] = {k: x * DEG for k, x in
                                      {"mean": tilt.mean(), "min": tilt.min(), "max": tilt.max()}.items()}  # fmt: skip
            if name in REMEDIES:
                best.append((int((tilt < half).sum()), -float(tilt.mean()), name))
        n_best, _, which = max(best)  # the most seeds within the band, then the smallest mean tilt
        out.append(Verdict("ss3_remedy", U, n_best == len(ens.seeds), m,
                           f"best remedy {which}: within 0.5 deg in {n_best}/{len(ens.seeds)} seeds (ZN, 50 m: "
                           f"{int((np.maximum(v('pitch_max_abs', 'pid3'), v('roll_max_abs', 'pid3')) < half).sum())}"
                           f"/{len(ens.seeds)})"))  # fmt: skip

        if "tuned5" in names:
            m = {"J ZN": ens.stat("objective", "pid5", U), "J tuned": ens.stat("objective", "tuned5", U),
                 "outside 0.5 deg ZN": ens.stat("tilt_outside_half_deg", "pid5", U),
                 "outside 0.5 deg tuned": ens.stat("tilt_outside_half_deg", "tuned5", U)}  # fmt: skip
            ok = (m["J tuned"]["mean"] < m["J ZN"]["mean"]
                  and m["outside 0.5 deg tuned"]["mean"] <= m["outside 0.5 deg ZN"]["mean"])  # fmt: skip
            better = (v("objective", "tuned5") < v("objective", "pid5")).sum()
            out.append(Verdict("tuned_beats_zn", U, bool(ok), m, f"J lower in {better}/{len(ens.seeds)} seeds"))
    return out


__all__ = ["FINDINGS", "FRESH_SEEDS", "REMEDIES", "SPEEDS", "TUNING_SEED", "Condition", "Ensemble", "Verdict",
           "judge", "run", "standard_conditions", "tune_gains"]  # fmt: skip
