"""Channel, metric and derived-input tables of the tug-towline-barge system.

The store, the CLI, the plots and the metrics read these (through ``TowingSystem``'s class
tables): SI unit of each saved channel, its display column (unit in the name) and factor, and a
description. Subscript 1 is the tug, 2 the towed ship; axes as ITTC/MMG (module docstring of
``model``).
"""

from __future__ import annotations

from towjax.core.system import Channel, Column, angle, angular_rate, si

CHANNELS: dict[str, Channel] = {
    "X1": si("m", "X1_m", "tug CG, earth-fixed X (north)"),
    "Y1": si("m", "Y1_m", "tug CG, earth-fixed Y (east)"),
    "psi1": angle("psi1_deg", "tug heading, from X clockwise"),
    "u1": si("m/s", "u1_mps", "tug surge velocity"),
    "v1": si("m/s", "v1_mps", "tug sway velocity (to starboard)"),
    "r1": angular_rate("r1_degps", "tug yaw rate"),
    "delta1": angle("delta1_deg", "tug rudder angle (positive turns to starboard)"),
    "X2": si("m", "X2_m", "towed ship CG, earth-fixed X"),
    "Y2": si("m", "Y2_m", "towed ship CG, earth-fixed Y"),
    "psi2": angle("psi2_deg", "towed ship heading"),
    "u2": si("m/s", "u2_mps", "towed ship surge velocity"),
    "v2": si("m/s", "v2_mps", "towed ship sway velocity"),
    "r2": angular_rate("r2_degps", "towed ship yaw rate"),
    "tension_tug": Channel("N", "tension_tug_kN", 1e-3, "kN", "tension of the first segment (tug end)"),
    "tension_barge": Channel("N", "tension_barge_kN", 1e-3, "kN", "tension of the last segment (barge end)"),
    "propeller_power": Channel("W", "propeller_power_kW", 1e-3, "kW", "power absorbed by the tug's propellers"),
    "leg_tension_port": Channel("N", "leg_tension_port_kN", 1e-3, "kN",
                                "tension of the bridle's port leg (0 without one)"),
    "leg_tension_starboard": Channel("N", "leg_tension_starboard_kN", 1e-3, "kN",
                                     "tension of the bridle's starboard leg (0 without one)"),
    "bridle_leg_slack": Channel("-", "bridle_leg_slack", 1.0, "-",
                                "1 while one bridle leg is slack (the line runs on through the other), else 0"),
    "bridle_angle": angle("bridle_angle_deg", "angle gamma of the line's last segment to the towed ship's "
                          "centreline at the bridle (0 without one; the chain bridle needs |gamma| < 90 deg)"),
}

_DEG = 180.0 / 3.141592653589793

# display column -> (unit, SI metric of ``metrics.towing_metrics``, factor, divide by "L1" | "L2" | None)
METRIC_CONVERSIONS: dict[str, tuple[str, str, float, str | None]] = {
    "u1_mean_mps": ("m/s", "u1_mean", 1.0, None),
    "psi1_amplitude_deg": ("deg", "psi1_amplitude", _DEG, None),
    "psi2_amplitude_deg": ("deg", "psi2_amplitude", _DEG, None),
    "delta1_amplitude_deg": ("deg", "delta1_amplitude", _DEG, None),
    "Y1_amplitude_m": ("m", "Y1_amplitude", 1.0, None),
    "Y1_over_L1": ("-", "Y1_amplitude", 1.0, "L1"),
    "Y2_amplitude_m": ("m", "Y2_amplitude", 1.0, None),
    "Y2_over_L2": ("-", "Y2_amplitude", 1.0, "L2"),
    "psi2_period_s": ("s", "psi2_period", 1.0, None),
    "tension_tug_peak_kN": ("kN", "tension_tug_peak", 1e-3, None),
    "tension_tug_mean_kN": ("kN", "tension_tug_mean", 1e-3, None),
    "tension_barge_peak_kN": ("kN", "tension_barge_peak", 1e-3, None),
    "tension_barge_mean_kN": ("kN", "tension_barge_mean", 1e-3, None),
    "leg_tension_peak_kN": ("kN", "leg_tension_peak", 1e-3, None),
    "bridle_slack_fraction": ("-", "bridle_slack_fraction", 1.0, None),
}

_METRIC_DESCRIPTIONS = {
    "u1_mean": "mean tug surge velocity in the window",
    "psi1_amplitude": "half the peak-to-peak range of psi1",
    "psi2_amplitude": "half the peak-to-peak range of psi2",
    "delta1_amplitude": "half the peak-to-peak range of delta1",
    "Y1_amplitude": "half the peak-to-peak lateral excursion of the tug",
    "Y2_amplitude": "half the peak-to-peak lateral excursion of the towed ship",
    "psi2_period": "slewing period from the mean crossings of psi2",
    "tension_tug_peak": "peak tension at the tug",
    "tension_tug_mean": "mean tension at the tug",
    "tension_barge_peak": "peak tension at the towed ship",
    "tension_barge_mean": "mean tension at the towed ship",
    "leg_tension_peak": "peak tension of either bridle leg (0 without a bridle)",
    "bridle_slack_fraction": "fraction of the window with one bridle leg slack (0 without a bridle)",
}

METRIC_COLUMNS: dict[str, Column] = {
    col: Column(unit, _METRIC_DESCRIPTIONS[key] + (f", over {per}" if per else ""))
    for col, (unit, key, _, per) in METRIC_CONVERSIONS.items()
}

DERIVED_COLUMNS: dict[str, Column] = {
    "L1_m": Column("m", "tug length"),
    "L2_m": Column("m", "towed-ship length"),
    "towline_length_m": Column("m", "towline length l"),
    "tow_point_tug_m": Column("m", "l_T, x of the tow point on the tug (negative aft of its CG)"),
    "tow_point_barge_m": Column("m", "l_B, x of the tow point on the towed ship"),
    "tow_point_effective_m": Column("m", "x of the point the line pulls on in straight towing: l_B or a bridle's apex"),
    "pitch_factor_used": Column("-", "propeller pitch factor (calibrated unless given)"),
    "speed0_mps": Column("m/s", "initial speed of all bodies"),
}

# a saved speed above this [m/s] marks the case "diverged" (no tow reaches it physically)
DIVERGENCE_SPEED = 50.0
