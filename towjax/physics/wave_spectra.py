"""Wave spectra: one-sided point spectra S(omega) of the sea surface elevation, and directional spreading.

Units: circular frequency ``omega`` [rad/s], spectral density S [m^2 s / rad], significant wave height
``Hs`` [m], peak period ``Tp`` [s] (omega_p = 2 pi / Tp), mean period ``T1`` [s]. A spectrum in
frequency f [Hz] is S_f(f) = 2 pi S(2 pi f) [m^2 / Hz]. Every function is pure and works under
``jit``, ``vmap`` and ``grad``; the spectrum modules hold their numbers as array leaves.

Spectra (DNV-RP-C205 "Environmental conditions and environmental loads", section 3.5.5):

- Pierson-Moskowitz, two-parameter form (eq. 3.5.3 of DNV-RP-C205):
  S_PM(w) = (5/16) Hs^2 w_p^4 w^-5 exp(-(5/4) (w / w_p)^-4).
  This is also the Bretschneider spectrum and the ITTC two-parameter spectrum (ITTC 1978; Lewis
  (ed.) 1989, Principles of Naval Architecture vol. III, section 3.4), which ITTC writes in the mean
  period T1 = 2 pi m0 / m1: S(w) = 173 Hs^2 T1^-4 w^-5 exp(-691 T1^-4 w^-4) with the constants
  rounded; exactly T1 = Tp (4/5)^(1/4) / Gamma(3/4) = 0.77179 Tp (``ITTC_T1_OVER_TP``).
- JONSWAP (eq. 3.5.5 of DNV-RP-C205):
  S_J(w) = A_gamma S_PM(w) gamma^exp(-0.5 ((w - w_p) / (sigma w_p))^2),
  A_gamma = 1 - 0.287 ln(gamma) the normalising factor, sigma = 0.07 for w <= w_p, 0.09 for w > w_p;
  the default gamma of DNV-RP-C205 3.5.5.5 from Tp / sqrt(Hs) is ``dnv_peak_enhancement``.
- JONSWAP as printed in ITTC's form in terms of T1 (eq. (4) of the two-stage towfish paper of
  seed 004, after Fossen): ``jonswap_ittc``.

Directional spreading, cos-2s (Longuet-Higgins et al. 1963; DNV-RP-C205 eq. 3.5.8.6 in the
half-angle form): D(theta) = Gamma(s + 1) / (2 sqrt(pi) Gamma(s + 1/2)) cos^(2s)((theta - theta_0) / 2)
on (-pi, pi], which integrates to 1; larger s is narrower (s = 1 ... 15 for wind seas).
"""

from __future__ import annotations

import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jax import Array
from jax.typing import ArrayLike

__all__ = [
    "ITTC_T1_OVER_TP", "ITTCSpectrum", "JONSWAP", "PiersonMoskowitz", "Spectrum", "cos2s_spreading",
    "dnv_peak_enhancement", "jonswap", "jonswap_ittc", "mean_period", "peak_period", "pierson_moskowitz",
    "significant_height", "spectral_moment", "zero_crossing_period",
]  # fmt: skip

# T1 / Tp of the Pierson-Moskowitz / Bretschneider shape: (4/5)^(1/4) / Gamma(3/4)
GAMMA_MAX = 7.0  # JONSWAP's peak enhancement: DNV-RP-C205 (2010, 3.5.5) gives the form for 1 <= gamma <= 7
ITTC_T1_OVER_TP: float = (4.0 / 5.0) ** 0.25 / math.gamma(0.75)


def _safe_omega(omega: Array) -> tuple[Array, Array]:
    """(omega where > 0 else 1, mask omega > 0): the spectra vanish at omega <= 0, and the
    double-where keeps gradients finite there."""
    positive = omega > 0
    return jnp.where(positive, omega, 1.0), positive


def pierson_moskowitz(omega: ArrayLike, hs: ArrayLike, tp: ArrayLike) -> Array:
    """Pierson-Moskowitz spectrum S_PM(omega) [m^2 s/rad] (DNV-RP-C205 eq. 3.5.3).

    ``omega`` [rad/s] any shape; ``hs`` [m], ``tp`` [s] broadcast with it. Zero for omega <= 0.
    """
    omega = jnp.asarray(omega)
    w, positive = _safe_omega(omega)
    wp = 2.0 * jnp.pi / jnp.asarray(tp)
    s = (5.0 / 16.0) * jnp.asarray(hs) ** 2 * wp**4 * w**-5 * jnp.exp(-1.25 * (w / wp) ** -4)
    return jnp.where(positive, s, 0.0)


def jonswap(omega: ArrayLike, hs: ArrayLike, tp: ArrayLike, gamma: ArrayLike = 3.3) -> Array:
    """JONSWAP spectrum S_J(omega) [m^2 s/rad] with DNV-RP-C205's normalisation (eq. 3.5.5).

    ``omega`` [rad/s] any shape; ``hs`` [m], ``tp`` [s], ``gamma`` [-] (peak enhancement, >= 1;
    gamma = 1 gives Pierson-Moskowitz) broadcast with it. The factor A_gamma = 1 - 0.287 ln(gamma)
    makes 4 sqrt(m0) = Hs to within about 1 % for 1 <= gamma <= 7 (not exactly).
    """
    omega = jnp.asarray(omega)
    gamma = jnp.asarray(gamma)
    w, _ = _safe_omega(omega)
    wp = 2.0 * jnp.pi / jnp.asarray(tp)
    sigma = jnp.where(w <= wp, 0.07, 0.09)
    peak = jnp.exp(-0.5 * ((w - wp) / (sigma * wp)) ** 2)
    return (1.0 - 0.287 * jnp.log(gamma)) * pierson_moskowitz(omega, hs, tp) * gamma**peak


def jonswap_ittc(omega: ArrayLike, hs: ArrayLike, t1: ArrayLike) -> Array:
    """JONSWAP in ITTC's form with the mean period T1 [s], gamma = 3.3, as eq. (4) of the towfish
    paper (seed 004): S = 155 Hs^2 T1^-4 w^-5 exp(-944 T1^-4 w^-4) 3.3^Y,
    Y = exp(-((0.191 w T1 - 1) / (sqrt(2) sigma))^2), sigma = 0.07 for w <= 5.24 / T1, else 0.09.
    [m^2 s/rad]; ``omega`` [rad/s]. The printed constants are rounded (its Hs from m0 is ~1 % off)."""
    omega = jnp.asarray(omega)
    w, positive = _safe_omega(omega)
    t1 = jnp.asarray(t1)
    sigma = jnp.where(w <= 5.24 / t1, 0.07, 0.09)
    y = jnp.exp(-(((0.191 * w * t1 - 1.0) / (jnp.sqrt(2.0) * sigma)) ** 2))
    s = 155.0 * jnp.asarray(hs) ** 2 / t1**4 * w**-5 * jnp.exp(-944.0 / (t1**4 * w**4)) * 3.3**y
    return jnp.where(positive, s, 0.0)


def dnv_peak_enhancement(hs: ArrayLike, tp: ArrayLike) -> Array:
    """The JONSWAP gamma DNV-RP-C205 (3.5.5.5) recommends where none is known: with
    r = Tp / sqrt(Hs) [s / m^0.5], gamma = 5 for r <= 3.6, exp(5.75 - 1.15 r) for 3.6 < r < 5, 1 for r >= 5."""
    r = jnp.asarray(tp) / jnp.sqrt(jnp.asarray(hs))
    return jnp.where(r <= 3.6, 5.0, jnp.where(r < 5.0, jnp.exp(5.75 - 1.15 * r), 1.0))


# ---- spectrum modules: the parameters of one sea state as leaves --------------------------------


def _is_concrete(x: object) -> bool:
    return not isinstance(x, jax.core.Tracer)


def check_number(name: str, value: object, *, low: float | None = None, low_inclusive: bool = False) -> None:
    """Raise ``ValueError`` naming ``name`` and the value unless every element of ``value`` is a
    finite number (and > ``low``, or >= with ``low_inclusive``). Traced values are not checked
    (the checks run where the numbers are known, before anything is compiled)."""
    if not _is_concrete(value):
        return
    if isinstance(value, bool | str | bytes) or value is None:
        raise ValueError(f"{name}: must be a number, got {value!r}")
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: must be a number, got {value!r}") from None
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: must be finite, got {value!r}")
    if low is not None:
        bad = arr < low if low_inclusive else arr <= low
        if np.any(bad):
            op = ">=" if low_inclusive else ">"
            raise ValueError(f"{name}: must be {op} {low:g}, got {value!r}")


class Spectrum(eqx.Module):
    """A point spectrum of one sea state: ``density(omega)`` [m^2 s/rad] and its peak frequency
    ``peak_frequency`` [rad/s] (the realisation places its frequency band relative to it)."""

    def density(self, omega: ArrayLike) -> Array:
        raise NotImplementedError

    @property
    def peak_frequency(self) -> Array:
        raise NotImplementedError


class PiersonMoskowitz(Spectrum):
    """Pierson-Moskowitz / Bretschneider spectrum of significant height ``hs`` [m] and peak period
    ``tp`` [s] (``pierson_moskowitz``)."""

    hs: Array
    tp: Array

    def __init__(self, hs: ArrayLike, tp: ArrayLike):
        check_number("Hs_m", hs, low=0.0)
        check_number("Tp_s", tp, low=0.0)
        self.hs, self.tp = jnp.asarray(hs, dtype=float), jnp.asarray(tp, dtype=float)

    def density(self, omega: ArrayLike) -> Array:
        return pierson_moskowitz(omega, self.hs, self.tp)

    @property
    def peak_frequency(self) -> Array:
        return 2.0 * jnp.pi / self.tp


class ITTCSpectrum(PiersonMoskowitz):
    """The ITTC two-parameter (Bretschneider) spectrum, the one of seed 001 (ITTC 1978, Lewis 1989):
    the Pierson-Moskowitz shape; ``from_mean_period(hs, t1)`` builds it from ITTC's T1 [s]."""

    @classmethod
    def from_mean_period(cls, hs: ArrayLike, t1: ArrayLike) -> ITTCSpectrum:
        check_number("T1_s", t1, low=0.0)
        return cls(hs, jnp.asarray(t1, dtype=float) / ITTC_T1_OVER_TP)

    @property
    def mean_period(self) -> Array:
        """T1 = 2 pi m0 / m1 [s]."""
        return self.tp * ITTC_T1_OVER_TP


class JONSWAP(Spectrum):
    """JONSWAP spectrum (``jonswap``) of significant height ``hs`` [m], peak period ``tp`` [s] and
    peak enhancement ``gamma`` [-] (in [1, 7], DNV-RP-C205's range for the JONSWAP form, where
    A_gamma keeps 4 sqrt(m0) within about 1 % of Hs; default 3.3, the mean of the JONSWAP data)."""

    hs: Array
    tp: Array
    gamma: Array

    def __init__(self, hs: ArrayLike, tp: ArrayLike, gamma: ArrayLike = 3.3):
        check_number("Hs_m", hs, low=0.0)
        check_number("Tp_s", tp, low=0.0)
        check_number("gamma", gamma, low=1.0, low_inclusive=True)
        if _is_concrete(gamma) and float(np.max(np.asarray(gamma, dtype=float))) > GAMMA_MAX:
            raise ValueError(f"gamma: must be <= {GAMMA_MAX:g} (DNV-RP-C205's range for JONSWAP; above about 32.6 "
                             f"the normalising factor 1 - 0.287 ln gamma is negative), got {gamma!r}")  # fmt: skip
        self.hs, self.tp = jnp.asarray(hs, dtype=float), jnp.asarray(tp, dtype=float)
        self.gamma = jnp.asarray(gamma, dtype=float)

    def density(self, omega: ArrayLike) -> Array:
        return jonswap(omega, self.hs, self.tp, self.gamma)

    @property
    def peak_frequency(self) -> Array:
        return 2.0 * jnp.pi / self.tp


# ---- moments and the sea-state numbers they give back -------------------------------------------


def spectral_moment(omega: ArrayLike, density: ArrayLike, n: int) -> Array:
    """m_n = integral of omega^n S(omega) d omega by the trapezoidal rule on the grid ``omega``
    [rad/s] (last axis) of ``density`` [m^2 s/rad]; units m^2 (rad/s)^n."""
    omega, density = jnp.asarray(omega), jnp.asarray(density)
    return jnp.trapezoid(omega**n * density, omega, axis=-1)


def significant_height(omega: ArrayLike, density: ArrayLike) -> Array:
    """Hm0 = 4 sqrt(m0) [m]."""
    return 4.0 * jnp.sqrt(spectral_moment(omega, density, 0))


def peak_period(omega: ArrayLike, density: ArrayLike) -> Array:
    """2 pi / omega at the grid maximum of ``density`` [s] (resolution: the grid's)."""
    omega = jnp.asarray(omega)
    return 2.0 * jnp.pi / omega[..., jnp.argmax(jnp.asarray(density), axis=-1)]


def mean_period(omega: ArrayLike, density: ArrayLike) -> Array:
    """T1 = 2 pi m0 / m1 [s]."""
    return 2.0 * jnp.pi * spectral_moment(omega, density, 0) / spectral_moment(omega, density, 1)


def zero_crossing_period(omega: ArrayLike, density: ArrayLike) -> Array:
    """Tz = T2 = 2 pi sqrt(m0 / m2) [s]."""
    return 2.0 * jnp.pi * jnp.sqrt(spectral_moment(omega, density, 0) / spectral_moment(omega, density, 2))


# ---- directional spreading -----------------------------------------------------------------------


def cos2s_spreading(theta: ArrayLike, theta_mean: ArrayLike, s: ArrayLike) -> Array:
    """cos-2s spreading function D(theta) [1/rad] about ``theta_mean`` [rad] with spreading
    exponent ``s`` [-] (> 0): Gamma(s + 1) / (2 sqrt(pi) Gamma(s + 1/2)) cos^(2s)((theta - theta_mean) / 2);
    integrates to 1 over any 2 pi interval. Directions in the convention of the caller (towjax:
    the direction waves travel to, clockwise from north)."""
    s = jnp.asarray(s)
    half = 0.5 * (jnp.asarray(theta) - jnp.asarray(theta_mean))
    log_norm = jax.scipy.special.gammaln(s + 1.0) - jax.scipy.special.gammaln(s + 0.5) - jnp.log(2.0 * jnp.sqrt(jnp.pi))
    return jnp.exp(log_norm) * jnp.abs(jnp.cos(half)) ** (2.0 * s)
