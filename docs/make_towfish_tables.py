"""The numbers of docs/towfish_low_speed.md, from the current code (issue 29: docs that regenerate).

    python docs/make_towfish_tables.py            # rewrite the generated blocks of docs/towfish_low_speed.md
    python docs/make_towfish_tables.py --check    # exit 1 (and say which) if a block is stale

Each block sits between ``<!-- BEGIN make_towfish_tables: NAME -->`` and ``<!-- END ... -->``
markers in the page (``docs/doc_blocks.py``); the prose around them is hand-written. The blocks,
the linearised steady tow at 1, 1.5, 2 and 3 m/s, trimmed (planes held) and passive, as
``benchmarks/studies/towfish_low_speed.py`` measures it (``towfish_two_stage.diagnosis``):

- ``before``: without the pigtail's lumped normal drag (``pigtail.normal_drag = 0``, the model
  before issue 24's fix): the two least stable eigenvalues (an unstable one in bold), the chord
  to the depressor and the pull on the nose;
- ``after``: the default model (the lumped pigtail drag): the three least stable eigenvalues;
- ``shares``: before the fix, the 1 m/s least stable mode's energy flow (each force's power into
  it over twice its kinetic energy) and eigenvalue shares, trimmed and passive.

Not generated: the page's coefficient-sensitivity table (central differences with the trim solved
again for each of 12 coefficients: most of the study's 4 min). Numbers are rounded (eigenvalues
to 1e-4 1/s, powers and shares to 1e-3 1/s, the chord to 0.1 m, the pull to 0.1 N) so that
round-off of another CPU or BLAS does not change them. The slow test
``tests/repo/test_docs.py::test_towfish_low_speed_page_is_current`` runs ``--check``'s comparison.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from pathlib import Path

import jax

jax.config.update("jax_enable_x64", True)  # towjax computes in float64; importing it sets nothing

import numpy as np  # noqa: E402

from towjax.systems.towfish_two_stage import build  # noqa: E402
from towjax.systems.towfish_two_stage import diagnosis as dg  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
import doc_blocks  # noqa: E402
from doc_blocks import BlockPage  # noqa: E402

PAGE = Path(__file__).resolve().parent / "towfish_low_speed.md"
SPEEDS = (1.0, 1.5, 2.0, 3.0)
TOWS = {"trimmed": "planes", "passive": "attitude"}  # the page's name -> diagnosis' free set


def _c(z: complex) -> str:
    """An eigenvalue (a pair once, upper half) to 1e-4 as the page writes it."""
    real, im = f"{round(z.real, 4):+.4f}", abs(round(z.imag, 4))
    return real if im == 0.0 else f"{real} +- {im:.4f}i"


def _table(pigtail: dict, n_modes: int) -> str:
    heads = ["least stable", "next", "third"][:n_modes]
    rows = ["| speed | tow | " + " | ".join(heads) + " | chord (x, z) | pull |", "|---" * (n_modes + 4) + "|"]
    for U in SPEEDS:
        for tow, free in TOWS.items():
            cfg = build.merged({"tow": {"speed_mps": U}, "controller": {"feedback": free == "planes"},
                                "pigtail": pigtail})  # fmt: skip
            system = build.parameters(cfg)
            lin = dg.linearise(system, free)
            ev = [complex(z) for z in lin.eigenvalues if z.imag >= -1e-12][:n_modes]
            cells = [_c(z) for z in ev]
            if ev[0].real > 0:
                cells[0] = f"**{cells[0]}**"
            y = lin.state
            d = np.asarray(y["depressor"]["position"]) - np.asarray(y["fish"]["position"])
            pull = float(system.outputs(0.0, y)["pigtail_tension"])
            rows.append(f"| {U:g} m/s | {tow} | " + " | ".join(cells) + f" | ({d[0]:.1f}, {d[2]:.1f}) | {pull:.1f} |")
    return "\n".join(rows) + "\n"


def block_before() -> str:
    return _table({"normal_drag": 0.0}, 2)


def block_after() -> str:
    return _table({}, 3)


# the page's rows of the energy flow and shares table: label -> diagnosis components summed
FORCES = {
    "hull drag": ("hull_drag",), "hull lift (CLa)": ("hull_lift",), "hull moment (Cma)": ("hull_moment",),
    "starboard plane": ("fin_starboard",), "port plane": ("fin_port",), "upper fin": ("fin_upper",),
    "lower fin": ("fin_lower",), "net buoyancy (the force)": ("net_buoyancy",), "CG offset's moment": ("cg_moment",),
    "Munk moment (P x v)": ("munk",), "inertial terms (P x omega, Pi x omega)": ("inertial",),
    "pigtail spring": ("pigtail_spring",), "pigtail damper": ("pigtail_damper",),
    "depressor weight and drag, catenary drag": ("depressor_weight", "depressor_drag", "catenary_drag"),
}  # fmt: skip


def _f3(x: float) -> str:
    """To 1e-3 with its sign (-0.000: a small loss); 0 where the term is zero to round-off (the net
    buoyancy, a constant force, does no work on the mode)."""
    return "0" if abs(x) < 1e-12 else f"{x:+.3f}"


def block_shares() -> str:
    """The 1 m/s least stable mode before the fix: each force's power into it and its share of the
    eigenvalue (real parts), trimmed and passive."""
    cols = []
    for free in TOWS.values():
        cfg = build.merged({"tow": {"speed_mps": 1.0}, "controller": {"feedback": free == "planes"},
                            "pigtail": {"normal_drag": 0.0}})  # fmt: skip
        system = build.parameters(cfg)
        lin = dg.linearise(system, free)
        shares = {k: complex(v).real for k, v in dg.eigenvalue_shares(lin, 0).items()}
        power = {k: float(v) for k, v in dg.energy_flow(dg.steady_tow(system, free)[1], lin, 0).items()}
        cols.append((power, shares, complex(lin.eigenvalues[0]).real))
    rows = ["| force | trimmed: power | trimmed: share | passive: power | passive: share |", "|---|---|---|---|---|"]
    for label, keys in FORCES.items():
        cells = []
        for power, shares, _ in cols:
            pw = _f3(sum(power[k] for k in keys))
            cells += [f"**{pw}**" if label == "hull drag" else pw, _f3(sum(shares[k] for k in keys))]
        rows.append(f"| {label} | " + " | ".join(cells) + " |")
    cells = []
    for power, shares, _ in cols:
        cells += [_f3(power["inertia (residual)"]), _f3(shares["kinematics and link"])]
    rows.append("| inertia (residual) / kinematics and link | " + " | ".join(cells) + " |")
    cells = []
    for power, _, sigma in cols:
        cells += [f"**{power['growth rate']:+.4f}**", f"**{sigma:+.4f}**"]
    rows.append("| **sum = growth rate** | " + " | ".join(cells) + " |")
    return "\n".join(rows) + "\n"


BLOCKS: dict[str, Callable[[], str]] = {
    "before": block_before,
    "after": block_after,
    "shares": block_shares,
}
PAGE_BLOCKS = BlockPage(PAGE, "make_towfish_tables", BLOCKS)


def main(argv: list[str] | None = None) -> int:
    return doc_blocks.main(PAGE_BLOCKS, argv, __doc__.splitlines()[0])


if __name__ == "__main__":
    raise SystemExit(main())
