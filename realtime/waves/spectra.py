"""Empirical ocean wave spectra, directional spreading and the dispersion relation.

Three families, each one registry and one dispatcher (colour-science style):

- frequency spectra ``S(omega)`` (m^2 s, variance per unit angular frequency): :data:`SPECTRA`,
  :func:`frequency_spectrum`, :func:`peak_frequency`;
- directional spreading ``D(omega, theta)`` (1/rad, integrates to 1 over theta in (-pi, pi]):
  :data:`SPREADING`, :func:`spreading`;
- dispersion ``omega(k)`` deep (``omega^2 = g k``) or finite depth (``omega^2 = g k tanh(k D)``):
  :data:`DISPERSION`, :func:`dispersion`, :func:`group_velocity`, :func:`wavenumber`.

:class:`SeaSpectrum` joins them into the directional wavenumber spectrum ``Psi(kx, kz)`` a spectral
ocean samples (:mod:`realtime.waves.spectrum`). Conventions: ``theta`` is measured from the wind
direction; U10 is the wind speed at 10 m (the scene's ``waves.wind_speed``); every spectrum is
one-sided in omega (omega > 0) and its zeroth moment ``m0 = int S domega`` is the variance of the
surface elevation, so ``Hs = 4 sqrt(m0)``.

Conversions (Horvath 2015): a spectrum in omega becomes one in k by the dispersion Jacobian,
``S(k) = S(omega(k)) domega/dk``, and with the spreading ``Psi(k, theta) = S(k) D(omega, theta) / k``
per unit area of the (kx, kz) plane (the 1/k is the polar Jacobian: ``int Psi k dk dtheta = m0``).
A real cosine of amplitude a has variance a^2 / 2, so the mode of a grid cell Delta kx Delta kz has
the amplitude :func:`mode_amplitude` ``a = sqrt(2 Psi Delta kx Delta kz)``.

References
----------
.. [Tessendorf2001] J. Tessendorf, "Simulating Ocean Water", SIGGRAPH 2001 course notes.
.. [Horvath2015] C. J. Horvath, "Empirical directional wave spectra for computer graphics",
   DigiPro 2015, pp. 29-39.
.. [Phillips1958] O. M. Phillips, "The equilibrium range in the spectrum of wind-generated waves",
   J. Fluid Mech. 4 (1958) 426-434.
.. [PM1964] W. J. Pierson, L. Moskowitz, "A proposed spectral form for fully developed wind seas
   based on the similarity theory of S. A. Kitaigorodskii", J. Geophys. Res. 69 (1964) 5181-5190.
.. [Hasselmann1973] K. Hasselmann et al., "Measurements of wind-wave growth and swell decay during
   the Joint North Sea Wave Project (JONSWAP)", Dtsch. Hydrogr. Z. A8 (1973) no. 12.
.. [Bouws1985] E. Bouws, H. Guenther, W. Rosenthal, C. L. Vincent, "Similarity of the wind wave
   spectrum in finite depth water: 1. Spectral form", J. Geophys. Res. 90 (1985) 975-986 (TMA).
.. [Kitaigorodskii1975] S. A. Kitaigorodskii, V. P. Krasitskii, M. M. Zaslavskii, "On Phillips'
   theory of equilibrium range in the spectra of wind-generated gravity waves", J. Phys. Oceanogr.
   5 (1975) 410-420.
.. [Thompson1983] E. F. Thompson, C. L. Vincent, "Prediction of wave height in shallow water",
   Proc. Coastal Structures '83, ASCE (1983) 1000-1008 (the piecewise form of Phi).
.. [Mitsuyasu1975] H. Mitsuyasu et al., "Observations of the directional spectrum of ocean waves
   using a cloverleaf buoy", J. Phys. Oceanogr. 5 (1975) 750-760.
.. [Hasselmann1980] D. E. Hasselmann, M. Dunckel, J. A. Ewing, "Directional wave spectra observed
   during JONSWAP 1973", J. Phys. Oceanogr. 10 (1980) 1264-1280.
.. [Donelan1985] M. A. Donelan, J. Hamilton, W. H. Hui, "Directional spectra of wind-generated
   waves", Phil. Trans. R. Soc. Lond. A 315 (1985) 509-562.
.. [Banner1990] M. L. Banner, "Equilibrium spectra of wind waves", J. Phys. Oceanogr. 20 (1990)
   966-984 (the high-frequency beta_s).
.. [Longuet-Higgins1963] M. S. Longuet-Higgins, D. E. Cartwright, N. D. Smith, "Observations of the
   directional spectrum of sea waves using the motions of a floating buoy", Ocean Wave Spectra,
   Prentice-Hall (1963) 111-136 (the cos-2s form and its normalisation Q(s)).
.. [Stewart2008] R. H. Stewart, "Introduction to Physical Oceanography", Texas A&M (2008), ch. 16
   (U19.5 = 1.026 U10; PM peak and height relations).
"""

from __future__ import annotations

import inspect
import math
from dataclasses import dataclass

import numpy as np
from scipy.special import gammaln

from .base import G

# ---------------------------------------------------------------------------------------------------
# constants, each with its source
ALPHA_PM = 8.1e-3  # Phillips' constant alpha [Phillips1958], adopted by [PM1964]
BETA_PM = 0.74  # PM shape constant beta, with omega_0 = g / U19.5 [PM1964]
U19_5_PER_U10 = 1.026  # U19.5 ~ 1.026 U10 (neutral log profile, C_D = 1.3e-3) [Stewart2008]
JONSWAP_ALPHA = (0.076, -0.22)  # alpha = 0.076 chi^-0.22, chi = g F / U10^2 [Hasselmann1973]
JONSWAP_PEAK = (3.5, -0.33)  # f_p = 3.5 (g / U10) chi^-0.33 (Hz) [Hasselmann1973]
JONSWAP_BETA = 5.0 / 4.0  # exp(-5/4 (omega_p / omega)^4) [Hasselmann1973]
JONSWAP_SIGMA = (0.07, 0.09)  # peak width below / above omega_p [Hasselmann1973]
JONSWAP_GAMMA = 3.3  # mean peak enhancement [Hasselmann1973]
MITSUYASU = (11.5, -2.5, 5.0, -2.5)  # s_p = 11.5 (omega_p U10 / g)^-2.5; s ~ (w/wp)^5 | ^-2.5 [Mitsuyasu1975]
HASSELMANN = (6.97, 4.06, 9.77, -2.33, -1.45, 1.17)  # s below / above the peak [Hasselmann1980]
DONELAN = (2.61, 1.3, 2.28, -1.3, 0.95, 1.6)  # beta_s = 2.61 r^1.3 | 2.28 r^-1.3, r = w/wp [Donelan1985]
BANNER = (-0.4, 0.8393, -0.567)  # beta_s = 10^(-0.4 + 0.8393 exp(-0.567 ln r^2)), r >= 1.6 [Banner1990]
SWELL_SHAPE = 16.0  # s_xi = 16 tanh(omega_p / omega) xi^2 [Horvath2015]
SPREADING_QUADRATURE = 1024  # periodic trapezoid nodes for lobes normalised numerically


# ---------------------------------------------------------------------------------------------------
# helpers
def u19_5(U10):
    """Wind speed at 19.5 m from the wind at 10 m, ``U19.5 = 1.026 U10`` [Stewart2008]."""
    return U19_5_PER_U10 * np.asarray(U10, np.float64)


def _filter(fn, kwargs: dict) -> dict:
    """The keyword arguments ``fn`` accepts (so one parameter set drives every method)."""
    names = inspect.signature(fn).parameters
    return {k: v for k, v in kwargs.items() if k in names}


def _dispatch(registry: dict, method: str, family: str):
    try:
        return registry[str(method).lower()]
    except KeyError:
        raise ValueError(f"unknown {family} '{method}'; allowed: {' | '.join(registry)}") from None


def _alpha_beta(omega, alpha, beta, omega_m, g):
    """``alpha g^2 omega^-5 exp(-beta (omega_m / omega)^4)``, 0 at omega <= 0 (no inf * 0)."""
    w = np.asarray(omega, np.float64)
    out = np.zeros_like(w)
    pos = w > 0
    wp = w[pos]
    out[pos] = np.exp(np.log(alpha * g * g) - 5.0 * np.log(wp) - beta * (omega_m / wp) ** 4)
    return out


# ---------------------------------------------------------------------------------------------------
# dispersion
def dispersion_deep(k, *, g=G):
    """Deep water, ``omega = sqrt(g k)`` [Tessendorf2001, eq. 14]."""
    return np.sqrt(g * np.maximum(np.asarray(k, np.float64), 0.0))


def dispersion_finite(k, *, depth, g=G):
    """Finite depth D, ``omega = sqrt(g k tanh(k D))`` [Tessendorf2001, eq. 15]."""
    k = np.maximum(np.asarray(k, np.float64), 0.0)
    return np.sqrt(g * k * np.tanh(k * depth))


DISPERSION = {"deep": dispersion_deep, "finite": dispersion_finite}


def dispersion(k, depth=None, *, g=G):
    """Angular frequency omega(k) (rad/s); ``depth`` None or 0 = deep water (:data:`DISPERSION`)."""
    if not depth:
        return dispersion_deep(k, g=g)
    return dispersion_finite(k, depth=depth, g=g)


def group_velocity(k, depth=None, *, g=G):
    """``domega/dk`` (m/s): ``g / (2 omega)`` deep; finite depth
    ``g (tanh(kD) + kD sech^2(kD)) / (2 omega)``; at k = 0 the shallow limit ``sqrt(g D)`` (deep: inf)."""
    k = np.maximum(np.asarray(k, np.float64), 0.0)
    w = dispersion(k, depth, g=g)
    if not depth:
        with np.errstate(divide="ignore"):
            return np.where(k > 0, g / (2.0 * np.where(w > 0, w, 1.0)), np.inf)
    kd = k * depth
    num = g * (np.tanh(kd) + kd / np.cosh(np.minimum(kd, 350.0)) ** 2)
    with np.errstate(divide="ignore", invalid="ignore"):
        cg = num / (2.0 * w)
    return np.where(k > 0, cg, math.sqrt(g * depth))


def wavenumber(omega, depth=None, *, g=G, rtol=1e-13, max_iter=50):
    """The inverse of :func:`dispersion`: k(omega) (rad/m).

    Deep water ``k = omega^2 / g``. Finite depth: Newton's method on ``g k tanh(kD) - omega^2``
    from ``k0 = k_inf / sqrt(tanh(k_inf D))`` (the shallow and deep limits), vectorised; stops when
    every relative step is below ``rtol`` and raises if ``max_iter`` steps do not get there.
    """
    w = np.abs(np.asarray(omega, np.float64))
    k_inf = w * w / g
    if not depth:
        return k_inf
    k = np.where(w > 0, k_inf / np.sqrt(np.tanh(np.maximum(k_inf * depth, 1e-300))), 0.0)
    for _ in range(max_iter):
        kd = k * depth
        th = np.tanh(kd)
        f = g * k * th - w * w
        df = g * (th + kd / np.cosh(np.minimum(kd, 350.0)) ** 2)
        step = np.where(df > 0, f / np.where(df > 0, df, 1.0), 0.0)
        k = k - step
        if np.all(np.abs(step) <= rtol * np.maximum(k, 1e-300)):
            return k
    raise ArithmeticError(f"wavenumber: Newton did not converge in {max_iter} steps (depth {depth})")


def kitaigorodskii(omega, depth, *, g=G):
    """The Kitaigorodskii depth function Phi(omega_h), ``omega_h = omega sqrt(D / g)`` [Kitaigorodskii1975].

    Exact form: the k^-3 equilibrium range carried from deep to finite depth,
    ``Phi = (k_inf / k)^3 (dk/domega) / (dk_inf/domega)`` with ``k_inf = omega^2 / g``; limits
    ``Phi -> omega_h^2 / 2`` (shallow) and 1 (deep). [Thompson1983]'s piecewise form approximates it.
    """
    w = np.asarray(omega, np.float64)
    k = wavenumber(w, depth, g=g)
    k_inf = w * w / g
    with np.errstate(divide="ignore", invalid="ignore"):
        phi = (k_inf / k) ** 3 / group_velocity(k, depth, g=g) / (2.0 * w / g)
    return np.where(w > 0, phi, 0.0)


# ---------------------------------------------------------------------------------------------------
# frequency spectra S(omega), m^2 s
def phillips(omega, *, U10, small_wave=0.0, g=G):
    """Phillips spectrum [Tessendorf2001, eq. 40] as a frequency spectrum (deep water).

    Tessendorf's ``P(k) = A exp(-1/(kL)^2) / k^4 |k^.w^|^2`` with ``L = U^2 / g`` and the optional
    small-wave factor ``exp(-k^2 l^2)``. Its free constant A is fixed here by Phillips' equilibrium
    range: the omnidirectional ``S(k) = pi A k^-3`` (``int |k^.w^|^2 dtheta = pi``) equals
    ``alpha / 2 k^-3``, the deep-water image of ``alpha g^2 omega^-5`` [Phillips1958], so
    ``A = alpha / (2 pi)`` with alpha = 8.1e-3, and in omega (``k = omega^2 / g``)::

        S(omega) = alpha g^2 omega^-5 exp(-(g / (U omega))^4) exp(-(omega^2 l / g)^2)

    (the alpha-beta form with beta = 1, omega_0 = g / U; its spreading is :func:`spreading_cos2`).
    """
    S = _alpha_beta(omega, ALPHA_PM, 1.0, g / U10, g)
    if small_wave > 0.0:
        k = np.asarray(omega, np.float64) ** 2 / g
        S = S * np.exp(-(k * small_wave) ** 2)
    return S


def pierson_moskowitz(omega, *, U10, g=G):
    """Pierson-Moskowitz, fully developed sea [PM1964]::

        S(omega) = alpha g^2 omega^-5 exp(-beta (omega_0 / omega)^4),  omega_0 = g / U19.5

    alpha = 8.1e-3, beta = 0.74, U19.5 = 1.026 U10 (:func:`u19_5`). Horvath 2015 writes the same
    curve with ``omega_m = 0.87 g / U`` and ``beta = 0.74 / 0.87^4 = 1.291``.
    """
    return _alpha_beta(omega, ALPHA_PM, BETA_PM, g / u19_5(U10), g)


def jonswap_alpha(*, U10, fetch, g=G):
    """``alpha = 0.076 chi^-0.22``, ``chi = g F / U10^2`` [Hasselmann1973]."""
    a, e = JONSWAP_ALPHA
    return a * (g * fetch / (U10 * U10)) ** e


def jonswap_peak(*, U10, fetch, g=G):
    """``omega_p = 2 pi 3.5 (g / U10) chi^-0.33`` (rad/s) [Hasselmann1973]; Horvath 2015 writes it
    ``22 (g^2 / (U10 F))^(1/3)``."""
    c, e = JONSWAP_PEAK
    return 2.0 * math.pi * c * (g / U10) * (g * fetch / (U10 * U10)) ** e


def jonswap(omega, *, U10, fetch, gamma=JONSWAP_GAMMA, g=G):
    """JONSWAP, fetch-limited sea [Hasselmann1973]::

        S(omega) = alpha g^2 omega^-5 exp(-5/4 (omega_p / omega)^4) gamma^r,
        r = exp(-(omega - omega_p)^2 / (2 sigma^2 omega_p^2)),  sigma = 0.07 (omega <= omega_p) | 0.09

    with alpha :func:`jonswap_alpha` and omega_p :func:`jonswap_peak`; fetch F in metres.
    """
    w = np.asarray(omega, np.float64)
    wp = jonswap_peak(U10=U10, fetch=fetch, g=g)
    sigma = np.where(w <= wp, JONSWAP_SIGMA[0], JONSWAP_SIGMA[1])
    r = np.exp(-((w - wp) ** 2) / (2.0 * sigma * sigma * wp * wp))
    return _alpha_beta(w, jonswap_alpha(U10=U10, fetch=fetch, g=g), JONSWAP_BETA, wp, g) * gamma ** r


def tma(omega, *, U10, fetch, depth, gamma=JONSWAP_GAMMA, g=G):
    """TMA, JONSWAP in water of depth D [Bouws1985]: ``S_TMA = S_JONSWAP Phi(omega_h)``
    (:func:`kitaigorodskii`; [Horvath2015])."""
    if not depth or depth <= 0:
        raise ValueError("tma needs a finite depth > 0 (m)")
    return jonswap(omega, U10=U10, fetch=fetch, gamma=gamma, g=g) * kitaigorodskii(omega, depth, g=g)


SPECTRA = {"phillips": phillips, "pierson_moskowitz": pierson_moskowitz, "jonswap": jonswap, "tma": tma}


def frequency_spectrum(omega, method="jonswap", **kwargs):
    """S(omega) (m^2 s) by ``method`` of :data:`SPECTRA`; keyword arguments a method does not take
    are ignored (so one parameter set serves every method).
    """
    fn = _dispatch(SPECTRA, method, "spectrum")
    return fn(omega, **_filter(fn, kwargs))


def peak_frequency(method="jonswap", *, U10, fetch=None, g=G, **_):
    """omega_p (rad/s) of a spectrum: Phillips ``(4/5)^(1/4) g / U10``; PM ``(4 beta / 5)^(1/4) g /
    U19.5 = 0.877 g / U19.5`` [Stewart2008]; JONSWAP and TMA the JONSWAP parameter :func:`jonswap_peak`
    (the depth function moves TMA's maximum a little; spreading uses this parameter)."""
    m = str(method).lower()
    _dispatch(SPECTRA, m, "spectrum")
    if m == "phillips":
        return 0.8 ** 0.25 * g / U10
    if m == "pierson_moskowitz":
        return (0.8 * BETA_PM) ** 0.25 * g / float(u19_5(U10))
    return jonswap_peak(U10=U10, fetch=fetch, g=g)


# ---------------------------------------------------------------------------------------------------
# directional spreading D(omega, theta), 1/rad, int_{-pi}^{pi} D dtheta = 1
def cos2s_norm(s):
    """``Q(s) = 2^(2s-1) / pi Gamma(s+1)^2 / Gamma(2s+1)`` [Longuet-Higgins1963], in logs (s may be
    large)."""
    s = np.asarray(s, np.float64)
    return np.exp((2 * s - 1) * math.log(2.0) - math.log(math.pi) + 2 * gammaln(s + 1) - gammaln(2 * s + 1))


def _cos2s(theta, s):
    """``Q(s) |cos(theta / 2)|^(2s)``."""
    c = np.abs(np.cos(0.5 * np.asarray(theta, np.float64)))
    with np.errstate(divide="ignore"):
        return cos2s_norm(s) * np.exp(2 * s * np.log(c))


def swell_shape(omega, *, omega_p, swell):
    """``s_xi = 16 tanh(omega_p / omega) xi^2`` [Horvath2015]: the elongation of swell."""
    w = np.asarray(omega, np.float64)
    with np.errstate(divide="ignore"):
        return SWELL_SHAPE * np.tanh(np.where(w > 0, omega_p / np.where(w > 0, w, 1.0), np.inf)) * swell ** 2


def mitsuyasu_shape(omega, *, omega_p, U10, g=G):
    """s(omega) of [Mitsuyasu1975]: ``s_p (omega / omega_p)^5`` below the peak, ``^-2.5`` above,
    ``s_p = 11.5 (omega_p U10 / g)^-2.5``."""
    c, e, lo, hi = MITSUYASU
    r = np.asarray(omega, np.float64) / omega_p
    return c * (omega_p * U10 / g) ** e * np.where(r <= 1.0, r ** lo, r ** hi)


def hasselmann_shape(omega, *, omega_p, U10, g=G):
    """s(omega) of [Hasselmann1980]: ``6.97 r^4.06`` for r = omega / omega_p < 1, else
    ``9.77 r^mu``, ``mu = -2.33 - 1.45 (U10 / c_p - 1.17)``, ``c_p = g / omega_p``."""
    a, ea, b, mu0, mu1, mu2 = HASSELMANN
    r = np.asarray(omega, np.float64) / omega_p
    mu = mu0 + mu1 * (U10 * omega_p / g - mu2)
    return np.where(r < 1.0, a * r ** ea, b * r ** mu)


def spreading_mitsuyasu(theta, omega, *, omega_p, U10, swell=0.0, g=G):
    """cos-2s of [Mitsuyasu1975] ``Q(s) |cos(theta / 2)|^(2s)``; swell adds s_xi to s (the product
    of two cos-2s lobes is one with the summed exponent, so Q(s + s_xi) normalises it exactly)."""
    s = mitsuyasu_shape(omega, omega_p=omega_p, U10=U10, g=g)
    return _cos2s(theta, s + swell_shape(omega, omega_p=omega_p, swell=swell))


def spreading_hasselmann(theta, omega, *, omega_p, U10, swell=0.0, g=G):
    """cos-2s with the exponents of [Hasselmann1980] (see :func:`hasselmann_shape`), swell as in
    :func:`spreading_mitsuyasu`."""
    s = hasselmann_shape(omega, omega_p=omega_p, U10=U10, g=g)
    return _cos2s(theta, s + swell_shape(omega, omega_p=omega_p, swell=swell))


def donelan_banner_beta(omega, *, omega_p):
    """beta_s: ``2.61 r^1.3`` (r < 0.95), ``2.28 r^-1.3`` (0.95 <= r < 1.6) [Donelan1985],
    ``10^(-0.4 + 0.8393 exp(-0.567 ln r^2))`` (r >= 1.6) [Banner1990]; r = omega / omega_p."""
    a, ea, b, eb, r1, r2 = DONELAN
    c0, c1, c2 = BANNER
    r = np.maximum(np.asarray(omega, np.float64) / omega_p, 1e-300)
    return np.where(r < r1, a * r ** ea,
                    np.where(r < r2, b * r ** eb, 10.0 ** (c0 + c1 * np.exp(c2 * np.log(r * r)))))


def _normalised_numerically(lobe, theta, omega):
    """``lobe(theta, omega) / int lobe dtheta`` over (-pi, pi] (periodic trapezoid, exact to round-off
    for smooth lobes at :data:`SPREADING_QUADRATURE` nodes)."""
    n = SPREADING_QUADRATURE
    nodes = -math.pi + (np.arange(n) + 0.5) * (2 * math.pi / n)
    w = np.asarray(omega, np.float64)
    flat = w.reshape(-1)
    uniq, inv = np.unique(flat, return_inverse=True)
    integral = (lobe(nodes[None, :], uniq[:, None]).sum(axis=1) * (2 * math.pi / n))[inv].reshape(w.shape)
    return lobe(theta, w) / integral


def spreading_donelan_banner(theta, omega, *, omega_p, swell=0.0):
    """``beta_s / (2 tanh(beta_s pi)) sech^2(beta_s theta)`` [Donelan1985, Banner1990] (normalised
    analytically); with swell the product with ``|cos(theta/2)|^(2 s_xi)`` is normalised numerically
    (:func:`_normalised_numerically`) as [Horvath2015] prescribes."""
    def sech2(th, w):
        b = donelan_banner_beta(w, omega_p=omega_p)
        return 1.0 / np.cosh(np.minimum(np.abs(b * th), 350.0)) ** 2, b

    if swell <= 0.0:
        d, b = sech2(np.asarray(theta, np.float64), omega)
        return b / (2.0 * np.tanh(b * math.pi)) * d

    def lobe(th, w):
        c = np.abs(np.cos(0.5 * th))
        with np.errstate(divide="ignore"):
            return sech2(th, w)[0] * np.exp(2 * swell_shape(w, omega_p=omega_p, swell=swell) * np.log(c))

    return _normalised_numerically(lobe, np.asarray(theta, np.float64), omega)


def spreading_cos2(theta, omega=None):
    """Tessendorf's ``|k^.w^|^2 = cos^2 theta`` [Tessendorf2001, eq. 40], normalised: ``cos^2(theta) /
    pi`` (waves along and against the wind alike, as in the paper); the Phillips spectrum's own."""
    return np.cos(np.asarray(theta, np.float64)) ** 2 / math.pi


SPREADING = {"mitsuyasu": spreading_mitsuyasu, "hasselmann": spreading_hasselmann,
             "donelan_banner": spreading_donelan_banner, "cos2": spreading_cos2}


def spreading(theta, omega, method="mitsuyasu", **kwargs):
    """D(omega, theta) (1/rad) by ``method`` of :data:`SPREADING`; theta from the wind direction.

    Keyword arguments: ``omega_p`` (rad/s), ``U10`` (m/s), ``swell`` xi >= 0 [Horvath2015], ``g``;
    those a method does not take are ignored.
    """
    fn = _dispatch(SPREADING, method, "spreading")
    return fn(theta, omega, **_filter(fn, kwargs))


# ---------------------------------------------------------------------------------------------------
def mode_amplitude(psi, dkx, dkz):
    """``a = sqrt(2 Psi Delta kx Delta kz)``: the amplitude (m) of a real cosine carrying the variance
    ``Psi Delta kx Delta kz`` of one grid cell of the directional wavenumber spectrum [Horvath2015]."""
    return np.sqrt(2.0 * np.asarray(psi, np.float64) * dkx * dkz)


@dataclass(frozen=True)
class SeaSpectrum:
    """A directional sea: frequency spectrum, spreading, wind and depth.

    Parameters
    ----------
    spectrum, spreading : names of :data:`SPECTRA` and :data:`SPREADING`.
    U10 : wind speed at 10 m (m/s), > 0.
    wind_direction : heading of the wind in the x/z plane (radians from +x towards +z).
    fetch : fetch (m) for JONSWAP and TMA.
    gamma : JONSWAP peak enhancement.
    depth : water depth (m); 0 = deep water. Sets the dispersion of every spectrum; TMA needs it.
    swell : Horvath's swell xi >= 0 (0 = none).
    small_wave : Phillips' small-wave cut-off length l (m), 0 = none.
    """

    spectrum: str = "jonswap"
    spreading: str = "mitsuyasu"
    U10: float = 8.0
    wind_direction: float = 0.0
    fetch: float = 100e3
    gamma: float = JONSWAP_GAMMA
    depth: float = 0.0
    swell: float = 0.0
    small_wave: float = 0.0
    g: float = G

    def __post_init__(self):
        _dispatch(SPECTRA, self.spectrum, "spectrum")
        _dispatch(SPREADING, self.spreading, "spreading")
        if not self.U10 > 0:
            raise ValueError(f"SeaSpectrum needs a wind speed U10 > 0 (got {self.U10})")
        if self.spectrum in ("jonswap", "tma") and not self.fetch > 0:
            raise ValueError(f"{self.spectrum} needs a fetch > 0 (got {self.fetch})")
        if self.spectrum == "tma" and not self.depth > 0:
            raise ValueError("tma needs a finite depth > 0 (m)")

    @classmethod
    def from_waves(cls, waves) -> SeaSpectrum:
        """From a scene's ``[waves]`` section (keys ``spectrum``, ``spreading``, ``wind_speed``,
        ``wind_direction`` in degrees, ``fetch`` in km, ``gamma``, ``depth``, ``swell``)."""
        return cls(spectrum=waves.spectrum, spreading=waves.spreading, U10=float(waves.wind_speed),
                   wind_direction=math.radians(float(waves.wind_direction)),
                   fetch=float(waves.fetch) * 1e3, gamma=float(waves.gamma), depth=float(waves.depth),
                   swell=float(waves.swell))

    @property
    def _kw(self) -> dict:
        return dict(U10=self.U10, fetch=self.fetch, gamma=self.gamma, depth=self.depth or None,
                    small_wave=self.small_wave, g=self.g)

    @property
    def omega_p(self) -> float:
        """Peak angular frequency parameter (rad/s), :func:`peak_frequency`."""
        return float(peak_frequency(self.spectrum, **self._kw))

    def S_omega(self, omega):
        """Frequency spectrum S(omega) (m^2 s)."""
        return frequency_spectrum(omega, self.spectrum, **self._kw)

    def dispersion(self, k):
        """omega(k) for this sea's depth."""
        return dispersion(k, self.depth or None, g=self.g)

    def S_k_omni(self, k):
        """Omnidirectional wavenumber spectrum ``S(k) = S(omega(k)) domega/dk`` (m^3)."""
        k = np.asarray(k, np.float64)
        cg = group_velocity(k, self.depth or None, g=self.g)
        return np.where(k > 0, self.S_omega(self.dispersion(k)) * np.where(k > 0, cg, 0.0), 0.0)

    def D(self, theta, omega):
        """Spreading D(omega, theta) (1/rad), theta from the wind."""
        return spreading(theta, omega, self.spreading, omega_p=self.omega_p, U10=self.U10,
                         swell=self.swell, g=self.g)

    def S_k(self, kx, kz):
        """Directional wavenumber spectrum ``Psi(kx, kz) = S(k) D(omega, theta) / k`` (m^4), 0 at k = 0."""
        kx, kz = np.broadcast_arrays(np.asarray(kx, np.float64), np.asarray(kz, np.float64))
        k = np.hypot(kx, kz)
        theta = np.arctan2(kz, kx) - self.wind_direction
        pos = k > 0
        out = np.zeros_like(k)
        kp = k[pos]
        out[pos] = self.S_k_omni(kp) * self.D(theta[pos], self.dispersion(kp)) / kp
        return out

    def moment(self, n: int = 0, *, decades: float = 3.0, points: int = 8193) -> float:
        """Spectral moment ``m_n = int omega^n S domega`` (trapezoid in log omega over omega_p
        10^+-decades; the tails beyond hold < 1e-9 of m0 for these omega^-5 spectra)."""
        wp = self.omega_p
        u = np.linspace(-decades, decades, points) * math.log(10.0)
        w = wp * np.exp(u)
        return float(np.trapezoid(w ** n * self.S_omega(w) * w, u))

    @property
    def m0(self) -> float:
        """Variance of the elevation (m^2), ``int S domega``."""
        return self.moment(0)

    @property
    def Hs(self) -> float:
        """Significant wave height ``4 sqrt(m0)`` (m)."""
        return 4.0 * math.sqrt(self.m0)


__all__ = ["SPECTRA", "SPREADING", "DISPERSION", "SeaSpectrum", "frequency_spectrum", "peak_frequency",
           "spreading", "dispersion", "group_velocity", "wavenumber", "kitaigorodskii", "mode_amplitude",
           "u19_5", "cos2s_norm", "jonswap_alpha", "jonswap_peak", "phillips", "pierson_moskowitz",
           "jonswap", "tma", "spreading_mitsuyasu", "spreading_hasselmann", "spreading_donelan_banner",
           "spreading_cos2", "donelan_banner_beta", "mitsuyasu_shape", "hasselmann_shape", "swell_shape"]
