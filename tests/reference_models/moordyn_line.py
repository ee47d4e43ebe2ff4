"""The same elastic line in MoorDyn (MoorDyn-C v2, ``pip install moordyn``): the independent code
that ``tests/physics/test_towline_elastic.py`` and ``benchmarks/towline_elastic.py`` compare towjax with.

The line's two ends are MoorDyn "Coupled" points whose motion is prescribed at every coupling step
(constant velocity within a step, MoorDyn's rule); the line's properties are written from an
``ElasticLine`` (BA = -zeta, MoorDyn's damping-ratio input, the same rule as towjax). Frames:
towjax's earth frame has Z down, MoorDyn's z is up; positions go across as (X, Y, -Z), which
mirrors the frame (a reflection leaves this line's physics unchanged: no Coriolis, no waves).

Test-only: importing this module needs ``moordyn``; towjax itself never imports it.
"""

from __future__ import annotations

import tempfile
from collections.abc import Callable
from pathlib import Path

import moordyn
import numpy as np


def _flip(p: np.ndarray) -> np.ndarray:
    p = np.asarray(p, dtype=float).copy()
    p[..., 2] *= -1.0
    return p


def input_text(
    line,
    end_a: np.ndarray,
    end_b: np.ndarray,
    dtM: float,
    scheme: str = "RK4",
    depth: float = 1000.0,
    tmax_ic: float = 0.0,
) -> str:
    """A MoorDyn v2 input file for ``line`` between two coupled points at ``end_a``, ``end_b``
    (towjax frame, Z down). ``tmax_ic`` > 0 lets MoorDyn find its own static initial condition."""
    a, b = _flip(end_a), _flip(end_b)
    f = float
    props = (
        line.diameter,
        line.mass_per_length,
        line.axial_stiffness,
        -f(line.damping_ratio),
        0.0,
        line.normal_drag,
        line.normal_added_mass,
        line.tangential_drag,
        line.tangential_added_mass,
    )
    row = "rope " + " ".join(f"{f(v):.10g}" for v in props)  # Diam Mass/m EA BA/-zeta EI Cd Ca CdAx CaAx
    return f"""--------------------- MoorDyn Input File ------------------------------------
towjax elastic line comparison
---------------------- LINE TYPES ----------------------------------------------------------------------
TypeName   Diam    Mass/m     EA     BA/-zeta    EI   Cd     Ca     CdAx    CaAx
(name)     (m)     (kg/m)     (N)    (N-s/-)     (N-m^2)   (-)    (-)    (-)     (-)
{row}
---------------------- POINTS ---------------------------------------
ID   Attachment  X       Y     Z      Mass   Volume  CdA    Ca
(#)   (word/ID) (m)     (m)   (m)    (kg)   (m^3)   (m^2)  (-)
1 Coupled {a[0]:.10g} {a[1]:.10g} {a[2]:.10g} 0 0 0 0
2 Coupled {b[0]:.10g} {b[1]:.10g} {b[2]:.10g} 0 0 0 0
---------------------- LINES ----------------------------------------
ID   LineType   AttachA  AttachB  UnstrLen  NumSegs  LineOutputs
(#)   (name)     (ID)     (ID)      (m)       (-)      (-)
1 rope 1 2 {f(line.unstretched_length):.10g} {line.n_elements} -
---------------------- OPTIONS -----------------------------------------
0 writeLog
{dtM:.10g} dtM
{scheme} tScheme
{f(line.gravity):.10g} g
{f(line.water_density):.10g} rho
{depth:.10g} WtrDpth
{tmax_ic:.10g} TmaxIC
1e-6 threshIC
1 disableOutput
1 disableOutTime
---------------------- OUTPUTS -----------------------------------------
------------------------- need this line -------------------------------------
"""


class MoorDynLine:
    """One MoorDyn system holding the line; ``close()`` when done (or use as a context manager)."""

    def __init__(
        self,
        line,
        end_a: np.ndarray,
        end_b: np.ndarray,
        dtM: float,
        scheme: str = "RK4",
        tmax_ic: float = 0.0,
        folder: str | None = None,
    ):
        self._tmp = tempfile.TemporaryDirectory() if folder is None else None
        root = Path(self._tmp.name if self._tmp else folder)
        path = root / "line.txt"
        path.write_text(input_text(line, end_a, end_b, dtM, scheme, tmax_ic=tmax_ic))
        self.system = moordyn.Create(str(path))
        self.n = line.n_elements
        x = np.concatenate([_flip(end_a), _flip(end_b)])
        moordyn.Init(self.system, x.tolist(), np.zeros(6).tolist())
        self.line = moordyn.GetLine(self.system, 1)

    def node_positions(self) -> np.ndarray:
        """All N + 1 node positions (towjax frame) [m]."""
        return _flip(np.array([moordyn.GetLineNodePos(self.line, i) for i in range(self.n + 1)]))

    def fairlead_tension(self) -> float:
        """|net force on end node B| [N] (MoorDyn's FairTen: tension, weight and drag of the end node)."""
        return float(moordyn.GetLineFairTen(self.line))

    def step(self, xa, va, xb, vb, t: float, dt: float) -> None:
        """Advance from t to t + dt, the ends reaching xa, xb (towjax frame) with velocities va, vb."""
        x = np.concatenate([_flip(xa), _flip(xb)])
        v = np.concatenate([_flip(va), _flip(vb)])
        moordyn.Step(self.system, x.tolist(), v.tolist(), t, dt)

    def close(self) -> None:
        moordyn.Close(self.system)
        if self._tmp:
            self._tmp.cleanup()

    def __enter__(self) -> MoorDynLine:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def tension_history(
    line,
    end_motion: Callable[[float], tuple],
    t_end: float,
    dt_coupling: float,
    dtM: float,
    initial_nodes: np.ndarray | None = None,
    scheme: str = "RK4",
) -> tuple[np.ndarray, np.ndarray]:
    """(times (S,), fairlead tension (S,)) of MoorDyn with the ends moved by ``end_motion(t) ->
    (xa, va, xb, vb)`` (towjax frame), one sample per coupling step. MoorDyn starts from its own
    straight/catenary initial shape (``initial_nodes`` is not used by MoorDyn-C's API) and no IC
    relaxation unless asked."""
    xa, _, xb, _ = end_motion(0.0)
    times, tension = [], []
    with MoorDynLine(line, xa, xb, dtM, scheme) as md:
        n_steps = int(round(t_end / dt_coupling))
        t = 0.0
        for k in range(n_steps):
            t1 = (k + 1) * dt_coupling
            xa, va, xb, vb = end_motion(t1)
            md.step(xa, va, xb, vb, t, dt_coupling)
            t = t1
            times.append(t1)
            tension.append(md.fairlead_tension())
    return np.array(times), np.array(tension)
