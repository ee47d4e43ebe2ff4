"""Figures of one yoon_kim_2012 run (matplotlib imported on use): trajectories of tug, barge and
the line's middle node (plan view), the middle node's depth (side view), tensions at both ends
against time with the breaking load, heading and rudder, and the tug's roll."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

BREAKING_LOAD_N = 16.0e3 * 9.80665  # Table 2 (16 t); the default line's, marked on the tension plot


def figure_run(ts: Any, channels: Mapping[str, Any], title: str = "", breaking_load: float = BREAKING_LOAD_N) -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ch = {k: np.asarray(v) for k, v in channels.items()}
    ts = np.asarray(ts)
    fig, ax = plt.subplots(3, 2, figsize=(11, 10))
    a = ax[0, 0]
    a.plot(ch["Y1"], ch["X1"], label="tug")
    a.plot(ch["Y2"], ch["X2"], label="barge")
    a.plot(ch["line_mid_Y"], ch["line_mid_X"], ":", label="line, middle node")
    a.set_xlabel("Y [m] (east)")
    a.set_ylabel("X [m] (north)")
    a.set_aspect("equal", adjustable="datalim")
    a.legend()
    a.set_title("plan view")
    a = ax[0, 1]
    a.plot(ts, ch["line_mid_Z"], label="middle node")
    a.plot(ts, ch["line_max_depth"], label="deepest node")
    a.invert_yaxis()
    a.set_xlabel("t [s]")
    a.set_ylabel("depth [m] (down)")
    a.legend()
    a.set_title("line, side view")
    a = ax[1, 0]
    a.plot(ts, ch["tension_tug"] * 1e-3, label="at the tug")
    a.plot(ts, ch["tension_barge"] * 1e-3, label="at the barge")
    a.axhline(breaking_load * 1e-3, color="r", ls="--", label="breaking load")
    a.set_xlabel("t [s]")
    a.set_ylabel("tension [kN]")
    a.legend()
    a = ax[1, 1]
    a.plot(ts, ch["tow_point_distance"])
    a.set_xlabel("t [s]")
    a.set_ylabel("tow-point distance [m]")
    a = ax[2, 0]
    a.plot(ts, np.degrees(ch["psi1"]), label="psi1")
    a.plot(ts, np.degrees(ch["psi2"]), label="psi2")
    a.plot(ts, np.degrees(ch["delta1"]), label="rudder")
    a.set_xlabel("t [s]")
    a.set_ylabel("[deg]")
    a.legend()
    a = ax[2, 1]
    a.plot(ts, np.degrees(ch["phi1"]), label="roll")
    a.plot(ts, np.degrees(ch["theta1"]), label="pitch")
    a.set_xlabel("t [s]")
    a.set_ylabel("tug [deg]")
    a.legend()
    fig.suptitle(title)
    fig.tight_layout()
    return fig
