"""Presets of the tug-towline-barge system: the ships, propeller, rudder, autopilot and towline
of Fitriadhy & Yasukawa (2011), as field tables and parameter pytrees.

The numbers live in ``towjax/presets/fitriadhy_yasukawa_2011.toml`` (shared package data: the
towed barge in waves and seed 001 read parts of it too), transcribed from the paper's tables;
this module turns them into the scenario's field tables. Angles in the files are in degrees and
say so in their names; the pytrees are SI with radians.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from towjax.physics.controllers import Autopilot
from towjax.physics.hull_mmg import DERIVATIVE_NAMES, Hull
from towjax.physics.propeller import Propeller
from towjax.physics.rudder import Rudder
from towjax.physics.towline_lumped_mass import Towline
from towjax.presets import FITRIADHY_2011
from towjax.presets import load as _load_data


def load() -> dict[str, Any]:
    """The raw preset table of seed 000 (``towjax.presets.load(FITRIADHY_2011)``; read-only)."""
    return _load_data(FITRIADHY_2011)


def tug_names() -> list[str]:
    """Tug presets of Table 1: ``SL_1_0``, ``SL_0_66``, ``SL_0_5`` (SL = L1 / L2)."""
    return list(load()["tug"])


def barge_names() -> list[str]:
    """Towed-ship presets: ``2B`` (bare, course unstable) and ``2Bs`` (with skegs, stable)."""
    return list(load()["barge"])


# the dimension keys of a hull preset (with DERIVATIVE_NAMES: every ``Hull`` field; the schema's
# [tug] and [barge] sections take these keys)
HULL_DIMENSIONS: tuple[str, ...] = ("length", "breadth", "draft", "volume", "kzz_over_L")


def _hull(entry: dict[str, Any]) -> dict[str, float]:
    data = load()
    derivs = data["hull_derivatives"][entry["derivatives"]]
    out = {k: float(entry[k]) for k in HULL_DIMENSIONS}
    out.update({k: float(derivs[k]) for k in DERIVATIVE_NAMES})
    return out


def hull_fields(kind: str, name: str) -> dict[str, float]:
    """Field values (SI, primed derivatives) of tug or barge preset ``name``; KeyError if unknown."""
    table = load()[kind]
    if name not in table:
        raise KeyError(f"{kind}.preset: unknown preset {name!r}; choose one of {sorted(table)}")
    return _hull(table[name])


def make_hull(fields: dict[str, float]) -> Hull:
    """A ``Hull`` of float64 NumPy leaves from ``hull_fields``' table (SI, primed derivatives)."""
    return Hull(**{k: np.asarray(v, dtype=float) for k, v in fields.items()})


def propeller_fields() -> dict[str, float]:
    """Propeller data (section 4.1 plus the documented K_T, w_p, t1 assumptions).

    ``pitch_factor`` is NaN here: it is calibrated from ``design_speed_knots`` by the scenario.
    """
    p = load()["propeller"]
    return {
        "diameter": p["diameter"], "rpm": p["rpm"], "kt0": p["kt0"], "kt1": p["kt1"],
        "kt2": p["kt2"], "wake_fraction": p["wake_fraction"],
        "thrust_deduction": p["thrust_deduction"], "pitch_factor": math.nan,
        "design_speed_knots": p["design_speed_knots"], "count": p["count"],
        "max_power_kW": p["max_power_kW"], "calibration": p["calibration"], "open_water": p["open_water"],
        "power_limit": p["power_limit"], "blade_count": p["blade_count"], "blade_area_ratio": p["blade_area_ratio"],
    }  # fmt: skip


def rudder_fields() -> dict[str, float]:
    """Rudder data of Table 3 (+ documented assumptions), angles in degrees as in the file."""
    r = load()["rudder"]
    return {
        "area": r["span"] * r["chord"], "f_alpha": r["f_alpha"], "tR": r["tR"], "aH": r["aH"],
        "xH_prime": r["xH_prime"], "xR_prime": r["xR_prime"], "epsilon": r["epsilon"],
        "gammaR": r["gammaR"], "lR_prime": r["lR_prime"], "eta": r["eta"],
        "kappa": r["kappa_times_epsilon"] / r["epsilon"], "max_angle_deg": r["max_angle_deg"],
        "max_rate_deg_per_s": r["max_rate_deg_per_s"], "time_constant_s": r["time_constant_s"],
        "inflow": r["inflow"], "count": r["count"],
    }  # fmt: skip


def towline_fields() -> dict[str, float]:
    """Towline data of section 4.4: the file's [towline] table, every key of the scenario's
    [towline] but the length (set by the scenario) and the line-model keys (not the paper's)."""
    return dict(load()["towline"])


def autopilot_fields() -> dict[str, float]:
    """Autopilot gains of section 4.3: G1 = 5, G2 = 10 s."""
    a = load()["autopilot"]
    return {"G1": a["G1"], "G2_s": a["G2_s"]}


def water_density() -> float:
    """rho [kg/m^3] (sea water; not stated in the paper)."""
    return float(load()["water"]["rho"])


__all__ = [
    "Autopilot", "Propeller", "Rudder", "Towline", "autopilot_fields", "barge_names",
    "hull_fields", "load", "make_hull", "propeller_fields", "rudder_fields", "towline_fields",
    "tug_names", "water_density",
]  # fmt: skip
