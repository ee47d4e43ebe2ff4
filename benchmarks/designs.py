"""The headline sweep's design (``sweeps/random_10000.toml``: scrambled Sobol points over l', l'B,
l'T and G1 on the seed 000 system) cut to a benchmark's size, so that every benchmark that times
"the headline design" runs the file users run rather than a copy of its text.

``headline_text`` returns the file's text with the cuts asked for, each replacing exactly one line
of the file (a ``RuntimeError`` names the pattern when the file no longer has it).
"""

from __future__ import annotations

import re
from pathlib import Path

HEADLINE = Path(__file__).resolve().parents[1] / "sweeps" / "random_10000.toml"
HEADLINE_SOLVER = 'simulation.solver = "rk4"\nsimulation.dt0_s = 0.1'


def headline_text(
    *,
    n: int | None = None,
    chunk: int | None = None,
    t_end_s: float | None = None,
    solver: str | None = None,
    name: str | None = None,
    base: str = "",
    run: str = "",
) -> str:
    """The headline sweep file's text with ``n`` cases, ``chunk`` cases a chunk, runs of
    ``t_end_s`` [s] (the file's default 650 s when None), the solver lines replaced by ``solver``
    (TOML ``[base]`` lines; ``""`` drops them, leaving the system's default adaptive solver),
    the sweep called ``name``, ``base`` added at the top of ``[base]`` and ``run`` at the end of
    ``[run]`` (TOML lines, e.g. the precision)."""
    text = HEADLINE.read_text()
    cuts: list[tuple[str, str]] = []
    if name is not None:
        cuts.append((r'(?m)^name = "random_10000"$', f'name = "{name}"'))
    if solver is not None or t_end_s is not None:
        lines = [HEADLINE_SOLVER if solver is None else solver]
        if t_end_s is not None:
            lines.insert(0, f"simulation.t_end_s = {t_end_s}")
        cuts.append((r'(?m)^simulation\.solver = "rk4"\nsimulation\.dt0_s = 0\.1$', "\n".join(x for x in lines if x)))
    if n is not None:
        cuts.append((r"(?m)^n = 10000$", f"n = {n}"))
    if chunk is not None or run:
        cuts.append((r"(?m)^chunk_size = 1000$", "\n".join(x for x in (f"chunk_size = {chunk or 1000}", run) if x)))
    if base:
        cuts.append((r"(?m)^\[base\]$", "[base]\n" + base.rstrip("\n")))
    for pattern, value in cuts:
        text, k = re.subn(pattern, value.replace("\\", "\\\\"), text)
        if k != 1:
            raise RuntimeError(f"{HEADLINE}: expected one match of {pattern!r}")
    return text
