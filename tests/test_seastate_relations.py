"""Oceanographic relations against their published values (ocean_ref.seastate.relations)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad

from ocean_ref.errors import UsageError
from ocean_ref.seastate import relations as rel

G = rel.G


def test_pierson_moskowitz_derived_coefficients_round_to_stewarts():
    # Stewart 2008 eqs. 16.30-16.33 print the coefficients to 3 or 2 significant digits
    assert round(float(rel.pm_peak_omega(1.0)) / G, 3) == 0.877
    assert round(float(rel.pm_peak_speed(1.0)), 2) == 1.14
    assert round(float(rel.pm_m0(1.0)) * G * G, 5) == 2.74e-3
    assert round(float(rel.pm_hs(1.0)) * G, 2) == 0.21
    # with U10 and 1.026: 0.22 U10^2 / g (eq. 16.33)
    assert round(float(rel.hs_pm(1.0)) * G, 2) == 0.22


def test_pierson_moskowitz_example_and_spectrum():
    # U19.5 = 10 m/s -> Hs = 0.21 * 100 / g = 2.14 m; ours comes from alpha, beta (0.2092): within the
    # rounding of Stewart's two-digit coefficient (0.21 +- 0.005)
    hs = float(rel.pm_hs(10.0))
    assert 0.205 * 100 / G <= hs <= 0.215 * 100 / G
    assert hs == pytest.approx(2.133, abs=5e-4)
    # the spectrum integrates to m0 and peaks at omega_p
    m0, _ = quad(lambda w: float(rel.pm_spectrum(w, 10.0)), 0.0, np.inf, limit=200)
    assert m0 == pytest.approx(float(rel.pm_m0(10.0)), rel=1e-8)
    w = np.linspace(0.3, 3.0, 200001)
    assert w[np.argmax(rel.pm_spectrum(w, 10.0))] == pytest.approx(float(rel.pm_peak_omega(10.0)), abs=2e-5)


def test_log_law_wind_profile():
    # the profile returns U10 at 10 m and grows with height
    for u in (3.0, 8.0, 20.0):
        assert float(rel.wind_at_height(u, 10.0)) == pytest.approx(u, rel=1e-10)
        assert u < float(rel.u12p5(u)) < float(rel.wind_at_height(u, 19.5))
    # Smith (1980/1988): 1e3 C_D10 = 0.61 + 0.063 U10 = 1.11 at 8 m/s; Charnock + smooth flow agrees
    cd = (float(rel.friction_velocity(8.0)) / 8.0) ** 2
    assert 1.0e-3 < cd < 1.25e-3
    # with Stewart's C_D = 1.3e-3 the log law gives 1.060 at 19.5 m, not his 1.026
    assert rel.log_wind_ratio(19.5) == pytest.approx(1.060, abs=5e-4)
    assert float(rel.u19p5(10.0)) == pytest.approx(10.26)
    assert 1.01 < float(rel.u12p5(8.0)) / 8.0 < 1.03
    assert float(rel.friction_velocity(0.0)) == 0.0
    with pytest.raises(UsageError):
        rel.u19p5(-1.0)
    with pytest.raises(UsageError):
        rel.u19p5(5.0, "power")


def test_jonswap_growth_and_cap():
    u, F = 10.0, 1e5
    s = rel.jonswap_growth(u, F)
    chi = G * F / u ** 2
    assert s.hs == pytest.approx(1.6e-3 * u * u / G * math.sqrt(chi))
    assert not s.fully_developed
    # Hasselmann et al. 1973 write the peak as f_p = 3.5 (g/U) chi^-0.33: the same within 3 %
    assert s.omega_p == pytest.approx(2 * math.pi * 3.5 * G / u * chi ** -0.33, rel=0.03)
    # Hs grows as sqrt(F) until the fully developed sea caps it
    assert rel.jonswap_growth(u, F / 4).hs == pytest.approx(s.hs / 2)
    full = rel.jonswap_growth(u, 1e8)
    assert full.fully_developed and full.hs == pytest.approx(float(rel.hs_pm(u)))
    assert full.omega_p == pytest.approx(float(rel.pm_peak_omega(rel.u19p5(u))))
    with pytest.raises(UsageError):
        rel.jonswap_growth(u, 0.0)


def test_cox_munk_clean_surface():
    cm = rel.cox_munk(10.0)
    assert (cm.upwind, cm.crosswind, cm.total) == pytest.approx((0.0316, 0.0222, 0.0542))
    assert (cm.upwind_scatter, cm.crosswind_scatter, cm.total_scatter) == (0.004, 0.002, 0.004)
    # the two components and the separately fitted total agree within the scatter
    for u in np.linspace(*rel.COX_MUNK_FIT_RANGE, 8):
        c = rel.cox_munk(u)
        assert abs(c.upwind + c.crosswind - c.total) <= c.total_scatter
    assert rel.cox_munk_u10(8.0).wind_12p5 == pytest.approx(float(rel.u12p5(8.0)))


def test_monahan_whitecaps():
    assert float(rel.monahan_coverage(10.0)) == pytest.approx(0.0099, abs=5e-5)  # 0.99 % at 10 m/s
    assert rel.MONAHAN_FIT_RANGE[1] == 20.0


def test_dispersion():
    k = np.geomspace(1e-3, 10.0, 50)
    assert np.allclose(rel.omega_of_k(k), np.sqrt(G * k), rtol=0, atol=0)
    D = 4.0
    assert np.allclose(rel.omega_of_k(k[k * D > 20], D), np.sqrt(G * k[k * D > 20]), rtol=1e-12)
    small = k[k * D < 1e-2]
    assert np.allclose(rel.omega_of_k(small, D), small * math.sqrt(G * D), rtol=1e-4)  # shallow limit
    assert np.allclose(rel.k_of_omega(rel.omega_of_k(k, D), D), k, rtol=1e-12)
    assert np.allclose(rel.k_of_omega(rel.omega_of_k(k)), k, rtol=1e-14)
    h = 1e-6 * k
    num = (rel.omega_of_k(k + h, D) - rel.omega_of_k(k - h, D)) / (2 * h)
    assert np.allclose(rel.group_speed(k, D), num, rtol=1e-7)
    assert np.allclose(rel.group_speed(k), 0.5 * rel.phase_speed(k), rtol=1e-14)
