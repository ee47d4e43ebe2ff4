"""Figure of one run of the tug-towline-barge system, after Fig. 7 of Fitriadhy & Yasukawa (2011).

Matplotlib's object-oriented API on its own Agg canvas (``towjax.plots``); the figure is built and
returned, never written (saving belongs to ``towjax.cli``).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from towjax.plots import new_figure

TUG_COLOR = "tab:blue"
BARGE_COLOR = "tab:red"



def figure_run(ts: Any, channels: Mapping[str, Any], title: str = "") -> Figure:
    """Trajectories and time histories of one run, laid out like Fig. 7 of the paper.

    ``ts`` (n,) times [s]; ``channels`` the saved channels of ``simulate`` (SI units, radians:
    X1, Y1, X2, Y2 [m], psi1, psi2, delta1 [rad], tension_tug, tension_barge [N]); arrays of
    JAX or NumPy. Panels, top to bottom: the earth-frame paths of tug (X1, Y1) and towed ship
    (X2, Y2), X north [m] horizontal and Y east [m] vertical (axes not to equal scale);
    headings psi1, psi2 [deg]; the tug's rudder angle delta1 [deg]; towline tension at the tug
    and at the towed ship [kN]. Returns the figure (the caller saves or closes it).
    """
    t = np.asarray(ts, dtype=float)
    ch = {k: np.asarray(v, dtype=float) for k, v in channels.items()}

    fig = new_figure(figsize=(8.0, 10.0))
    axes = fig.subplots(4, 1, gridspec_kw={"height_ratios": [1.3, 1.0, 1.0, 1.0]})
    ax_path, ax_psi, ax_delta, ax_ten = axes

    ax_path.plot(ch["X1"], ch["Y1"], color=TUG_COLOR, label="tug (X1, Y1)")
    ax_path.plot(ch["X2"], ch["Y2"], color=BARGE_COLOR, label="towed ship (X2, Y2)")
    ax_path.plot(ch["X1"][:1], ch["Y1"][:1], "o", color=TUG_COLOR, ms=4)
    ax_path.plot(ch["X2"][:1], ch["Y2"][:1], "o", color=BARGE_COLOR, ms=4)
    ax_path.set_xlabel("X (north) [m]")
    ax_path.set_ylabel("Y (east) [m]")
    ax_path.set_title("Trajectories (earth frame; dots: start)", fontsize="medium")
    ax_path.legend(loc="best", fontsize="small")

    ax_psi.plot(t, np.degrees(ch["psi1"]), color=TUG_COLOR, label=r"$\psi_1$ tug")
    ax_psi.plot(t, np.degrees(ch["psi2"]), color=BARGE_COLOR, label=r"$\psi_2$ towed ship")
    ax_psi.set_ylabel("heading [deg]")
    ax_psi.legend(loc="best", fontsize="small")

    ax_delta.plot(t, np.degrees(ch["delta1"]), color=TUG_COLOR, label=r"$\delta_1$ tug rudder")
    ax_delta.set_ylabel("rudder angle [deg]")
    ax_delta.legend(loc="best", fontsize="small")

    ax_ten.plot(t, ch["tension_tug"] / 1e3, color=TUG_COLOR, label="at tug tow point")
    ax_ten.plot(t, ch["tension_barge"] / 1e3, color=BARGE_COLOR, ls="--", label="at towed-ship tow point")
    ax_ten.set_ylabel("towline tension [kN]")
    ax_ten.set_xlabel("time t [s]")
    ax_ten.legend(loc="best", fontsize="small")

    for ax in (ax_psi, ax_delta, ax_ten):
        if t.size > 1:
            ax.set_xlim(t[0], t[-1])
    for ax in axes:
        ax.grid(True, alpha=0.3)
    if title:
        fig.suptitle(title)
    return fig
