"""Oceanographic relations the simulated sea states are judged by (pure numpy, no renderer).

Symbols: ``U`` wind speed (m/s) with its height as a suffix (``U10`` at 10 m, ``U19.5`` at 19.5 m,
``U12.5`` at 12.5 m), ``g`` gravity, ``F`` fetch (m), ``omega`` angular frequency (rad/s), ``k``
wavenumber (rad/m), ``D`` water depth (m), ``Hs`` significant wave height (m), ``m0`` the variance
of the surface elevation (m^2).

Contents (each constant declared once, with its source):

* Pierson-Moskowitz fully developed sea [1]_, [2]_: ``S(omega) = alpha g^2 omega^-5
  exp(-beta (omega_0 / omega)^4)`` with ``omega_0 = g / U19.5``; everything else is derived from
  ``alpha`` and ``beta``: ``omega_p = (4 beta / 5)^(1/4) omega_0 = 0.877 g / U19.5``,
  ``c_p = g / omega_p = 1.14 U19.5``, ``m0 = alpha U19.5^4 / (4 beta g^2)`` and
  ``Hs = 4 sqrt(m0) = 0.209 U19.5^2 / g`` (Stewart's 0.21, eq. 16.33 of [2]_).
* Wind at other heights: Stewart's ``U19.5 = 1.026 U10`` ([2]_ eq. 16.29, stated for neutral
  stability and a drag coefficient of 1.3e-3) is what the Pierson-Moskowitz relations are quoted
  with; and the neutral logarithmic profile ``U(z) = (u*/kappa) ln(z / z0)`` with Smith's (1988)
  roughness ``z0 = alpha_c u*^2 / g + 0.11 nu / u*`` [3]_ (Charnock 1955 plus the smooth-flow
  term) for the 12.5 m of Cox & Munk. Note: the log law itself, with a drag coefficient of 1.3e-3
  at 10 m, gives ``U19.5 / U10 = 1.060``, not 1.026 (``log_wind_ratio``); :func:`hs_pm` takes
  ``conversion='stewart'`` (default) or ``'log'`` and the difference (about 7 % in Hs) is part of
  the uncertainty of "the PM sea for this U10".
* JONSWAP fetch-limited growth [4]_, [5]_: ``g Hs / U10^2 = 1.6e-3 (g F / U10^2)^(1/2)`` and
  ``omega_p = 22 (g^2 / (U10 F))^(1/3)``, capped by the fully developed (PM) values.
* Cox & Munk (1954) clean-surface slope variances [6]_ with U at 12.5 m: upwind
  ``3.16e-3 U (+-0.004)``, crosswind ``0.003 + 1.92e-3 U (+-0.002)``, total
  ``0.003 + 5.12e-3 U (+-0.004)``; the +- are the scatter of their observations about the fit.
* Whitecap coverage of Monahan & O'Muircheartaigh (1980) [7]_: ``W = 3.84e-6 U10^3.41``, declared in
  :mod:`ocean_ref.analysis.whitecap` and re-exported here.
* Linear dispersion ``omega^2 = g k tanh(k D)`` (deep water: ``omega^2 = g k``) [8]_, its phase
  and group speeds and its inverse.

References
----------
.. [1] W. J. Pierson, L. Moskowitz, "A proposed spectral form for fully developed wind seas based on
   the similarity theory of S. A. Kitaigorodskii", J. Geophys. Res. 69(24), 5181-5190, 1964.
.. [2] R. H. Stewart, *Introduction to Physical Oceanography*, Texas A&M University, 2008, ch. 16
   (eqs. 16.28-16.33).
.. [3] S. D. Smith, "Coefficients for sea surface wind stress, heat flux, and wind profiles as a
   function of wind speed and temperature", J. Geophys. Res. 93(C12), 15467-15472, 1988;
   H. Charnock, "Wind stress on a water surface", Q. J. R. Meteorol. Soc. 81, 639-640, 1955.
.. [4] K. Hasselmann et al., "Measurements of wind-wave growth and swell decay during the Joint
   North Sea Wave Project (JONSWAP)", Dtsch. Hydrogr. Z. A8(12), 1973.
.. [5] U.S. Army Coastal Engineering Research Center, *Shore Protection Manual*, 1984, eqs. 3-33
   and 3-34 (the JONSWAP growth laws in this form).
.. [6] C. Cox, W. Munk, "Measurement of the roughness of the sea surface from photographs of the
   sun's glitter", J. Opt. Soc. Am. 44(11), 838-850, 1954.
.. [7] E. C. Monahan, I. O'Muircheartaigh, "Optimal power-law description of oceanic whitecap
   coverage dependence on wind speed", J. Phys. Oceanogr. 10(12), 2094-2099, 1980.
.. [8] O. M. Phillips, *The Dynamics of the Upper Ocean*, 2nd ed., Cambridge University Press, 1977,
   §3.2; J. Tessendorf, "Simulating Ocean Water", SIGGRAPH course notes, 2001, §3.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from realtime.waves.base import G
from realtime.waves.wind import PM_ALPHA, PM_BETA, U19P5_PER_U10

from ..analysis.whitecap import MONAHAN_A, MONAHAN_B, MONAHAN_FIT_RANGE, monahan_coverage
from ..errors import UsageError

# --- Pierson-Moskowitz [1], in the form of [2] eq. 16.28 ------------------------------------------
# alpha, beta and Stewart's U19.5 = 1.026 U10 ([2] eq. 16.29): declared in realtime.waves.wind, where the
# real-time waves turn the wind into a wave height (waves.sea_state = "wind"), imported above
PM_HEIGHT = 19.5  # m: the anemometer height of the PM data

# --- neutral log-law wind profile with Smith's (1988) roughness [3] --------------------------------
KAPPA = 0.40  # von Karman constant (as in [3])
CHARNOCK = 0.011  # alpha_c of z0 = alpha_c u*^2 / g, open ocean [3]
NU_AIR = 1.5e-5  # m^2/s, kinematic viscosity of air near 20 C (smooth-flow term 0.11 nu / u* of [3])
SMOOTH_FLOW = 0.11

# --- JONSWAP fetch-limited growth [4], in the form of [5] ------------------------------------------
JONSWAP_HS = 1.6e-3  # g Hs / U^2 = 1.6e-3 chi^(1/2), chi = g F / U^2
JONSWAP_OMEGA = 22.0  # omega_p = 22 (g^2 / (U F))^(1/3)  (f_p = 3.5 (g/U) chi^-0.33 in [4])

# --- Cox & Munk 1954, clean surface [6]: sigma^2 = a + b U12.5, with the scatter about the fit ----
COX_MUNK_HEIGHT = 12.5  # m (41 ft) anemometer height of [6]
COX_MUNK_UPWIND = (0.0, 3.16e-3, 0.004)  # (a, b, scatter)
COX_MUNK_CROSSWIND = (0.003, 1.92e-3, 0.002)
COX_MUNK_TOTAL = (0.003, 5.12e-3, 0.004)
COX_MUNK_FIT_RANGE = (1.0, 14.0)  # m/s: the winds of the clean-surface observations of [6]


def _wind(u, what: str = "wind speed") -> np.ndarray:
    a = np.asarray(u, np.float64)
    if np.any(~np.isfinite(a)) or np.any(a < 0):
        raise UsageError(f"{what} must be finite and >= 0 m/s (got {u!r})")
    return a


# ----------------------------------------------------------------------------------------------------
# wind profile
def friction_velocity(u10) -> np.ndarray:
    """Friction velocity u* (m/s) of the neutral log law ``U10 = (u*/kappa) ln(10 / z0(u*))``.

    ``z0 = alpha_c u*^2 / g + 0.11 nu / u*`` (Smith 1988 [3]_); solved by fixed-point iteration on
    ``u* = kappa U10 / ln(10 / z0(u*))`` (a contraction for every U10 > 0; 0 for U10 = 0).
    """
    u = _wind(u10)
    us = np.maximum(0.035 * u, 1e-9)  # start near sqrt(1.3e-3) U10
    for _ in range(60):
        z0 = CHARNOCK * us * us / G + SMOOTH_FLOW * NU_AIR / us
        new = KAPPA * u / np.log(10.0 / z0)
        if np.all(np.abs(new - us) <= 1e-12 * np.maximum(u, 1.0)):
            us = new
            break
        us = np.maximum(new, 1e-9)
    return np.where(u > 0, us, 0.0)


def roughness_length(u10) -> np.ndarray:
    """Aerodynamic roughness z0 (m) of the sea for ``U10`` (Smith 1988 [3]_)."""
    us = np.maximum(friction_velocity(u10), 1e-9)
    return CHARNOCK * us * us / G + SMOOTH_FLOW * NU_AIR / us


def wind_at_height(u10, z: float) -> np.ndarray:
    """Wind at height ``z`` (m) from ``U10`` by the neutral log law with Smith's roughness [3]_."""
    if not (math.isfinite(z) and z > 0):
        raise UsageError(f"height must be a finite number of metres > 0 (got {z!r})")
    u = _wind(u10)
    return np.where(u > 0, friction_velocity(u) / KAPPA * np.log(z / roughness_length(u)), 0.0)


def log_wind_ratio(z: float, drag_coefficient: float = 1.3e-3) -> float:
    """``U(z) / U10`` of the log law whose 10 m drag coefficient is ``C_D = (kappa / ln(10/z0))^2``.

    With Stewart's ``C_D = 1.3e-3`` this gives 1.060 at 19.5 m (his eq. 16.29 prints 1.026).
    """
    ln10 = KAPPA / math.sqrt(drag_coefficient)
    return (ln10 + math.log(z / 10.0)) / ln10


def u19p5(u10, conversion: str = "stewart") -> np.ndarray:
    """``U19.5`` from ``U10``: ``'stewart'`` 1.026 U10 ([2]_ eq. 16.29) or ``'log'`` (log law, [3]_)."""
    if conversion == "stewart":
        return U19P5_PER_U10 * _wind(u10)
    if conversion == "log":
        return wind_at_height(u10, PM_HEIGHT)
    raise UsageError(f"wind conversion {conversion!r} is unknown; allowed: stewart | log")


def u12p5(u10) -> np.ndarray:
    """``U12.5`` (the Cox-Munk anemometer height) from ``U10`` by the log law of [3]_."""
    return wind_at_height(u10, COX_MUNK_HEIGHT)


# ----------------------------------------------------------------------------------------------------
# Pierson-Moskowitz
def pm_spectrum(omega, u19_5) -> np.ndarray:
    """PM frequency spectrum ``S(omega)`` (m^2 s / rad), one-sided: ``int_0^inf S domega = m0``."""
    w = np.asarray(omega, np.float64)
    u = float(_wind(u19_5))
    if u == 0:
        return np.zeros_like(w)
    w0 = G / u
    with np.errstate(divide="ignore", over="ignore", invalid="ignore"):
        s = PM_ALPHA * G * G * w ** -5.0 * np.exp(-PM_BETA * (w0 / w) ** 4)
    return np.where(w > 0, s, 0.0)


def pm_peak_omega(u19_5) -> np.ndarray:
    """``omega_p = (4 beta / 5)^(1/4) g / U19.5`` (dS/domega = 0; 0.877 g / U19.5, [2]_ eq. 16.30)."""
    u = _wind(u19_5)
    with np.errstate(divide="ignore"):
        return np.where(u > 0, (0.8 * PM_BETA) ** 0.25 * G / np.where(u > 0, u, 1.0), np.inf)


def pm_peak_speed(u19_5) -> np.ndarray:
    """Phase speed of the peak, deep water: ``c_p = g / omega_p`` (1.14 U19.5, [2]_ eq. 16.31)."""
    return G / pm_peak_omega(u19_5)


def pm_m0(u19_5) -> np.ndarray:
    """Elevation variance ``m0 = alpha U19.5^4 / (4 beta g^2)`` (2.74e-3 U^4/g^2, [2]_ eq. 16.32)."""
    u = _wind(u19_5)
    return PM_ALPHA * u ** 4 / (4.0 * PM_BETA * G * G)


def pm_hs(u19_5) -> np.ndarray:
    """``Hs = 4 sqrt(m0)`` of the PM sea (0.21 U19.5^2 / g, [2]_ eq. 16.33)."""
    return 4.0 * np.sqrt(pm_m0(u19_5))


def hs_pm(u10, conversion: str = "stewart") -> np.ndarray:
    """PM ``Hs`` for a wind ``U10`` (see :func:`u19p5` for ``conversion``)."""
    return pm_hs(u19p5(u10, conversion))


# ----------------------------------------------------------------------------------------------------
# JONSWAP fetch-limited growth
@dataclass(frozen=True)
class FetchLimitedSea:
    """Hs (m) and omega_p (rad/s) of a fetch-limited sea and whether the PM cap engaged."""

    hs: float
    omega_p: float
    fully_developed: bool


def jonswap_growth(u10: float, fetch: float, conversion: str = "stewart") -> FetchLimitedSea:
    """Fetch-limited ``Hs`` and ``omega_p`` of JONSWAP [4]_, [5]_, capped by the PM sea.

    ``Hs = 1.6e-3 U10^2 / g (g F / U10^2)^(1/2)``, ``omega_p = 22 (g^2 / (U10 F))^(1/3)``; where the
    fetch is long enough for the sea to be fully developed, ``Hs <= hs_pm(U10)`` and
    ``omega_p >= pm_peak_omega(U19.5)``.
    """
    u = float(_wind(u10))
    if not (math.isfinite(fetch) and fetch > 0):
        raise UsageError(f"fetch must be a finite number of metres > 0 (got {fetch!r})")
    if u == 0:
        return FetchLimitedSea(0.0, math.inf, True)
    chi = G * fetch / (u * u)
    hs = JONSWAP_HS * u * u / G * math.sqrt(chi)
    wp = JONSWAP_OMEGA * (G * G / (u * fetch)) ** (1.0 / 3.0)
    u195 = float(u19p5(u, conversion))
    hs_cap, wp_cap = float(pm_hs(u195)), float(pm_peak_omega(u195))
    full = hs >= hs_cap or wp <= wp_cap
    return FetchLimitedSea(min(hs, hs_cap), max(wp, wp_cap), bool(full))


# ----------------------------------------------------------------------------------------------------
# Cox & Munk
@dataclass(frozen=True)
class SlopeVariance:
    """Mean-square slopes upwind, crosswind and total, each with the scatter of the observations."""

    upwind: float
    crosswind: float
    total: float
    upwind_scatter: float
    crosswind_scatter: float
    total_scatter: float
    wind_12p5: float


def cox_munk(u12_5) -> SlopeVariance:
    """Clean-surface slope variances of Cox & Munk (1954) [6]_ for the wind at 12.5 m (m/s)."""
    u = float(_wind(u12_5))
    (au, bu, su), (ac, bc, sc), (at, bt, st) = COX_MUNK_UPWIND, COX_MUNK_CROSSWIND, COX_MUNK_TOTAL
    return SlopeVariance(au + bu * u, ac + bc * u, at + bt * u, su, sc, st, u)


def cox_munk_u10(u10) -> SlopeVariance:
    """:func:`cox_munk` for a wind given at 10 m (converted by :func:`u12p5`)."""
    return cox_munk(float(u12p5(u10)))


# ----------------------------------------------------------------------------------------------------
# dispersion
def omega_of_k(k, depth: float = math.inf) -> np.ndarray:
    """``omega = sqrt(g k tanh(k D))`` (deep water for ``depth = inf``: ``sqrt(g k)``)."""
    k = np.asarray(k, np.float64)
    if math.isinf(depth):
        return np.sqrt(G * k)
    return np.sqrt(G * k * np.tanh(k * depth))


def phase_speed(k, depth: float = math.inf) -> np.ndarray:
    """``c = omega / k``."""
    k = np.asarray(k, np.float64)
    return omega_of_k(k, depth) / k


def group_speed(k, depth: float = math.inf) -> np.ndarray:
    """``c_g = d omega / dk = c/2 (1 + 2 k D / sinh(2 k D))`` (deep water: c / 2)."""
    k = np.asarray(k, np.float64)
    c = phase_speed(k, depth)
    if math.isinf(depth):
        return 0.5 * c
    kd = 2.0 * k * depth
    with np.errstate(over="ignore"):
        return 0.5 * c * (1.0 + np.where(kd < 700, kd / np.sinh(np.minimum(kd, 700)), 0.0))


def k_of_omega(omega, depth: float = math.inf) -> np.ndarray:
    """Inverse of :func:`omega_of_k` (Newton's method on ``omega^2 = g k tanh(k D)``)."""
    w = np.asarray(omega, np.float64)
    k = w * w / G  # deep-water value: exact for D = inf, a lower bound otherwise
    if math.isinf(depth):
        return k
    k = np.maximum(k, w / math.sqrt(G * depth))  # the shallow-water value is a bound too
    for _ in range(50):
        t = np.tanh(k * depth)
        f = G * k * t - w * w
        df = G * t + G * k * depth * (1.0 - t * t)
        step = f / df
        k = k - step
        if np.all(np.abs(step) <= 1e-14 * np.maximum(k, 1e-300)):
            break
    return k


__all__ = [
    "PM_ALPHA", "PM_BETA", "U19P5_PER_U10", "KAPPA", "CHARNOCK", "JONSWAP_HS", "JONSWAP_OMEGA",
    "COX_MUNK_UPWIND", "COX_MUNK_CROSSWIND", "COX_MUNK_TOTAL", "COX_MUNK_FIT_RANGE", "MONAHAN_A",
    "MONAHAN_B", "MONAHAN_FIT_RANGE", "FetchLimitedSea", "SlopeVariance", "friction_velocity",
    "roughness_length", "wind_at_height", "log_wind_ratio", "u19p5", "u12p5", "pm_spectrum",
    "pm_peak_omega", "pm_peak_speed", "pm_m0", "pm_hs", "hs_pm", "jonswap_growth", "cox_munk",
    "cox_munk_u10", "monahan_coverage", "omega_of_k", "phase_speed", "group_speed", "k_of_omega",
]
