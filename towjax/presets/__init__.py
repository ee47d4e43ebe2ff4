"""Presets: the ships, propeller, rudder, autopilot and towline of the seed papers, as data.

The numbers live in TOML files beside this module (package data), transcribed from the papers'
tables; this module turns them into parameter pytrees. Angles in the files are in degrees and
say so in their names; the pytrees are SI with radians.
"""

from __future__ import annotations

import math
import tomllib
from functools import cache
from importlib import resources
from typing import Any

import numpy as np

from towjax.params import (
    DERIVATIVE_NAMES,
    Autopilot,
    Hull,
    Propeller,
    Rudder,
    Towline,
)

FITRIADHY_2011 = "fitriadhy_yasukawa_2011.toml"


@cache
def load(name: str = FITRIADHY_2011) -> dict[str, Any]:
    """The raw preset table of one data file of this package."""
    with resources.files(__name__).joinpath(name).open("rb") as fh:
        return tomllib.load(fh)


def tug_names() -> list[str]:
    """Tug presets of Table 1: ``SL_1_0``, ``SL_0_66``, ``SL_0_5`` (SL = L1 / L2)."""
    return list(load()["tug"])


def barge_names() -> list[str]:
    """Towed-ship presets: ``2B`` (bare, course unstable) and ``2Bs`` (with skegs, stable)."""
    return list(load()["barge"])


def _hull(entry: dict[str, Any]) -> dict[str, float]:
    from towjax.config_schema import HULL_DIMENSIONS  # the keys are declared by the schema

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
    """Towline data of section 4.4: every key of the scenario's [towline] but the length (set
    by the scenario) and the line-model keys (``config_schema.LINE_MODEL_KEYS``: not the paper's)."""
    from towjax.config_schema import LINE_MODEL_KEYS, section_keys

    t = load()["towline"]
    return {k: t[k] for k in section_keys("towline") if k != "length_over_L2" and k not in LINE_MODEL_KEYS}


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
