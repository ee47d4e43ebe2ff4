"""The towfish's low-speed stability (issue 24, docs/towfish_low_speed.md): the linearised steady
tow at 1, 1.5, 2 and 3 m/s, passive and trimmed with the planes held, with and without the
pigtail's lumped normal drag (``pigtail.normal_drag = 0``: the model before issue 24's fix);
the least stable modes, their shapes, each force's share of the eigenvalue and its power into
the mode, and the growth rate's sensitivity to the coefficients (trim solved again).

    python benchmarks/studies/towfish_low_speed.py            # every table (about 4 min on a shared 2-core CPU)
    python benchmarks/studies/towfish_low_speed.py --quick    # 1 and 2 m/s, no coefficient table

Measurements from ``towjax.systems.towfish_two_stage.diagnosis`` (which prints nothing). The tables
print as they are measured and go, through ``benchmarks/report.py``, to
``benchmarks/results/towfish_low_speed.{md,json}`` (``towfish_low_speed_quick`` with ``--quick``;
``--out DIR`` names the folder); the .json holds the numbers (complex ones as [real, imaginary]).
"""

from __future__ import annotations

import argparse
import builtins
import sys
from pathlib import Path

import jax

jax.config.update("jax_enable_x64", True)

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # benchmarks/: report.py
import report  # noqa: E402

from towjax.systems.towfish_two_stage import build  # noqa: E402
from towjax.systems.towfish_two_stage import diagnosis as dg  # noqa: E402

MODELS = {"before (no pigtail drag)": {"normal_drag": 0.0}, "after (lumped pigtail drag)": {}}
COEFFICIENTS = {
    "hull CD0": lambda s: s.hull.cd0,
    "hull CLa": lambda s: s.hull.cl_alpha,
    "hull Cma": lambda s: s.hull.cm_alpha,
    "added mass (Munk)": lambda s: s.hull.added_mass,
    "fin CLa": lambda s: s.fins.cl_alpha,
    "fin area": lambda s: s.fins.area,
    "fin positions": lambda s: s.fins.position,
    "r_cg": lambda s: s.hull.r_cg,
    "pigtail stiffness": lambda s: s.tow.stiffness,
    "pigtail damping": lambda s: s.tow.damping,
    "pigtail drag area": lambda s: s.tow.pigtail_drag_area,
    "depressor drag area": lambda s: s.tow.depressor_drag_area,
    "catenary drag area": lambda s: s.tow.link_drag_area,
}


def system_for(speed: float, free: str, pigtail: dict) -> object:
    cfg = build.merged({"tow": {"speed_mps": speed}, "controller": {"feedback": free == "planes"},
                        "pigtail": pigtail})  # fmt: skip
    return build.parameters(cfg)


def fmt(z: complex) -> str:
    return f"{z.real:+.4f} {'+-' if abs(z.imag) > 1e-12 else '  '} {abs(z.imag):.4f}i"


def fmt_share(z: complex) -> str:
    return f"{z.real:+.4f} {z.imag:+.4f}i"


def _c(z: complex) -> list[float]:
    """A complex number for the JSON record: [real, imaginary]."""
    z = complex(z)
    return [z.real, z.imag]


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--out", default=str(Path(__file__).resolve().parents[1] / "results"),
                    help="folder of towfish_low_speed[_quick].{md,json}")  # fmt: skip
    args = ap.parse_args(argv)
    speeds = (1.0, 2.0) if args.quick else (1.0, 1.5, 2.0, 3.0)
    lines: list[str] = []

    def emit(text: str = "") -> None:
        """Print a table line as it is measured, and keep it for the report."""
        builtins.print(text, flush=True)
        lines.extend(text.split("\n"))

    record: dict = {"speeds_mps": list(speeds), "quick": args.quick, "models": {}}
    for label, pigtail in MODELS.items():
        rec = record["models"][label] = {"pigtail": pigtail, "steady": [], "modes": [], "sensitivity": {}}
        emit(f"\n## {label}: least stable eigenvalues [1/s] (calm water, spring pigtail, planes held)\n")
        emit("| speed | tow | 1st | 2nd (if distinct) | 3rd | chord to the depressor [m] (x, z) | pull [N] |")
        emit("|---|---|---|---|---|---|---|")
        lins = {}
        for U in speeds:
            for free in ("planes", "attitude"):
                system = system_for(U, free, pigtail)
                lin = dg.linearise(system, free)
                lins[U, free] = (lin, dg.steady_tow(system, free)[1])
                ev = [z for z in lin.eigenvalues if z.imag >= -1e-12][:3]
                y = lin.state
                d = np.asarray(y["depressor"]["position"]) - np.asarray(y["fish"]["position"])
                pull = float(system.outputs(0.0, y)["pigtail_tension"])
                tow = "trimmed" if free == "planes" else "passive"
                emit(f"| {U:g} m/s | {tow} | " + " | ".join(fmt(complex(z)) for z in ev)
                     + f" | ({d[0]:.1f}, {d[2]:.1f}) | {pull:.1f} |")  # fmt: skip
                rec["steady"].append({"speed_mps": U, "tow": tow, "least_stable": [_c(z) for z in ev],
                                      "chord_x_m": float(d[0]), "chord_z_m": float(d[2]), "pull_N": pull})  # fmt: skip
        for (U, free), (lin, held) in lins.items():
            if U not in (1.0, 2.0):
                continue
            tow = "trimmed" if free == "planes" else "passive"
            osc = [i for i, z in enumerate(lin.eigenvalues) if z.imag > 1e-9]
            modes = sorted({0, *(osc[:1])})
            for m in modes:
                lam = complex(lin.eigenvalues[m])
                emit(f"\n### {label}, {U:g} m/s, {tow}: mode {fmt(lam)}\n")
                shape = dg.mode_shape(lin, m, 8)
                emit("shape: " + ", ".join(f"{k} {v:.3f}" for k, v in shape))
                shares = dg.eigenvalue_shares(lin, m)
                power = dg.energy_flow(held, lin, m)
                rec["modes"].append({"speed_mps": U, "tow": tow, "eigenvalue": _c(lam),
                                     "shape": [[k, float(v)] for k, v in shape],
                                     "shares": {k: _c(v) for k, v in shares.items()},
                                     "power": {k: float(v) for k, v in power.items()}})  # fmt: skip
                emit("\n| force | share of lambda, d lambda / d s_k | power into the mode [1/s] |")
                emit("|---|---|---|")
                for k in (*dg.COMPONENTS, "kinematics and link", "inertia (residual)"):
                    sh = fmt_share(shares[k]) if k in shares else ""
                    pw = f"{power[k]:+.4f}" if k in power else ""
                    emit(f"| {k} | {sh} | {pw} |")
                emit(f"| sum | {fmt(sum(shares.values()))} | {power['growth rate']:+.4f} |")
        if args.quick:
            continue
        emit(f"\n### {label}: d sigma / d ln p of the least stable mode at 1 m/s (trim solved again, +-2 %)\n")
        emit("| coefficient | trimmed: sigma, d sigma / d ln p [1/s] | passive |")
        emit("|---|---|---|")
        for name, where in COEFFICIENTS.items():
            cells = []
            for free in ("planes", "attitude"):
                base, sens = dg.coefficient_sensitivity(system_for(1.0, free, pigtail), where, free)
                cells.append(f"{base:+.4f}, {sens:+.4f}")
                rec["sensitivity"].setdefault(name, {})["trimmed" if free == "planes" else "passive"] = {
                    "sigma": float(base), "d_sigma_d_ln_p": float(sens)}
            emit(f"| {name} | " + " | ".join(cells) + " |")
    stem = "towfish_low_speed" + ("_quick" if args.quick else "")
    report.write_report(args.out, stem, record, lines, echo=False)  # printed as measured


if __name__ == "__main__":
    main()
