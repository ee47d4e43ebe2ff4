"""The numbers of docs/towed_barge_waves.md, from the current code (issue 29: docs that regenerate).

    python docs/make_towed_barge_tables.py            # rewrite the generated blocks of docs/towed_barge_waves.md
    python docs/make_towed_barge_tables.py --check    # exit 1 (and say which) if a block is stale

Each block sits between ``<!-- BEGIN make_towed_barge_tables: NAME -->`` and ``<!-- END ... -->``
markers in the page (``docs/doc_blocks.py``); the prose around them is hand-written. The blocks:

- ``resistance``: seed 002's and seed 003's mean and max tension at 0.509-0.728 m/s under both
  calm-water resistances (constant X'uu, ITTC-1957), run through the sweep engine from the sweep
  files the page names (``sweeps/seed002_speed_resistance.toml``, 8 cases;
  ``sweeps/seed003_speed_resistance_ensemble.toml``, 96 cases: seed 003's 12 starts, mean [min,
  max] over them);
- ``cfd_trends``: the model's side of the seeds' CFD trends: seed 002's towline length
  (``sweeps/seed002_towline_length.toml``) and speed (the constant-resistance half of the sweep
  above, which is ``sweeps/seed002_speed.toml``), seed 003's tow angle and single line on the
  ensemble of 12 starts (``sweeps/seed003_tow_angle_ensemble.toml``, 60 cases, the cases of
  ``benchmarks/studies/seed003_ensemble.py``) and its 25 deg speed trends (the constant half of the
  ensemble sweep above): ensemble means, [min, max] over the starts, and how many starts show a
  change (paired by start). The CFD column and the verdicts are the page's, written here.
- ``hull_form``: seed 002's speed study on the box and on the raked hull
  (``sweeps/seed002_hull_form.toml``, 8 cases);
- ``catenary``: seed 002's towline length on a single line and on the bridle, the massless spring
  against the line given a weight and hung as an elastic catenary (``sweeps/seed002_catenary.toml``,
  48 cases);
- ``forward_speed``: the speed studies with and without the STF forward-speed terms of the
  heave-pitch radiation (``barge.forward_speed``): seed 002 on both hulls
  (``sweeps/seed002_forward_speed.toml``, 24 cases) and seed 003 on the ensemble of 12 starts
  (``sweeps/seed003_forward_speed_ensemble.toml``, 144 cases);
- ``trim_release``: seed 002's speed study in the first 5 s (the 5 deg trim's release) and in the
  20-40 s window, with and without the STF terms (``sweeps/seed002_trim_release.toml``, 16 cases).

The sweeps run once per process (about 2.5 min on 2 cores for all the blocks).

Numbers are rounded (tensions to 1 mN, sway to 1 mm, changes to 0.1 % or 1 %, yaw to 0.1 deg
or 1 mrad) so that round-off of another CPU or BLAS does not change them; a stale block means
that the code's answer changed. The slow test
``tests/repo/test_docs.py::test_towed_barge_page_is_current`` runs ``--check``'s comparison.
"""

from __future__ import annotations

import functools
import itertools
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path

import jax

jax.config.update("jax_enable_x64", True)  # towjax computes in float64; importing it sets nothing

import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from towjax.sweep import load, read_cases, run_sweep  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
import doc_blocks  # noqa: E402
from doc_blocks import BlockPage  # noqa: E402

PAGE = Path(__file__).resolve().parent / "towed_barge_waves.md"
SWEEPS = doc_blocks.ROOT / "sweeps"
SPEEDS = (0.509, 0.582, 0.655, 0.728)
RESISTANCES = ("constant", "ittc1957")
FORWARD_SPEED = ("encounter", "stf_radiation", "stf")  # barge.forward_speed


@functools.cache
def _cases(sweep_file: str) -> pd.DataFrame:
    """The cases table of ``sweeps/<sweep_file>`` run by the sweep engine into a temporary directory."""
    with tempfile.TemporaryDirectory() as tmp:
        run_sweep(load(SWEEPS / sweep_file), tmp, progress=False)
        df = read_cases(tmp)
    bad = df[df["status"] != "ok"]
    if len(bad):
        raise RuntimeError(f"{sweep_file}: {len(bad)} cases failed ({', '.join(sorted(set(bad['status'])))})")
    return df


def _values(df: pd.DataFrame, resistance: str, speed: float, column: str) -> np.ndarray:
    sel = (df["barge_resistance"] == resistance) & np.isclose(df["tow_speed_mps"], speed)
    v = df.loc[sel, column].to_numpy(dtype=float)
    if v.size == 0:
        raise RuntimeError(f"no case at barge.resistance = {resistance!r}, tow.speed_mps = {speed}")
    return v


def _spread(v: np.ndarray) -> str:
    """Mean [min, max] to 1 mN, or the mean alone where the range rounds to one number."""
    lo, hi = f"{v.min():.3f}", f"{v.max():.3f}"
    return f"{v.mean():.3f}" if lo == hi else f"{v.mean():.3f} [{lo}, {hi}]"


def _change(means: list[float], i: int, bold: bool) -> str:
    text = f"{100 * (means[i] / means[0] - 1):+.1f} %"
    return f"**{text}** (CFD {'+24 %' if i == 3 else '+19.54 %'})" if bold else text


def block_resistance() -> str:
    s002 = _cases("seed002_speed_resistance.toml")
    s003 = _cases("seed003_speed_resistance_ensemble.toml")
    rows = [
        "| case, resistance | " + " | ".join(f"{u:.3f} m/s" for u in SPEEDS) + " | 0.509 -> 0.582 | 0.509 -> 0.728 |",
        "|---|---|---|---|---|---|---|",
    ]

    def row(label: str, df: pd.DataFrame, res: str, column: str, bold: int | None) -> str:
        vals = [_values(df, res, u, column) for u in SPEEDS]
        means = [float(v.mean()) for v in vals]
        cells = [f"{_spread(v)} N" for v in vals] + [_change(means, i, bold == i) for i in (1, 3)]
        return f"| {label}, {res} | " + " | ".join(cells) + " |"

    for res in RESISTANCES:
        rows.append(row("002 (1B), mean tension", s002, res, "tension_mean_N", None))
        rows.append(row("002 (1B), max tension", s002, res, "tension_max_N", 3))
    for res in RESISTANCES:
        rows.append(row("003 (2B, 25 deg), mean tension", s003, res, "tension_mean_N", 1))
    for res in RESISTANCES:
        rows.append(row("003 (2B, 25 deg), max tension", s003, res, "tension_max_N", None))
    yaw = [
        " / ".join(f"{_values(s003, res, u, 'yaw_amplitude_deg').mean():.1f}" for res in RESISTANCES) + " deg"
        for u in SPEEDS
    ]
    rows.append("| 003 (2B, 25 deg), yaw amplitude, constant / ittc1957 | " + " | ".join(yaw) + " | | |")
    return "\n".join(rows) + "\n"


def _starts(df: pd.DataFrame, **where: float) -> pd.DataFrame:
    """The rows of ``df`` where each column equals its value, ordered by start (yaw, wave phase)."""
    sel = np.ones(len(df), dtype=bool)
    for col, v in where.items():
        sel &= (df[col] == v).to_numpy() if isinstance(v, str) else np.isclose(df[col], v)
    out = df[sel].sort_values(["barge_initial_yaw_deg", "waves_phase_deg"], kind="stable")
    if len(out) == 0:
        raise RuntimeError(f"no case at {where}")
    return out


def _pct(a: float, b: float) -> float:
    return 100.0 * (b / a - 1.0)


FLAT = 1.0  # % : a change within 1 % counts as flat (issue 25's reading of the trends)


def verdict(cfd: float, model: float) -> str:
    """Whether the model's change [%] agrees with the CFD's: "**no**" where it is flat or of the
    other sign, "yes" where its size is within a factor of 2 of the CFD's, else the direction and
    how many times the CFD's size it is."""
    if abs(model) <= FLAT or (model > 0) != (cfd > 0):
        return "**no**"
    ratio = model / cfd
    if 0.5 <= ratio <= 2.0:
        return f"yes ({ratio:.1f} times the size)"
    return f"direction yes, {ratio:.1f} times the size"


def block_cfd_trends() -> str:
    length = _cases("seed002_towline_length.toml")
    speed2 = _cases("seed002_speed_resistance.toml")
    angle = _cases("seed003_tow_angle_ensemble.toml")
    speed3 = _cases("seed003_speed_resistance_ensemble.toml")

    def at(df: pd.DataFrame, col: str, **where: float) -> float:
        return float(_starts(df, **where)[col].mean())

    def l2(col: str, a: float, b: float) -> float:
        va, vb = (at(length, col, tow_towline_length_over_L=x) for x in (a, b))
        return _pct(va, vb)

    def u2(col: str) -> float:
        kw = {"barge_resistance": "constant"}
        v0, v1 = at(speed2, col, tow_speed_mps=0.509, **kw), at(speed2, col, tow_speed_mps=0.728, **kw)
        return _pct(v0, v1)

    def row(label: str, cfd: float, model: float, note: str = "") -> str:
        return f"| {label} | {cfd:+g} % | {model:+.1f} %{note} | {verdict(cfd, model)} |"

    ang = {a: _starts(angle, bridle_legs=2, bridle_tow_angle_deg=a) for a in (5.0, 15.0, 25.0, 35.0)}
    single = _starts(angle, bridle_legs=0)
    spd = {u: _starts(speed3, barge_resistance="constant", tow_speed_mps=u) for u in (0.509, 0.582, 0.655, 0.728)}

    def v(rows: pd.DataFrame, col: str) -> np.ndarray:
        return rows[col].to_numpy(dtype=float)

    def trend(a: pd.DataFrame, b: pd.DataFrame, col: str, sign: int) -> tuple[float, int]:
        """The ensemble means' change a -> b [%] and the starts whose b / a - 1 has ``sign``."""
        return _pct(v(a, col).mean(), v(b, col).mean()), int(np.sum(np.sign(v(b, col) / v(a, col) - 1.0) == sign))

    n = len(single)
    sway = ", ".join(_spread(v(ang[a], "sway_amplitude_m")) for a in ang)
    sway_chg, sway_up = trend(ang[5.0], ang[35.0], "sway_amplitude_m", 1)
    bs_chg, bs_less = trend(single, ang[25.0], "sway_amplitude_m", -1)
    _, yaw_less = trend(single, ang[25.0], "yaw_amplitude_deg", -1)
    yaw_less_text = "every start" if yaw_less == n else f"{yaw_less} of {n} starts"
    yaw_b, yaw_s = (np.deg2rad(v(r, "yaw_amplitude_deg").mean()) for r in (ang[25.0], single))
    p_chg, p_up = trend(ang[25.0], ang[35.0], "pitch_amplitude_deg", 1)
    t_chg, t_up = trend(spd[0.509], spd[0.582], "tension_mean_N", 1)
    h_chg, h_down = trend(spd[0.655], spd[0.728], "heave_amplitude_m", -1)
    q_chg, q_down = trend(spd[0.655], spd[0.728], "pitch_amplitude_deg", -1)
    tension_l = l2("tension_max_N", 1.0, 2.0)
    sway_verdict = "yes" if sway_chg < -FLAT and n - sway_up >= 9 else "**no**"
    bs_verdict = "yes" if bs_chg < -FLAT and bs_less >= 9 else "**no**"
    yaw_verdict = "yes" if yaw_less >= 9 else "**no**"
    rows = [
        "| seed, change | CFD | model | agrees? |",
        "|---|---|---|---|",
        row("002, heave, l' = 1 -> 3 L", 17.7, l2("heave_amplitude_m", 1.0, 3.0)),
        row("002, pitch, l' = 1 -> 3 L", -7.4, l2("pitch_amplitude_deg", 1.0, 3.0)),
        f"| 002, max tension, l' = 1 -> 2 L | +8.5 % (\"insignificant\") | {tension_l:+.1f} % | "
        f"{'yes (insignificant)' if abs(tension_l) <= 8.5 else '**no**'} |",
        row("002, heave, 0.509 -> 0.728 m/s", 40.46, u2("heave_amplitude_m")),
        row("002, pitch, 0.509 -> 0.728 m/s", -35.94, u2("pitch_amplitude_deg")),
        row("002, tension, 0.509 -> 0.728 m/s", 24.0, u2("tension_max_N"), " (max)"),
        f"| 003, sway against tow angle 5 -> 35 deg (ensemble) | falls (0.31 m at 5 deg) | {sway} m at 5, 15, 25, "
        f"35 deg: {sway_chg:+.0f} %, rising in {sway_up} of {n} starts | {sway_verdict} |",
        "| 003, 25 deg bridle vs single line (ensemble) | sways far less | sway "
        f"{_spread(v(ang[25.0], 'sway_amplitude_m'))} vs {_spread(v(single, 'sway_amplitude_m'))} m "
        f"({bs_chg:+.0f} %; less in {bs_less} of {n} starts); yaw amplitude {yaw_b:.3f} vs {yaw_s:.3f} rad, "
        f"smaller in {yaw_less_text} | {bs_verdict} for sway (yaw: {yaw_verdict}) |",
        row("003, pitch, 25 -> 35 deg (ensemble)", 12.1, p_chg, f" ({p_up} of {n} starts)"),
        row("003, tension, 0.509 -> 0.582 m/s (25 deg, ensemble)", 19.54, t_chg,
            f" (mean tension {_spread(v(spd[0.509], 'tension_mean_N'))} -> {_spread(v(spd[0.582], 'tension_mean_N'))} "
            f"N; {t_up} of {n} starts)"),
        row("003, heave, 0.655 -> 0.728 m/s (ensemble)", -2.26, h_chg, f" ({h_down} of {n} starts)"),
        row("003, pitch, 0.655 -> 0.728 m/s (ensemble)", -10.2, q_chg, f" ({q_down} of {n} starts)"),
    ]
    return "\n".join(rows) + "\n"


def block_hull_form() -> str:
    """Seed 002's speed study on the box and on the raked hull (``sweeps/seed002_hull_form.toml``):
    heave and pitch amplitude and max tension at each speed, and their change 0.509 -> 0.728 m/s
    against the CFD's."""
    df = _cases("seed002_hull_form.toml")
    cfd = {"heave_amplitude_m": 40.46, "pitch_amplitude_deg": -35.94, "tension_max_N": 24.0}
    label = {"heave_amplitude_m": "heave amplitude [mm]", "pitch_amplitude_deg": "pitch amplitude [deg]",
             "tension_max_N": "max tension [N]"}  # fmt: skip
    scale = {"heave_amplitude_m": 1e3, "pitch_amplitude_deg": 1.0, "tension_max_N": 1.0}
    rows = ["| quantity, hull | 0.509 m/s | 0.582 m/s | 0.655 m/s | 0.728 m/s | 0.509 -> 0.728 | CFD |",
            "|---|---|---|---|---|---|---|"]  # fmt: skip
    for col in cfd:
        for form in ("box", "raked"):
            vals = [float(_starts(df, barge_hull_form=form, tow_speed_mps=u)[col].mean()) for u in SPEEDS]
            cells = " | ".join(f"{scale[col] * x:.3f}" for x in vals)
            rows.append(f"| {label[col]}, {form} | {cells} | {_pct(vals[0], vals[-1]):+.1f} % | {cfd[col]:+g} % |")
    return "\n".join(rows) + "\n"


def block_catenary() -> str:
    """Seed 002's length study on a single line and on the bridle, the massless spring against
    weighted catenaries (``sweeps/seed002_catenary.toml``): heave and pitch amplitudes at 1 L and
    their change to 3 L, the max tension's change 1 -> 2 L, against the CFD's."""
    df = _cases("seed002_catenary.toml")
    rows = ["| tow, line (w_s [N/m]), bow point height | heave at 1 L [mm] | heave 1 -> 3 L | pitch at 1 L [deg] | "
            "pitch 1 -> 3 L | max tension at 1 L [N] | max tension 1 -> 2 L |",
            "|---|---|---|---|---|---|---|",
            "| CFD (seed 002, bridle) | | +17.7 % | | -7.4 % | | +8.5 % |"]  # fmt: skip
    lines = df[["tow_towline", "tow_towline_weight_N_per_m"]].drop_duplicates().itertuples(index=False)
    for legs, (line, weight) in itertools.product((0, 2), list(lines)):
        for height in sorted(set(df["tow_tow_point_height_m"])):
            at = {n: _starts(df, bridle_legs=legs, tow_towline_weight_N_per_m=weight, tow_tow_point_height_m=height,
                             tow_towline_length_over_L=n) for n in (1.0, 2.0, 3.0)}  # fmt: skip
            h, p, t = ([float(at[n][c].mean()) for n in (1.0, 2.0, 3.0)]
                       for c in ("heave_amplitude_m", "pitch_amplitude_deg", "tension_max_N"))  # fmt: skip
            name = ("bridle" if legs == 2 else "single line") + ", " + (
                "spring" if line == "spring" else f"catenary ({weight:g})")
            rows.append(f"| {name}, {height:g} m | {1e3 * h[0]:.3f} | {_pct(h[0], h[2]):+.2f} % | {p[0]:.3f} | "
                        f"{_pct(p[0], p[2]):+.2f} % | {t[0]:.3f} | {_pct(t[0], t[1]):+.2f} % |")  # fmt: skip
    return "\n".join(rows) + "\n"


def block_forward_speed() -> str:
    """The speed studies with and without STF's forward-speed radiation terms: seed 002's heave,
    pitch and max tension at each speed on both hulls (``sweeps/seed002_forward_speed.toml``) and
    seed 003's ensemble means over 12 starts with the changes the CFD gives and how many starts
    show the CFD's direction (``sweeps/seed003_forward_speed_ensemble.toml``)."""
    s002 = _cases("seed002_forward_speed.toml")
    label = {"heave_amplitude_m": "heave amplitude [mm]", "pitch_amplitude_deg": "pitch amplitude [deg]",
             "tension_max_N": "max tension [N]", "tension_mean_N": "mean tension [N]"}  # fmt: skip
    scale = {"heave_amplitude_m": 1e3, "pitch_amplitude_deg": 1.0, "tension_max_N": 1.0, "tension_mean_N": 1.0}
    cfd002 = {"heave_amplitude_m": 40.46, "pitch_amplitude_deg": -35.94, "tension_max_N": 24.0}
    rows = ["| seed, quantity, hull, radiation | 0.509 m/s | 0.582 m/s | 0.655 m/s | 0.728 m/s | change | CFD |",
            "|---|---|---|---|---|---|---|"]  # fmt: skip
    for col, form, fs in itertools.product(cfd002, ("raked", "box"), FORWARD_SPEED):
        vals = [float(_starts(s002, barge_hull_form=form, barge_forward_speed=fs, tow_speed_mps=u)[col].mean())
                for u in SPEEDS]  # fmt: skip
        cells = " | ".join(f"{scale[col] * x:.3f}" for x in vals)
        rows.append(f"| 002, {label[col]}, {form}, {fs} | {cells} | 0.509 -> 0.728: {_pct(vals[0], vals[-1]):+.1f} % "
                    f"| {cfd002[col]:+g} % |")  # fmt: skip
    s003 = _cases("seed003_forward_speed_ensemble.toml")
    cfd003 = {"heave_amplitude_m": (-2.26, 2, 3), "pitch_amplitude_deg": (-10.2, 2, 3),
              "tension_mean_N": (19.54, 0, 1)}  # fmt: skip
    for col, fs in itertools.product(cfd003, FORWARD_SPEED):
        cfd, a, b = cfd003[col]
        runs = [_starts(s003, barge_forward_speed=fs, tow_speed_mps=u)[col].to_numpy(dtype=float) for u in SPEEDS]
        means = [float(v.mean()) for v in runs]
        showing = int(np.sum(np.sign(runs[b] - runs[a]) == np.sign(cfd)))
        cells = " | ".join(f"{scale[col] * x:.3f}" for x in means)
        change = f"{SPEEDS[a]:.3f} -> {SPEEDS[b]:.3f}: {_pct(means[a], means[b]):+.1f} %"
        rows.append(f"| 003 (12 starts), {label[col]}, raked, {fs} | {cells} | {change} ({showing} of "
                    f"{len(runs[a])} starts) | {cfd:+g} % |")  # fmt: skip
    return "\n".join(rows) + "\n"


def block_trim_release() -> str:
    """Seed 002's heave and pitch amplitudes at each speed in the trim's release (0-5 s) and in the
    steady window (20-40 s), with and without STF's terms (``sweeps/seed002_trim_release.toml``)."""
    df = _cases("seed002_trim_release.toml")
    rows = ["| window, radiation | quantity | 0.509 m/s | 0.582 m/s | 0.655 m/s | 0.728 m/s | 0.509 -> 0.728 | CFD |",
            "|---|---|---|---|---|---|---|---|"]  # fmt: skip
    for t_end, label in ((5.0, "0-5 s"), (40.0, "20-40 s")):
        for fs in ("encounter", "stf"):
            for col, name, scale, cfd in (("heave_amplitude_m", "heave [mm]", 1e3, "+40.46 %"),
                                          ("pitch_amplitude_deg", "pitch [deg]", 1.0, "-35.94 %")):  # fmt: skip
                at = {"simulation_t_end_s": t_end, "barge_forward_speed": fs}
                vals = [float(_starts(df, **at, tow_speed_mps=u)[col].mean()) for u in SPEEDS]
                cells = " | ".join(f"{scale * x:.3f}" for x in vals)
                rows.append(f"| {label}, {fs} | {name} | {cells} | {_pct(vals[0], vals[-1]):+.1f} % | {cfd} |")
    return "\n".join(rows) + "\n"


BLOCKS: dict[str, Callable[[], str]] = {
    "resistance": block_resistance,
    "cfd_trends": block_cfd_trends,
    "hull_form": block_hull_form,
    "catenary": block_catenary,
    "forward_speed": block_forward_speed,
    "trim_release": block_trim_release,
}
PAGE_BLOCKS = BlockPage(PAGE, "make_towed_barge_tables", BLOCKS)


def main(argv: list[str] | None = None) -> int:
    return doc_blocks.main(PAGE_BLOCKS, argv, __doc__.splitlines()[0])


if __name__ == "__main__":
    raise SystemExit(main())
