"""Statistics of simulated surfaces (ocean_ref.seastate.stats) against known answers."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from ocean_ref.seastate import relations as rel
from ocean_ref.seastate.stats import (
    SamplingPlan,
    batch_means,
    bumped_normals,
    eulerian,
    frequency_density,
    measure,
    wavenumber_density,
)
from realtime.scene import load_scene
from realtime.waves import Gerstner, Surface, WaveSet, WaveStrategy
from realtime.waves.base import G

ROOT = Path(__file__).resolve().parents[1]
SCENES = ROOT / "scenes"


def single_wave_scene(strategy: str, wavelength: float = 16.0, amplitude: float = 0.5, heading: float = 0.0):
    """One wave along ``heading``, no spread, no life-cycle redraw in the record."""
    return load_scene(SCENES / "sines.toml", [
        f'waves.strategy="{strategy}"', "waves.wave_count=1", f"waves.wavelength={wavelength}",
        "waves.wavelength_spread=0", "waves.direction_spread=0", f"waves.wind_direction={heading}",
        f"waves.amplitude={amplitude}", "waves.lifetime=1e6", "waves.steepness=0.95"])


# ----------------------------------------------------------------------------------------------------
# spectral normalisation on synthetic fields
def test_wavenumber_spectrum_integrates_to_the_variance_of_known_sinusoids():
    n, d = 128, 0.75
    c = np.arange(n) * d
    X, Z = np.meshgrid(c, c)
    waves = [(0.4, 2 * math.pi * 10 / (n * d), 0.0), (0.25, 0.61, 0.9), (0.1, 1.37, -2.1)]  # (a, k, heading)
    eta = sum(a * np.cos(k * (math.cos(h) * X + math.sin(h) * Z) + 0.3) for a, k, h in waves)
    F, S, dk = wavenumber_density(eta, d)
    assert float(np.sum(S) * dk * dk) == pytest.approx(sum(a * a / 2 for a, _, _ in waves), rel=0.01)
    # the strongest bins sit at +-k of the first wave (on a bin)
    i, j = np.unravel_index(np.argmax(S), S.shape)
    k = 2 * math.pi * np.fft.fftfreq(n, d)
    assert math.hypot(k[j], k[i]) == pytest.approx(waves[0][1], abs=1e-12)


def test_frequency_spectrum_integrates_to_the_variance():
    dt, n = 0.25, 512
    t = np.arange(n) * dt
    series = np.stack([0.7 * np.cos(1.3 * t + p) + 0.2 * np.cos(3.1 * t) for p in (0.0, 1.0, 2.0)], -1)
    w, S = frequency_density(series, dt)
    assert float(np.sum(S) * w[1]) == pytest.approx(0.7 ** 2 / 2 + 0.2 ** 2 / 2, rel=0.01)
    assert abs(w[np.argmax(S)] - 1.3) <= w[1] / 2


def test_batch_means_interval_covers_the_mean_of_a_correlated_series():
    rng = np.random.default_rng(3)
    hits = 0
    for _ in range(200):
        x = np.empty(256)
        x[0] = rng.normal()
        for i in range(1, 256):  # AR(1), rho 0.8: independent-sample intervals would be far too narrow
            x[i] = 0.8 * x[i - 1] + rng.normal() * 0.6
        e = batch_means(x, 8)
        hits += e.lo <= 0.0 <= e.hi
    assert 0.88 <= hits / 200 <= 0.995


# ----------------------------------------------------------------------------------------------------
# single waves: exact answers
PLAN1 = SamplingPlan(frames=16, interval=0.25, grid=64, extent=128.0, points=256, batches=4)


@pytest.mark.parametrize("strategy", ["sines", "gerstner"])
def test_single_wave_height_and_dispersion(strategy):
    a, lam = 0.5, 16.0  # 8 wavelengths over the 128 m square: on an FFT bin
    sc = single_wave_scene(strategy, lam, a)
    st = measure(sc, plan=PLAN1)
    k = 2 * math.pi / lam
    if strategy == "sines":
        m0, level = a * a / 2, 0.0
    else:  # the trochoid seen above fixed points: mean -k a^2 / 2, variance a^2/2 - k^2 a^4 / 4
        m0, level = a * a / 2 - k * k * a ** 4 / 4, -k * a * a / 2
    assert st.m0.value == pytest.approx(m0, rel=1e-6)
    assert st.mean_level.value == pytest.approx(level, abs=1e-7)
    assert st.hs.value == pytest.approx(4 * math.sqrt(m0), rel=1e-6)
    p = st.phase_speed[0]
    assert p["k"] == pytest.approx(k, rel=1e-6)  # symmetric Hann: the 3x3 centroid is off by ~1e-7
    assert abs(p["relative_error"]) < 1e-3  # the dispersion check of issue 12
    assert p["phase_speed"] == pytest.approx(math.sqrt(G / k), rel=1e-3)
    assert abs(p["direction_deg"]) < 1e-9  # travels with the wind (heading 0)
    # slopes: a sine has upwind slope variance (a k)^2 / 2 and none crosswind
    if strategy == "sines":
        assert st.slopes["upwind"].value == pytest.approx((a * k) ** 2 / 2, rel=1e-6)
        assert st.slopes["crosswind"].value == pytest.approx(0.0, abs=1e-20)
    # the frequency spectrum peaks at omega = sqrt(g k)
    assert abs(st.peak_omega - math.sqrt(G * k)) <= st.peak_omega_halfwidth + 1e-12


def test_thesis_time_term_breaks_dispersion_and_the_check_says_so():
    sc = single_wave_scene("sines").with_values(waves__dispersion="thesis")
    st = measure(sc, plan=PLAN1)
    # all waves at g/pi rad/s: a 16 m wave then runs at (g/pi)/k instead of sqrt(g/k)
    k = 2 * math.pi / 16.0
    assert st.phase_speed[0]["phase_speed"] == pytest.approx(G / math.pi / k, rel=1e-4)
    assert st.phase_speed[0]["relative_error"] == pytest.approx(G / math.pi / math.sqrt(G * k) - 1, rel=1e-4)


class FixedGerstner(Gerstner):
    """Gerstner waves with a given wave set (no life cycle)."""

    def __init__(self, waves, ws: WaveSet):
        super().__init__(waves, dtype=np.float64)
        self._ws = ws

    def wave_set(self) -> WaveSet:
        return self._ws

    @property
    def horizontal_offset(self) -> float:
        return float(np.sum(self._ws.amplitude))


def _lattice_waves(L: float, modes, amps, phases) -> WaveSet:
    kv = np.array([[2 * math.pi * i / L, 2 * math.pi * j / L] for i, j in modes])
    k = np.linalg.norm(kv, axis=1)
    om = np.sqrt(G * k)
    return WaveSet(k=k, amplitude=np.asarray(amps, float), phase=np.asarray(phases, float), omega=om,
                   direction=kv / k[:, None], speed=om / k)


def test_eulerian_grid_mean_equals_the_jacobian_weighted_lagrangian_mean():
    L, n = 64.0, 128
    sc = load_scene(SCENES / "gerstner.toml")
    ws = _lattice_waves(L, [(4, 1), (-2, 5), (7, -3)], [0.6, 0.3, 0.15], [0.1, 2.0, 4.0])
    s = FixedGerstner(sc.waves, ws)
    c = (np.arange(n) + 0.5) * L / n
    X, Z = np.meshgrid(c, c)
    e = eulerian(s, X, Z, 1.7)
    P = s.surface(e.x0, e.z0, 1.7).positions
    assert np.max(np.abs(P[:, 0] - X.ravel())) < 1e-9 and np.max(np.abs(P[:, 2] - Z.ravel())) < 1e-9
    lag = s.surface(X.ravel(), Z.ravel(), 1.7)  # the rest grid: a Lagrangian sample
    J = lag.jacobian
    N = lag.normals
    assert float(np.mean(J)) == pytest.approx(1.0, abs=1e-12)  # area is conserved over the period
    for f_eul, f_lag in ((e.eta, lag.positions[:, 1]), (e.eta ** 2, lag.positions[:, 1] ** 2),
                         (e.sx ** 2, (N[:, 0] / N[:, 1]) ** 2), ((e.jacobian < 0.5) * 1.0, (J < 0.5) * 1.0)):
        assert float(np.mean(f_eul)) == pytest.approx(float(np.sum(f_lag * J) / np.sum(J)), abs=2e-4)


# ----------------------------------------------------------------------------------------------------
# a linear random sea with the Pierson-Moskowitz spectrum: Hs against 4 sqrt(m0) of its spectrum
class LinearSea(WaveStrategy):
    """Gaussian random sea on the lattice of an L-periodic square: PM spectrum, cos^2 spreading over the
    half plane downwind, deep-water dispersion (a test fixture, not a shipped strategy)."""

    name = "linear_sea"
    label = "linear random sea"

    def __init__(self, L: float, modes: int, u19_5: float, seed: int):
        i = np.arange(-modes, modes + 1)
        I, J = np.meshgrid(i, i)
        kx, kz = 2 * math.pi * I.ravel() / L, 2 * math.pi * J.ravel() / L
        keep = kx > 0
        self.kx, self.kz = kx[keep], kz[keep]
        k = np.hypot(self.kx, self.kz)
        theta = np.arctan2(self.kz, self.kx)
        dk = 2 * math.pi / L
        w = np.sqrt(G * k)
        Sk = rel.pm_spectrum(w, u19_5) * G / (2 * w)  # S(k) = S(omega) domega/dk
        D = 2 / math.pi * np.cos(theta) ** 2
        self.energy = Sk * D / k * dk * dk  # variance per mode: S(k, theta) / k dk^2
        rng = np.random.default_rng(seed)
        # complex Gaussian amplitudes: E |a|^2 / 2 = energy
        self.a = np.sqrt(self.energy) * (rng.normal(size=k.size) + 1j * rng.normal(size=k.size))
        self.omega = w
        self.band = (k.min(), k.max())

    def advance(self, t, dt):
        pass

    @property
    def max_amp(self):
        return float(np.sum(np.abs(self.a)))

    @property
    def m0_input(self):
        return float(np.sum(self.energy))

    def surface(self, x0, z0, t):
        x0, z0 = np.ravel(x0), np.ravel(z0)
        ph = np.exp(1j * (np.outer(x0, self.kx) + np.outer(z0, self.kz) - self.omega * t))
        c = ph * self.a
        eta = c.real.sum(1)
        hx, hz = -(c.imag * self.kx).sum(1), -(c.imag * self.kz).sum(1)
        one = np.ones_like(eta)
        inv = 1 / np.sqrt(hx * hx + hz * hz + 1)
        return Surface(positions=np.stack([x0, eta, z0], -1),
                       normals=np.stack([-hx * inv, inv, -hz * inv], -1),
                       tangents=np.stack([0 * one, hz, one], -1), binormals=np.stack([one, hx, 0 * one], -1),
                       jacobian=one)


def test_hs_of_a_pierson_moskowitz_sea_equals_4_sqrt_m0_within_the_sampling_error():
    L, u195 = 256.0, 8.0
    sea = LinearSea(L, 24, u195, seed=0)
    sc = load_scene(SCENES / "sines.toml", ["waves.wind_direction=0", "waves.wind_speed=7.8"])
    plan = SamplingPlan(frames=32, interval=0.5, grid=64, extent=L, points=64, batches=8)
    st = measure(sc, plan=plan, strategy=sea)
    hs_in = 4 * math.sqrt(sea.m0_input)
    assert st.hs_ensemble.lo <= hs_in <= st.hs_ensemble.hi
    # the realised amplitudes: a periodic field's grid variance is exactly sum |a|^2 / 2 at every frame
    realised = float(np.sum(np.abs(sea.a) ** 2) / 2)
    assert st.m0.value == pytest.approx(realised, rel=1e-9)
    # the windowed spectrum integrates to the variance within its interval
    assert st.spectrum_m0.lo - 0.02 * realised <= realised <= st.spectrum_m0.hi + 0.02 * realised
    # recovered omnidirectional spectrum against the input over the resolved band (k_p/2 .. 3 k_p), ring
    # by ring within a factor 2 of the realised ring energy and the band integral within 20 %: the 2D
    # Hann window moves 5/9 of each mode's energy into the 8 neighbouring bins, which on the steep
    # low-k flank (k_p is only 4.8 bins here) shifts energy by a ring (measured: -15 %)
    k = np.asarray(st.omni["k"])
    dk = st.omni["dk"]
    kp = float(rel.pm_peak_omega(u195)) ** 2 / G
    kk = np.hypot(sea.kx, sea.kz)
    ring_real = np.array([np.sum(np.abs(sea.a[np.abs(kk - kr) < dk / 2]) ** 2) / 2 / dk for kr in k])
    band = (k >= kp / 2) & (k <= 3 * kp)
    assert np.sum(st.omni["S"][band]) == pytest.approx(np.sum(ring_real[band]), rel=0.20)
    ratio = st.omni["S"][band] / ring_real[band]
    assert np.all((ratio > 0.5) & (ratio < 2.0)), ratio
    # the spectrum's peak period against PM's omega_p (the lattice resolves omega to half a bin)
    assert st.phase_speed and abs(st.phase_speed[0]["relative_error"]) < 0.05


# ----------------------------------------------------------------------------------------------------
# the shipped scenes: invariants
PLAN = SamplingPlan(frames=16, interval=1.0, grid=64, extent=128.0, points=512, batches=4)


def test_capped_gerstner_never_folds_and_coverage_grows_with_the_threshold():
    sc = load_scene(SCENES / "storm.toml")
    st = measure(sc, plan=PLAN, spectra=False)
    q = float(sc.waves.steepness)
    assert st.jacobian_min >= 1 - q - 1e-9  # J >= 1 - Q: the steepness cap (realtime.waves.gerstner)
    assert st.whitecap[0.0].value == 0.0
    th = sorted(st.whitecap)
    v = [st.whitecap[t].value for t in th]
    assert all(b >= a for a, b in zip(v, v[1:], strict=False))
    assert 0.0 < v[-1] < 1.0
    assert st.references["monahan_coverage"] == pytest.approx(float(rel.monahan_coverage(20.0)))


def test_normal_map_slopes_as_the_shader_bumps():
    sc = load_scene(SCENES / "gerstner_perlin.toml")
    st = measure(sc, plan=PLAN, spectra=False)
    b = st.slopes_bumped
    assert b is not None
    # the map adds slope variance; paired on the same points, surface + added = bumped
    assert b["total_added_by_map"].lo > 0
    flat0 = measure(sc.with_values(shading__bumpyness=0.0), plan=PLAN, spectra=False).slopes_bumped
    for k in ("upwind", "crosswind", "total"):
        assert flat0[f"{k}_added_by_map"].value == pytest.approx(0.0, abs=1e-15)
    # bumped_normals with a flat map (n = (0, 0, 1)) returns the surface normal
    s = __import__("realtime.waves", fromlist=["make_strategy"]).make_strategy("gerstner_perlin", sc.waves)
    s.advance(0.0, 0.0)
    e = eulerian(s, np.linspace(-5, 5, 50), np.linspace(3, -2, 50), 0.5)
    flat_map = np.zeros((8, 8, 3), np.float32)
    flat_map[..., :2] = 0.5
    flat_map[..., 2] = 1.0
    Nb = bumped_normals(e, flat_map, 24.0, 0.7)
    assert np.allclose(Nb, e.normals / np.linalg.norm(e.normals, axis=1, keepdims=True), atol=1e-6)


def test_references_of_a_scene_wind():
    sc = load_scene(SCENES / "gerstner_perlin.toml")
    st = measure(sc, plan=PLAN, spectra=False)
    r = st.references
    assert r["pm_hs"] == pytest.approx(float(rel.hs_pm(8.0)))
    assert r["cox_munk"]["total"][0] == pytest.approx(rel.cox_munk(float(rel.u12p5(8.0))).total)
    assert r["monahan_coverage"] == pytest.approx(3.84e-6 * 8.0 ** 3.41)
