"""The numbers of docs/stability.md, from the current code (issue 29: docs that regenerate).

    python docs/make_stability_tables.py            # rewrite the generated blocks of docs/stability.md
    python docs/make_stability_tables.py --check    # exit 1 (and say which) if a block is stale
    python docs/make_stability_tables.py --figures  # also redraw docs/stability/*.png (200 x 200)

Each block sits between ``<!-- BEGIN make_stability_tables: NAME -->`` and ``<!-- END ... -->``
markers in the page; the prose around them is hand-written and quotes nothing the blocks do
not hold. The blocks, all on the seed 000 scenario's default case (2B, SL 0.66, l' = 2,
l'B = 0.5, l'T = -0.44, autopilot G1 = 5, G2 = 10 s) unless the block says otherwise:

- ``rudder``: the rudder model's linear derivatives at straight running (``jax.jacfwd``) against
  Table 2's, and what they add to the tug's hull derivatives;
- ``eigenvalues``: eq. (50), eq. (50) with the steering machine, the Jacobian of the nonlinear
  model with a light line (N = 2) and the real line (N = 30), and eq. (50) with the printed E12, E15;
- ``shares``: the stable share of each plane of Figs. 11 and 12 on 200 x 200 grids;
- ``section6``: the stable shares on the tests' 40 x 40 grids that section 6's table quotes;
- ``jacobian``: eq. (50)'s stable share of Fig. 11's plane against the real line's Jacobian, 16 x 16;
- ``rates``: the light line's nonlinear growth and decay rates against eq. (50)'s on either side
  of 2B's boundary (600 s runs, as ``tests/systems/tug_towline_barge/test_stability.py`` does them).

Numbers are rounded so that round-off of another CPU or BLAS does not change them; a stale block
means that the code's answer changed. The slow test ``tests/repo/test_docs.py::
test_stability_page_is_current`` runs ``--check``'s comparison.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from pathlib import Path

import jax

jax.config.update("jax_enable_x64", True)  # towjax computes in float64; importing it sets nothing

import equinox as eqx  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

from towjax import build_case  # noqa: E402
from towjax.systems import tug_towline_barge as ttb  # noqa: E402
from towjax.systems.tug_towline_barge import linear as st  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
import doc_blocks  # noqa: E402
from doc_blocks import BlockPage  # noqa: E402

PAGE = Path(__file__).resolve().parent / "stability.md"
LIGHT_LINE = st.LIGHT_LINE  # the paper's light line (towjax.systems.tug_towline_barge.linear)


def _system(*overrides: str) -> ttb.TowingSystem:
    return build_case(system="tug_towline_barge", overrides=list(overrides)).system


def _c(z: complex, digits: int = 4) -> str:
    """A complex eigenvalue (or a conjugate pair, upper half) as the page writes it."""
    real, im = f"{round(z.real, digits):+.{digits}f}", abs(round(z.imag, digits))
    return real if im == 0.0 else f"{real} +- {im:.{digits}f}i"


def _ordered(lam: np.ndarray, digits: int = 4) -> str:
    """Eigenvalues as the page writes them: pairs once (upper half), from the most damped to the
    least stable, which is in bold."""
    lam = np.asarray(lam)
    lam = lam[lam.imag >= -1e-12]
    lam = lam[np.argsort(lam.real)]
    parts = [_c(complex(z), digits) for z in lam]
    parts[-1] = f"**{parts[-1]}**"
    return ", ".join(parts)


@eqx.filter_jit
def _eq50(s: ttb.TowingSystem) -> dict[str, tuple[jax.Array, jax.Array]]:
    U = ttb.straight_towing_speed(s)
    return {
        "instant": st.eq50_margin(s, U),
        "steering": st.eq50_margin(s, U, steering=True),
        "printed": st.eq50_margin(s, U, steering=True, printed=True),
    }


_modes = eqx.filter_jit(st.autodiff_modes)


def block_rudder() -> str:
    s = _system()
    U = float(ttb.straight_towing_speed(s))
    d = {k: float(v) for k, v in st.rudder_linear_derivatives(s, U).items()}
    tug, rho = s.tug, float(s.rho)
    q = 0.5 * rho * float(tug.length) * float(tug.draft) * U * U
    L = float(tug.length)
    hull = [float(x) for x in st._hull_linear(tug, s.rho, jnp.asarray(U))]  # Yv, Yr, Nv, Nr (SI)
    added = [d["Yv"], d["Yr"], d["Nv"], d["Nr"]]
    scale = [q / U, q * L / U, q * L / U, q * L * L / U]  # Y'v, Y'r, N'v, N'r denominators
    rows = [
        "| | Y'delta | N'delta | N'/Y' |",
        "|---|---|---|---|",
        "| Table 2 | -0.05 | 0.025 | -0.5 |",
        f"| rudder model at U = {U:.3f} m/s | {d['Ydelta_prime']:.3f} | {d['Ndelta_prime']:+.3f} | "
        f"{d['Ndelta_prime'] / d['Ydelta_prime']:.2f} |",
        "",
        "What the rudder model adds to the tug's hull derivatives (primed, Table 4 scaling with L1, d1, U):",
        "",
        "| | Y'v | Y'r | N'v | N'r |",
        "|---|---|---|---|---|",
        "| hull (Table 2) | " + " | ".join(f"{h / c:+.3f}" for h, c in zip(hull, scale, strict=True)) + " |",
        "| rudder model | " + " | ".join(f"{a / c:+.3f}" for a, c in zip(added, scale, strict=True)) + " |",
    ]
    return "\n".join(rows) + "\n"


def block_eigenvalues() -> str:
    s = _system()
    v = _eq50(s)
    lam7 = np.asarray(v["instant"][1])
    lam8 = np.asarray(v["steering"][1])
    lamp = np.asarray(v["printed"][1])
    light = _system("towline.nodes=2", *LIGHT_LINE)
    ml = _modes(light, ttb.straight_towing_speed(light))
    lam_l, w_l = np.asarray(ml["eigenvalues"]), np.asarray(ml["line_weight"])
    lam8_l = np.asarray(_eq50(light)["steering"][1])
    dist = np.abs(lam8_l[:, None] - lam_l[None, :])  # eq. (50)'s eigenvalues against the Jacobian's
    gap = dist.min(axis=1)
    extra = lam_l[dist.min(axis=0) > 1e-6]
    surge_l = extra[np.abs(extra.imag) <= 10.0]
    line_l = extra[(np.abs(extra.imag) > 10.0) & (extra.imag > 0)]
    mr = _modes(s, ttb.straight_towing_speed(s))
    lam_r, w_r = np.asarray(mr["eigenvalues"]), np.asarray(mr["line_weight"])
    ships = lam_r[w_r <= 0.9]
    line_r = lam_r[(w_r > 0.9) & (lam_r.imag > 0)]
    surge_r = ships[np.argmin(np.abs(ships - surge_l[0]))]  # the light line's surge mode, moved by the line
    ships_wo = ships[ships != surge_r]
    N = int(s.towline.n_nodes)
    rows = [
        "| | eigenvalues [1/s] |",
        "|---|---|",
        f"| (50), 7 x 7, instantaneous autopilot | {_ordered(lam7)} |",
        f"| (50) + steering machine (8 x 8, delta' = (delta_cmd - delta)/{float(s.rudder.time_constant):g} s) | "
        f"{_ordered(lam8)} |",
        f"| Jacobian, light line (N = 2, 1e-3 kg/m, CD = CF = kF = 0) | the 8 above to {np.max(gap):.0e}, plus "
        f"surge {_c(complex(surge_l[0]))} and 2 N line modes "
        + ", ".join(f"+-{abs(z.imag):.0f}i" for z in sorted(line_l, key=lambda z: abs(z.imag)))
        + f" (bending weight {np.min(w_l[np.abs(lam_l.imag) > 10.0]):.2f}) |",
        f"| Jacobian, real line (N = {N}, {float(s.towline.mass_per_length):g} kg/m, CD = "
        f"{float(s.towline.CD):g}, kF = {float(s.towline.kF):g}) | {_ordered(ships_wo)}, surge "
        f"{_c(complex(surge_r))}, and {2 * N} line modes (Re {np.min(line_r.real):.0e}..{np.max(line_r.real):.0e}, "
        f"Im {np.min(line_r.imag):.2f}..{np.max(line_r.imag):.2f} rad/s, bending weight "
        f"> {np.floor(np.min(w_r[w_r > 0.9]) * 100) / 100:.2f}) |",
        f"| (50) with the printed E12, E15 (+ steering machine) | {_ordered(lamp)} |",
    ]
    return "\n".join(rows) + "\n"


def _shares(n: int, rudder_derivatives: str = "model") -> dict[tuple[str, str, bool], float]:
    out = {}
    for plane in ("lprime-lB", "lT-lB"):
        for barge in ("2B", "2Bs"):
            for ap in (False, True):
                s = _system(f"barge.preset={barge}", f"autopilot.engaged={str(ap).lower()}")
                batch, _ = st.plane_grid(s, plane, n)
                m = np.asarray(st.stability_batch(batch, rudder_derivatives=rudder_derivatives)["margin_eq50"])
                out[plane, barge, ap] = 100.0 * float(np.mean(m < 0))
    return out


def block_shares() -> str:
    import time

    t0 = time.perf_counter()
    sh = _shares(200)
    print(f"shares: 8 diagrams of 200 x 200 in {time.perf_counter() - t0:.1f} s (building, compiling once per "
          "barge and autopilot setting, running)", file=sys.stderr)  # fmt: skip
    rows = ["| | autopilot off | autopilot on |", "|---|---|---|"]
    for plane, fig in (("lprime-lB", "Fig. 11"), ("lT-lB", "Fig. 12")):
        for barge in ("2B", "2Bs"):
            rows.append(f"| {fig}, {barge} | {sh[plane, barge, False]:.1f} % | {sh[plane, barge, True]:.1f} % |")
    return "\n".join(rows) + "\n"


def block_section6() -> str:
    rows = [
        "| rudder derivatives | plane | barge | autopilot off | autopilot on |",
        "|---|---|---|---|---|",
    ]
    for rd in ("model", "table2"):
        sh = _shares(40, rd)
        for plane in ("lprime-lB", "lT-lB"):
            for barge in ("2B", "2Bs"):
                rows.append(f"| {rd} | {plane} | {barge} | {sh[plane, barge, False]:.1f} % | "
                            f"{sh[plane, barge, True]:.1f} % |")  # fmt: skip
    return "\n".join(rows) + "\n"


def block_jacobian() -> str:
    """Eq. (50) against the Jacobian of the nonlinear model with the real line (ship modes), on
    16 x 16 grids of Fig. 11's plane: the stable shares."""
    rows = ["| barge | eq. (50) | Jacobian, real line (N = 30), ship modes |", "|---|---|---|"]
    for barge in ("2B", "2Bs"):
        s = _system(f"barge.preset={barge}")
        batch, _ = st.plane_grid(s, "lprime-lB", 16)
        out = st.stability_batch(batch, autodiff=True)
        eq50 = 100.0 * float(np.mean(np.asarray(out["margin_eq50"]) < 0))
        jac = 100.0 * float(np.mean(np.asarray(out["margin_autodiff_ships"]) < 0))
        rows.append(f"| {barge} | {eq50:.1f} % | {jac:.1f} % |")
    return "\n".join(rows) + "\n"


def block_rates() -> str:
    rows = [
        "| l'B | eq. (50) + steering [1/s] | nonlinear, N = 2 line of 1 kg/m, fitted [1/s] |",
        "|---|---|---|",
    ]
    # as tests/systems/tug_towline_barge/test_stability.py::test_small_perturbation_grows_or_decays_at_the_linear_rate
    for lB in (1.2, 1.8):
        s = _system("towline.nodes=2", "towline.mass_per_length=1.0", "towline.kF=0", "towline.CD=0",
                    "towline.CF=0", f"tow_points.barge_over_L2={lB}")  # fmt: skip
        margin = float(_eq50(s)["steering"][0])
        rate = st.nonlinear_growth_rate(s)["rate"]
        rows.append(f"| {lB:g} | {margin:+.5f} | {rate:+.5f} |")
    return "\n".join(rows) + "\n"


BLOCKS: dict[str, Callable[[], str]] = {
    "rudder": block_rudder,
    "eigenvalues": block_eigenvalues,
    "shares": block_shares,
    "section6": block_section6,
    "jacobian": block_jacobian,
    "rates": block_rates,
}


PAGE_BLOCKS = BlockPage(PAGE, "make_stability_tables", BLOCKS)
render, stale_blocks = PAGE_BLOCKS.render, PAGE_BLOCKS.stale_blocks
COMMAND = PAGE_BLOCKS.command


def figures() -> None:
    from towjax.cli import main as cli

    out = PAGE.parent / "stability"
    for fig, plane in (("fig11", "lprime-lB"), ("fig12", "lT-lB")):
        for barge in ("2B", "2Bs"):
            name = f"{fig}_{barge}"
            tmp = out / f"{name}.parquet"
            cli(["stability", "--barge", barge, "--plane", plane, "--n", "200", "-o", str(tmp),
                 "--plot", str(out / f"{name}.png"), "--quiet"])  # fmt: skip
            tmp.unlink(missing_ok=True)


def main(argv: list[str] | None = None) -> int:
    ap = doc_blocks.parser(PAGE_BLOCKS, __doc__.splitlines()[0])
    ap.add_argument("--figures", action="store_true", help="also redraw docs/stability/*.png")
    args = ap.parse_args(argv)
    rc = doc_blocks.run(PAGE_BLOCKS, args)
    if args.figures and not args.check:
        figures()
    return rc


if __name__ == "__main__":
    raise SystemExit(main())
