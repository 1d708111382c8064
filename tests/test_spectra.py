"""Spectra, spreading and dispersion of realtime/waves/spectra.py against published relations."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad

from realtime.waves import spectra as sp
from realtime.waves.base import G


def _m0(S, wp):
    """int_0^inf S domega by adaptive quadrature in log omega (independent of SeaSpectrum.moment)."""
    val, err = quad(lambda u: float(S(wp * math.exp(u))) * wp * math.exp(u), -12, 12, limit=400,
                    epsabs=0, epsrel=1e-11)
    return val


@pytest.mark.parametrize("U10", [5.0, 10.0, 20.0])
def test_pierson_moskowitz_height_and_peak(U10):
    """Hs = 4 sqrt(m0) = 2 sqrt(alpha / beta) U19.5^2 / g (~0.21 U19.5^2 / g), omega_p = 0.877 g / U19.5."""
    U = 1.026 * U10
    sea = sp.SeaSpectrum(spectrum="pierson_moskowitz", U10=U10)
    m0_exact = sp.ALPHA_PM * U ** 4 / (4 * sp.BETA_PM * G * G)  # int a g^2 w^-5 exp(-b (w0/w)^4) dw
    assert sea.m0 == pytest.approx(m0_exact, rel=1e-7)
    assert _m0(sea.S_omega, sea.omega_p) == pytest.approx(m0_exact, rel=1e-8)
    assert sea.Hs == pytest.approx(0.21 * U * U / G, rel=0.005)  # Stewart's rounded coefficient
    assert sea.omega_p == pytest.approx(0.877 * G / U, rel=1e-3)
    # the maximum of S(omega) is at omega_p
    w = np.linspace(0.5, 1.5, 20001) * sea.omega_p
    assert w[np.argmax(sea.S_omega(w))] == pytest.approx(sea.omega_p, rel=1e-4)
    if U10 == 10.0:  # Stewart's example: U19.5 = 10 m/s gives 2.14 m (with the 0.21 coefficient)
        pm = sp.SeaSpectrum(spectrum="pierson_moskowitz", U10=10.0 / 1.026)
        assert pm.Hs == pytest.approx(2.14, abs=0.02)


def test_pierson_moskowitz_equals_horvaths_form():
    """Horvath writes PM with omega_m = 0.87 g / U and beta = 0.74 / 0.87^4 = 1.291: the same curve."""
    U, w = 1.026 * 12.0, np.linspace(0.2, 4.0, 50)
    horvath = 8.1e-3 * G ** 2 * w ** -5 * np.exp(-(0.74 / 0.87 ** 4) * (0.87 * G / U / w) ** 4)
    np.testing.assert_allclose(sp.pierson_moskowitz(w, U10=12.0), horvath, rtol=1e-12)


def test_jonswap_alpha_peak_and_enhancement():
    U, F = 8.0, 100e3
    chi = G * F / U ** 2
    assert sp.jonswap_alpha(U10=U, fetch=F) == pytest.approx(0.076 * chi ** -0.22, rel=1e-12)
    wp = sp.jonswap_peak(U10=U, fetch=F)
    assert wp == pytest.approx(2 * math.pi * 3.5 * G / U * chi ** -0.33, rel=1e-12)
    # Horvath's 22 (g^2 / (U F))^(1/3) rounds 2 pi 3.5 and -0.33: they differ by chi^(1/300) (3.3 % here)
    assert wp / (22.0 * (G * G / (U * F)) ** (1 / 3)) == pytest.approx(chi ** (1 / 300) * 2 * math.pi * 3.5 / 22,
                                                                      rel=1e-12)
    S = lambda w, **kw: sp.frequency_spectrum(w, "jonswap", U10=U, fetch=F, **kw)
    # at the peak r = 1: S = gamma x the alpha-beta curve (gamma = 1: no enhancement)
    assert S(wp) / S(wp, gamma=1.0) == pytest.approx(3.3, rel=1e-12)
    assert float(S(wp, gamma=1.0)) == pytest.approx(sp.jonswap_alpha(U10=U, fetch=F) * G ** 2 * wp ** -5
                                                    * math.exp(-1.25), rel=1e-12)
    # the widths: one sigma away the exponent r = exp(-1/2), sigma 0.07 below and 0.09 above
    for side, sigma in ((-1, 0.07), (1, 0.09)):
        w = wp * (1 + side * sigma)
        assert S(w) / S(w, gamma=1.0) == pytest.approx(3.3 ** math.exp(-0.5), rel=1e-12)
    w = np.linspace(0.7, 1.5, 40001) * wp
    assert w[np.argmax(S(w))] == pytest.approx(wp, rel=2e-3)


def test_jonswap_long_fetch_is_near_pierson_moskowitz():
    """At the fetch where JONSWAP's peak reaches PM's (fully developed), the heights agree within the
    gamma enhancement's ~1.5x (JONSWAP with gamma = 1 and its alpha is then within 25 % of PM's)."""
    U = 10.0
    wp_pm = sp.peak_frequency("pierson_moskowitz", U10=U)
    # solve 2 pi 3.5 (g / U) chi^-0.33 = wp_pm for the fetch
    chi = (wp_pm / (2 * math.pi * 3.5 * G / U)) ** (1 / -0.33)
    F = chi * U * U / G
    assert sp.jonswap_peak(U10=U, fetch=F) == pytest.approx(wp_pm, rel=1e-12)
    j1 = sp.SeaSpectrum("jonswap", U10=U, fetch=F, gamma=1.0)
    pm = sp.SeaSpectrum("pierson_moskowitz", U10=U)
    assert 0.75 < j1.m0 / pm.m0 < 1.25


def test_tma_tends_to_jonswap_in_deep_water_and_phi_limits():
    w = np.linspace(0.3, 5.0, 200)
    deep = sp.tma(w, U10=8.0, fetch=1e5, depth=5000.0)
    np.testing.assert_allclose(deep, sp.jonswap(w, U10=8.0, fetch=1e5), rtol=1e-10)
    # Kitaigorodskii: Phi -> omega_h^2 / 2 (shallow), 1 (deep); Thompson & Vincent's piecewise form
    D = 10.0
    wh = np.linspace(0.01, 3.0, 300)
    phi = sp.kitaigorodskii(wh * math.sqrt(G / D), D)
    assert phi[0] == pytest.approx(wh[0] ** 2 / 2, rel=1e-3)
    assert phi[-1] == pytest.approx(1.0, abs=1e-3)
    tv = np.where(wh <= 1, 0.5 * wh ** 2, np.where(wh <= 2, 1 - 0.5 * (2 - wh) ** 2, 1.0))
    assert np.max(np.abs(phi - tv)) < 0.05
    # shallow water loses energy: Hs(TMA, 10 m) < Hs(JONSWAP)
    assert sp.SeaSpectrum("tma", U10=8.0, depth=D).m0 < 0.9 * sp.SeaSpectrum("jonswap", U10=8.0).m0
    with pytest.raises(ValueError, match="depth"):
        sp.SeaSpectrum("tma", U10=8.0, depth=0.0)


def test_phillips_is_tessendorfs_with_a_from_phillips_constant():
    """Psi(k) = A exp(-1/(kL)^2) / k^4 |k^.w^|^2 with A = alpha / (2 pi) (Tessendorf's eq. 40)."""
    U = 9.0
    sea = sp.SeaSpectrum("phillips", "cos2", U10=U, wind_direction=0.3)
    L = U * U / G
    kx, kz = np.meshgrid(np.linspace(-2, 2, 41), np.linspace(-1.5, 1.7, 37))
    k = np.hypot(kx, kz)
    kw = (kx * math.cos(0.3) + kz * math.sin(0.3)) / np.where(k > 0, k, 1)
    with np.errstate(divide="ignore", invalid="ignore"):
        tess = np.where(k > 0, sp.ALPHA_PM / (2 * math.pi) * np.exp(-1 / (k * L) ** 2) / k ** 4 * kw ** 2, 0)
    np.testing.assert_allclose(sea.S_k(kx, kz), tess, rtol=1e-10, atol=1e-300)


@pytest.mark.parametrize("method", list(sp.SPREADING))
@pytest.mark.parametrize("swell", [0.0, 0.5, 1.5])
def test_spreading_integrates_to_one(method, swell):
    for r in (0.3, 0.7, 0.97, 1.0, 1.3, 2.0, 5.0):
        val, _ = quad(lambda th: float(sp.spreading(th, r * 1.2, method, omega_p=1.2, U10=8.0, swell=swell)),
                      -math.pi, math.pi, points=[0.0], limit=400, epsrel=1e-10)
        assert val == pytest.approx(1.0, abs=1e-7), (method, swell, r)


def test_spreading_shapes_from_the_papers():
    wp, U = 1.1, 9.0
    # Mitsuyasu: s_p at the peak, r^5 below, r^-2.5 above
    sp_ = 11.5 * (wp * U / G) ** -2.5
    assert sp.mitsuyasu_shape(wp, omega_p=wp, U10=U) == pytest.approx(sp_)
    assert sp.mitsuyasu_shape(0.5 * wp, omega_p=wp, U10=U) == pytest.approx(sp_ * 0.5 ** 5)
    assert sp.mitsuyasu_shape(2 * wp, omega_p=wp, U10=U) == pytest.approx(sp_ * 2 ** -2.5)
    # Hasselmann: 6.97 r^4.06 below, 9.77 r^mu above (no Mitsuyasu exponents)
    assert sp.hasselmann_shape(0.5 * wp, omega_p=wp, U10=U) == pytest.approx(6.97 * 0.5 ** 4.06)
    mu = -2.33 - 1.45 * (U / (G / wp) - 1.17)
    assert sp.hasselmann_shape(2 * wp, omega_p=wp, U10=U) == pytest.approx(9.77 * 2 ** mu)
    # Q(s) against Gamma directly for small s, and the cos-2s peak value
    for s in (0.5, 1.0, 3.7, 10.0):
        q = 2 ** (2 * s - 1) / math.pi * math.gamma(s + 1) ** 2 / math.gamma(2 * s + 1)
        assert sp.cos2s_norm(s) == pytest.approx(q, rel=1e-12)
    # Donelan-Banner beta_s branches and the sech^2 normalisation beta / (2 tanh(beta pi))
    assert sp.donelan_banner_beta(0.5 * wp, omega_p=wp) == pytest.approx(2.61 * 0.5 ** 1.3)
    assert sp.donelan_banner_beta(1.2 * wp, omega_p=wp) == pytest.approx(2.28 * 1.2 ** -1.3)
    assert sp.donelan_banner_beta(3 * wp, omega_p=wp) == pytest.approx(10 ** (-0.4 + 0.8393 * math.exp(-0.567 * math.log(9))))
    b = 2.28
    assert sp.spreading(0.0, wp, "donelan_banner", omega_p=wp) == pytest.approx(b / (2 * math.tanh(b * math.pi)))
    # swell narrows the lobe (s_xi = 16 tanh(omega_p / omega) xi^2 adds to s) and keeps it peaked at the wind
    assert sp.swell_shape(wp, omega_p=wp, swell=1.0) == pytest.approx(16 * math.tanh(1.0))
    for m in ("mitsuyasu", "hasselmann", "donelan_banner"):
        d0 = sp.spreading(0.0, 0.8 * wp, m, omega_p=wp, U10=U)
        d1 = sp.spreading(0.0, 0.8 * wp, m, omega_p=wp, U10=U, swell=1.0)
        assert d1 > 1.5 * d0


def test_dispersion_and_its_inverse():
    k = np.geomspace(1e-4, 1e2, 200)
    for depth in (None, 0.5, 10.0, 1e3):
        w = sp.dispersion(k, depth)
        np.testing.assert_allclose(sp.wavenumber(w, depth), k, rtol=1e-11)
        # d omega / dk against a central difference
        h = 1e-6 * k
        fd = (sp.dispersion(k + h, depth) - sp.dispersion(k - h, depth)) / (2 * h)
        np.testing.assert_allclose(sp.group_velocity(k, depth), fd, rtol=1e-6)
    np.testing.assert_allclose(sp.dispersion(k, 1e4)[k > 1e-2], np.sqrt(G * k[k > 1e-2]), rtol=1e-12)
    # shallow water: c = sqrt(g D)
    assert sp.dispersion(1e-4, 2.0) / 1e-4 == pytest.approx(math.sqrt(G * 2.0), rel=1e-7)


@pytest.mark.parametrize("name", ["pierson_moskowitz", "jonswap", "tma", "phillips"])
def test_wavenumber_spectrum_conserves_m0(name):
    """int Psi(kx, kz) dkx dkz = int S(k) dk = int S(omega) domega (the two Jacobians)."""
    spread = "cos2" if name == "phillips" else "hasselmann"
    sea = sp.SeaSpectrum(name, spread, U10=10.0, fetch=200e3, depth=15.0 if name == "tma" else 0.0,
                         wind_direction=0.7)
    kp = float(sp.wavenumber(sea.omega_p, sea.depth or None))
    omni, _ = quad(lambda u: float(sea.S_k_omni(kp * math.exp(u))) * kp * math.exp(u), -10, 8, limit=400,
                   epsrel=1e-10)
    assert omni == pytest.approx(sea.m0, rel=1e-6)
    # polar grid in (log k, theta): int Psi k dk dtheta
    u = np.linspace(-6, 5, 3001)
    th = -math.pi + (np.arange(720) + 0.5) * (2 * math.pi / 720)
    K, T = np.meshgrid(kp * np.exp(u), th, indexing="ij")
    psi = sea.S_k(K * np.cos(T + 0.7), K * np.sin(T + 0.7))
    m0 = np.trapezoid((psi * K * K).sum(axis=1) * (2 * math.pi / 720), u)
    assert m0 == pytest.approx(sea.m0, rel=1e-4)


def test_dispatchers_refuse_unknown_names():
    with pytest.raises(ValueError, match="unknown spectrum 'bretschneider'; allowed: phillips"):
        sp.frequency_spectrum(1.0, "bretschneider", U10=5.0)
    with pytest.raises(ValueError, match="unknown spreading"):
        sp.spreading(0.0, 1.0, "cos4", omega_p=1.0, U10=5.0)
    with pytest.raises(ValueError, match="U10 > 0"):
        sp.SeaSpectrum(U10=0.0)


def test_from_waves_reads_the_scene_keys():
    from realtime.scene import scene_from_dict

    sc = scene_from_dict({"waves": {"spectrum": "tma", "depth": 12.0, "fetch": 50.0, "wind_speed": 11.0,
                                    "wind_direction": 90.0, "gamma": 2.0, "swell": 0.4,
                                    "spreading": "donelan_banner"}})
    sea = sp.SeaSpectrum.from_waves(sc.waves)
    assert (sea.spectrum, sea.spreading, sea.depth, sea.fetch, sea.U10, sea.gamma, sea.swell) == \
        ("tma", "donelan_banner", 12.0, 50e3, 11.0, 2.0, 0.4)
    assert sea.wind_direction == pytest.approx(math.pi / 2)
