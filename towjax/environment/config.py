"""The ``[waves]`` and ``[current]`` sections of a scenario: a sea state and a current from config
tables, checked all at once.

A system that has waves declares ``waves: WavesSection | None`` in its scenario schema (or calls
``check_waves``) and builds its sea with ``build_waves(config["waves"], seed)``; ``waves.sea_state``,
``waves.Hs_m``, ``waves.Tp_s`` and ``waves.heading_deg`` are then ordinary sweep axes (leaves of the
same pytree structure), while the keys in ``WAVES_STATIC_PATHS`` change shapes or code paths and
so key the sweep's groups. Keys (units in the names, SI otherwise)::

    [waves]
    spectrum = "jonswap"        # "jonswap" | "pierson_moskowitz" | "ittc" (ITTC two-parameter)
    sea_state = 3               # code of towjax/presets/sea_state_codes.toml: Hs and Tp from the table
    Hs_m = 0.9                  # significant wave height; with sea_state it must lie in the code's band
    Tp_s = 7.5                  # peak period; with sea_state it must lie in the code's range
    gamma = 3.3                 # JONSWAP peak enhancement in [1, 7], or "dnv" (DNV-RP-C205 3.5.5.5)
    heading_deg = 90.0          # direction the waves travel TO, clockwise from north
    components = 10             # number of regular components, 1 to 10000
    spreading_s = 10.0          # cos-2s exponent: short-crested; left out: long-crested
    selection = "equal_energy"  # or "equal_width"
    omega_min_over_peak = 0.5   # frequency band in multiples of the peak frequency
    omega_max_over_peak = 4.0
    depth_m = "deep"            # or a water depth > 0
    seed = 7                    # the same sea for every case; left out: the case's own seed

A sea state given by ``sea_state`` alone takes the code's representative Hs and most probable Tp.

``[current]`` (``check_current``, ``build_current``)::

    [current]
    speed_kn = 0.5              # surface speed (seed 001: 0.5 kn side current)
    direction_deg = 90.0        # direction the water flows TO, clockwise from north
    profile = "uniform"         # "uniform" | "tidal" (1/7 power law) | "wind" (linear), DNV-RP-C205 4.1.4
    profile_depth_m = 50.0      # depth the profile decays to zero over (tidal: the water depth; wind: 50 m)
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from functools import cache
from typing import Annotated, Any

from pydantic import Field, PlainValidator, ValidationInfo, field_validator, model_validator
from pydantic_core import PydanticCustomError

from towjax import presets
from towjax.core.config import Accepts, ConfigModel, Finite, Positive, field_errors, literal_of, or_words
from towjax.core.config import check as config_check
from towjax.core.registry import MAX_SEED, ConfigError, case_key
from towjax.physics.current import Current
from towjax.physics.wave_kinematics import WaveComponents
from towjax.physics.wave_realisation import DEFAULT_BAND, SELECTIONS, realise
from towjax.physics.wave_spectra import JONSWAP, ITTCSpectrum, PiersonMoskowitz, Spectrum, dnv_peak_enhancement

__all__ = [
    "SPECTRA", "WAVES_DEFAULTS", "WAVES_INTEGER_PATHS", "WAVES_STATIC_PATHS", "WavesSection", "build_spectrum",
    "build_waves", "check_waves", "resolve_waves", "sea_state_codes", "CurrentSection", "build_current",
    "check_current", "CURRENT_PROFILES",
]  # fmt: skip

SEA_STATE_FILE = "sea_state_codes.toml"
SPECTRA: tuple[str, ...] = ("jonswap", "pierson_moskowitz", "ittc")
WAVES_DEFAULTS: dict[str, Any] = {
    "spectrum": "jonswap",
    "gamma": 3.3,
    "heading_deg": 0.0,
    "components": 10,
    "spreading_s": None,
    "selection": "equal_energy",
    "omega_min_over_peak": DEFAULT_BAND[0],
    "omega_max_over_peak": DEFAULT_BAND[1],
    "depth_m": "deep",
    "seed": None,
}
# keys that set shapes or code paths (a sweep groups cases by them); spreading_s only by presence
WAVES_STATIC_PATHS: tuple[str, ...] = tuple(
    f"waves.{k}" for k in ("spectrum", "components", "selection", "omega_min_over_peak", "omega_max_over_peak")
)

# keys whose values are integers (a sweep's values for them stay integers)
WAVES_INTEGER_PATHS: frozenset[str] = frozenset({"waves.sea_state", "waves.components", "waves.seed"})


@cache
def sea_state_codes() -> dict[int, dict[str, Any]]:
    """The sea-state table (``towjax/presets/sea_state_codes.toml``, sources in the file): code ->
    {description, hs_range_m, hs_m, tp_range_s, tp_s}."""
    return {int(code): dict(row) for code, row in presets.load(SEA_STATE_FILE)["code"].items()}


def _sea_state_code(value: Any) -> Any:
    """A code of the sea-state table: an integer (2.0 and true are not codes)."""
    codes = sorted(sea_state_codes())
    if isinstance(value, bool) or not isinstance(value, int) or value not in codes:
        raise _value_error(f"must be one of {codes}, got {value!r}")
    return value


def _value_error(text: str) -> PydanticCustomError:
    return PydanticCustomError("config_value_error", "{message}", {"message": text})


SeaStateCode = Annotated[int, PlainValidator(_sea_state_code, json_schema_input_type=int),
                         Accepts("integer", choices=lambda: sorted(sea_state_codes()))]
# JONSWAP's peak enhancement: 1 is the Pierson-Moskowitz spectrum; DNV-RP-C205 (2010, 3.5.5) gives
# the JONSWAP form for 1 <= gamma <= 7 (its own formula, "dnv", stays within [1, 5]); above about
# 32.6 the normalising factor 1 - 0.287 ln gamma turns negative (a negative spectrum)
PeakEnhancement = Annotated[float, Field(ge=1, le=7)]
# the band of the realised components in multiples of the peak frequency: beyond 20 w_p a JONSWAP
# or Pierson-Moskowitz tail holds below 1e-5 of the energy, and 1e300 w_p overflowed the deep-water
# wavenumber w^2 / g (issue 30's fuzzing)
BandEdge = Annotated[float, Field(gt=0, le=20)]


# the number of regular components: 1e15 (an integral float) passed and ended a sweep's checks in an
# allocation abort of XLA (issue 30's fuzzing); a few hundred describe an irregular sea well
Components = Annotated[int, Field(ge=1, le=10_000)]


class WavesSection(ConfigModel):
    """The ``[waves]`` table (module docstring); keys left out take ``WAVES_DEFAULTS``. Each rule
    across keys is a validator of the key it names, reading the others as far as they are valid,
    so its error comes with every other error of the table."""

    spectrum: literal_of(SPECTRA) | None = None  # type: ignore[valid-type]
    """Wave spectrum: JONSWAP, Pierson-Moskowitz or the ITTC two-parameter spectrum; left out: "jonswap"."""
    sea_state: SeaStateCode | None = None
    """Sea-state code of towjax/presets/sea_state_codes.toml: gives Hs_m and Tp_s where they are left out, and bounds
    them where given."""
    # validated when left out too (validate_default): "missing: give Hs_m or sea_state" then comes
    # with the table's other errors, not only after they are fixed (issue 30)
    Hs_m: Positive | None = Field(None, validate_default=True)
    """Significant wave height; give it or `sea_state` (with both, within the code's band)."""
    Tp_s: Positive | None = Field(None, validate_default=True)
    """Peak period; give it or `sea_state` (with both, within the code's range)."""
    gamma: or_words(PeakEnhancement, "dnv") | None = None  # type: ignore[valid-type]
    """JONSWAP peak enhancement, or "dnv" for DNV-RP-C205's formula of Hs and Tp; jonswap only; left out: 3.3 [-]."""
    heading_deg: Finite | None = None
    """Direction the waves travel TO, clockwise from north; left out: 0."""
    components: Components | None = None
    """Number of regular components of the realisation; left out: 10 [-]."""
    spreading_s: Positive | None = None
    """Exponent s of the cos-2s directional spreading (short-crested seas); left out: long-crested [-]."""
    selection: literal_of(SELECTIONS) | None = None  # type: ignore[valid-type]
    """How the component frequencies are chosen: bands of equal energy or of equal width; left out: "equal_energy"."""
    omega_min_over_peak: BandEdge | None = None
    """Lower edge of the realised frequency band; left out: 0.5."""
    omega_max_over_peak: BandEdge | None = Field(None, validate_default=True)
    """Upper edge of the realised frequency band, above the lower; left out: 4.0."""
    depth_m: or_words(Positive, "deep") | None = None  # type: ignore[valid-type]
    """Water depth of the wave kinematics (finite-depth dispersion), or "deep"; left out: "deep"."""
    seed: Annotated[int, Field(ge=0, le=MAX_SEED)] | None = None
    """Seed of the sea's random phases, the same for every case; left out: each case's own seed [-]."""

    @field_validator("Hs_m", "Tp_s")
    @classmethod
    def _within_the_sea_states_band(cls, value: Any, info: ValidationInfo) -> Any:
        if value is None and "sea_state" in info.data and info.data["sea_state"] is None:
            # neither given (an invalid sea_state is reported on its own: then absent from info.data)
            raise _value_error(f"missing: give {info.field_name} or sea_state")
        code = info.data.get("sea_state")
        row = sea_state_codes().get(code) if code is not None else None
        if value is not None and row is not None:
            band_key, unit = ("hs_range_m", "m") if info.field_name == "Hs_m" else ("tp_range_s", "s")
            lo, hi = row[band_key]
            if not lo <= value <= hi:
                raise _value_error(f"must be in [{lo:g}, {hi:g}] {unit} (sea state {code}), got {value!r}")
        return value

    @field_validator("gamma")
    @classmethod
    def _only_jonswap_has_a_gamma(cls, value: Any, info: ValidationInfo) -> Any:
        # an invalid spectrum is reported on its own (it is then absent from info.data)
        spectrum = info.data.get("spectrum") or WAVES_DEFAULTS["spectrum"]
        if value is not None and spectrum != "jonswap":
            raise _value_error(f"only the jonswap spectrum has a gamma (spectrum is {spectrum!r})")
        return value

    @field_validator("omega_max_over_peak")
    @classmethod
    def _band_upper_above_lower(cls, value: Any, info: ValidationInfo) -> Any:
        lo = info.data.get("omega_min_over_peak") or WAVES_DEFAULTS["omega_min_over_peak"]
        hi = value or WAVES_DEFAULTS["omega_max_over_peak"]
        if not lo < hi:
            default = " (the default)" if value is None else ""
            raise _value_error(f"must be > omega_min_over_peak = {lo:g}, got {hi!r}{default}")
        return value


def _check_table(model: type[ConfigModel], table: Any, path: str) -> list[tuple[str, str]]:
    if not isinstance(table, Mapping):
        return [(path, f"must be a table, got {table!r}")]
    errors = config_check(model, dict(table))
    # the table is validated as a top-level document, where an unknown name reads "section"
    return [(f"{path}.{p}" if p else path, m.replace("unknown section;", "unknown key;", 1)) for p, m in errors]


def check_waves(table: Any, path: str = "waves") -> list[tuple[str, str]]:
    """Every problem of a ``[waves]`` table as (dotted path, message), each naming the rule and the
    offending value (e.g. ``("waves.Hs_m", "must be > 0, got -1.0")``); empty when valid. Nothing is
    built or compiled."""
    return _check_table(WavesSection, table, path)


def resolve_waves(table: Mapping[str, Any], path: str = "waves") -> dict[str, Any]:
    """A checked ``[waves]`` table with every key filled: defaults, and Hs_m, Tp_s from the sea-state
    code where left out. Raises ``ConfigError`` with every problem."""
    errors = check_waves(table, path)
    if errors:
        raise ConfigError(errors)
    out = {**WAVES_DEFAULTS, "sea_state": None, "Hs_m": None, "Tp_s": None}
    out.update({k: v for k, v in table.items() if v is not None})
    if out["sea_state"] is not None:
        row = sea_state_codes()[out["sea_state"]]
        out["Hs_m"] = float(out["Hs_m"] if out["Hs_m"] is not None else row["hs_m"])
        out["Tp_s"] = float(out["Tp_s"] if out["Tp_s"] is not None else row["tp_s"])
    if out["spectrum"] != "jonswap":
        out["gamma"] = None
    elif out["gamma"] == "dnv":
        out["gamma"] = float(dnv_peak_enhancement(out["Hs_m"], out["Tp_s"]))
    return out


def build_spectrum(resolved: Mapping[str, Any]) -> Spectrum:
    """The spectrum module of a resolved ``[waves]`` table."""
    name = resolved["spectrum"]
    if name == "jonswap":
        return JONSWAP(resolved["Hs_m"], resolved["Tp_s"], resolved["gamma"])
    if name == "pierson_moskowitz":
        return PiersonMoskowitz(resolved["Hs_m"], resolved["Tp_s"])
    return ITTCSpectrum(resolved["Hs_m"], resolved["Tp_s"])


def build_waves(table: Mapping[str, Any], seed: int, path: str = "waves") -> WaveComponents:
    """The wave components of a ``[waves]`` table for the case of seed ``seed`` (its
    ``case_key``, unless the table fixes ``seed``). Raises ``ConfigError`` with every problem,
    before anything is compiled."""
    r = resolve_waves(table, path)
    key = case_key(r["seed"] if r["seed"] is not None else seed)
    return realise(
        build_spectrum(r),
        key,
        int(r["components"]),
        heading=math.radians(r["heading_deg"]),
        spreading=r["spreading_s"],
        depth=math.inf if r["depth_m"] == "deep" else float(r["depth_m"]),
        selection=r["selection"],
        band=(float(r["omega_min_over_peak"]), float(r["omega_max_over_peak"])),
    )


# ---- [current] -----------------------------------------------------------------------------------

CURRENT_PROFILES: dict[str, float] = {"uniform": 0.0, "tidal": 1.0 / 7.0, "wind": 1.0}  # profile -> exponent


class CurrentSection(ConfigModel):
    """The ``[current]`` table (module docstring)."""

    speed_kn: Annotated[float, Field(ge=0)] | None = None
    """Surface speed of the current; required."""
    direction_deg: Finite | None = None
    """Direction the water flows TO, clockwise from north; required."""
    profile: literal_of(CURRENT_PROFILES) | None = None  # type: ignore[valid-type]
    """Speed over depth (DNV-RP-C205 4.1.4): uniform, "tidal" (1/7 power law) or "wind" (linear); left out:
    "uniform"."""
    profile_depth_m: Positive | None = None
    """Depth over which a tidal or wind profile decays to zero (tidal: the water depth); required with those."""

    @model_validator(mode="after")
    def _cross_rules(self) -> CurrentSection:
        errors: list[tuple[str, str]] = []
        if self.speed_kn is None:
            errors.append(("speed_kn", "missing"))
        if self.direction_deg is None:
            errors.append(("direction_deg", "missing"))
        if (self.profile or "uniform") != "uniform" and self.profile_depth_m is None:
            errors.append(("profile_depth_m", f"missing: a {self.profile!r} profile needs the depth it decays over"))
        if errors:
            raise field_errors(*errors)
        return self


def check_current(table: Any, path: str = "current") -> list[tuple[str, str]]:
    """Every problem of a ``[current]`` table as (dotted path, message); empty when valid."""
    return _check_table(CurrentSection, table, path)


def build_current(table: Mapping[str, Any], path: str = "current") -> Current:
    """The ``Current`` of a ``[current]`` table; ``ConfigError`` with every problem."""
    errors = check_current(table, path)
    if errors:
        raise ConfigError(errors)
    profile = table.get("profile") or "uniform"
    depth = table.get("profile_depth_m")
    return Current.from_knots_deg(
        float(table["speed_kn"]),
        float(table["direction_deg"]),
        exponent=CURRENT_PROFILES[profile],
        profile_depth=math.inf if depth is None else float(depth),
    )
