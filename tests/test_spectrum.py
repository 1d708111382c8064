"""The spectral FFT ocean (realtime/waves/spectrum.py): amplitudes, conventions, bands, interpolation."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from realtime.errors import SceneError
from realtime.scene import Waves, scene_from_dict
from realtime.waves import G, make_strategy
from realtime.waves.gerstner import Gerstner
from realtime.waves.spectrum import BAND_FRACTION, SpectralOcean


def ocean(dtype=np.float64, **kw) -> SpectralOcean:
    return make_strategy("spectrum", Waves(strategy="spectrum", **kw), dtype=dtype)


def direct(s: SpectralOcean, x, z, t):
    """eta, Dx, Dz by the direct sum over the kept modes, sum_k h(k, t) e^{i k.x} (no FFT)."""
    eta = dx = dz = 0.0
    lam = s.choppiness
    for c in s.cascades:
        h = c.h(t).astype(np.complex128)
        k = np.hypot(c.kx_sel, c.kz_sel)
        e = np.exp(1j * (np.outer(x, c.kx_sel) + np.outer(z, c.kz_sel))) * h
        eta = eta + e.sum(1)
        dx = dx + (e * (1j * lam * c.kx_sel / k)).sum(1)
        dz = dz + (e * (1j * lam * c.kz_sel / k)).sum(1)
    return eta, dx, dz


def test_fft_fields_equal_the_direct_sum_and_are_real():
    s = ocean(fft_size=32, tile_sizes=(200.0, 40.0, 8.0), wind_speed=9.0)
    t = 3.7
    f = s.fields(t)
    for ci, c in enumerate(s.cascades):
        n, L = s.n, c.tile
        j, i = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
        x, z = (i * L / n).ravel(), (j * L / n).ravel()
        h = c.h(t)
        e = np.exp(1j * (np.outer(x, c.kx_sel) + np.outer(z, c.kz_sel))) * h
        eta = e.sum(1)
        assert np.abs(eta.imag).max() < 1e-12 * max(np.abs(eta).max(), 1e-300)  # h(-k) = conj(h(k))
        np.testing.assert_allclose(f[ci, 0].ravel(), eta.real, atol=1e-12)
        k = np.hypot(c.kx_sel, c.kz_sel)
        for row, fac in ((3, 1j * c.kx_sel), (4, 1j * c.kz_sel), (5, -c.kx_sel ** 2 / k),
                         (6, -c.kz_sel ** 2 / k), (7, -c.kx_sel * c.kz_sel / k)):
            np.testing.assert_allclose(f[ci, row].ravel(), (e * fac).sum(1).real, atol=1e-12)


def test_variance_is_the_discretised_m0():
    """Parseval per realisation, and E[eta^2] = sum Psi dk^2 over seeds (within 3 standard errors)."""
    kw = dict(fft_size=64, tile_sizes=(300.0, 50.0, 8.0), wind_speed=8.0)
    s = ocean(**kw)
    t = 11.0
    f = s.fields(t)
    parseval = sum(float(np.sum(np.abs(c.h(t)) ** 2)) for c in s.cascades)
    assert float(sum((f[i, 0] ** 2).mean() for i in range(3))) == pytest.approx(parseval, rel=1e-12)
    var = []
    for seed in range(24):
        si = ocean(seed=seed, **kw)
        var.append(sum(float((si.fields(t)[i, 0] ** 2).mean()) for i in range(3)))
    var = np.array(var)
    se = var.std(ddof=1) / math.sqrt(len(var))
    assert abs(var.mean() - s.m0_discrete) < 3 * se
    assert se < 0.1 * s.m0_discrete  # the check has teeth
    # the default cascades (256^2 on 400, 64, 10 m) carry the continuous m0 to the Riemann sum's error
    assert ocean().resolved_fraction == pytest.approx(1.0, abs=0.01)


def test_one_mode_is_the_gerstner_wave():
    """A single kept mode pair with lambda = 1 gives the Gerstner strategy's wave at the grid nodes:
    the sign conventions (travel along +k, particles gathering under crests) and omega(k)."""
    s = ocean(fft_size=32, cascades=1, tile_sizes=(100.0, 10.0, 1.0), choppiness=1.0)
    c = s.cascades[0]
    j = int(np.argmax(np.abs(c.A_sel)))
    A = np.zeros_like(c.A_sel)
    B = np.zeros_like(c.B_sel)
    a, phi = 0.7, 0.4
    # eta = a cos(k.x - omega t + phi): h0(k) = a/2 e^{i phi} at +k (and its partner at -k via B)
    A[j] = 0.5 * a * np.exp(1j * phi)
    minus = np.flatnonzero((c.kx_sel == -c.kx_sel[j]) & (c.kz_sel == -c.kz_sel[j]))[0]
    B[minus] = np.conj(A[j])
    c.A_sel, c.B_sel = A, B
    s._fields = (None, None)
    k = math.hypot(c.kx_sel[j], c.kz_sel[j])
    w = Waves(strategy="gerstner", wave_count=1, steepness=1.0)
    g = Gerstner(w, dtype=np.float64)
    g.advance(0.0, 0.0)
    from realtime.waves.base import WaveSet

    ws = WaveSet(k=np.array([k]), amplitude=np.array([a]), phase=np.array([phi]),
                 omega=np.array([math.sqrt(G * k)]), direction=np.array([[c.kx_sel[j] / k, c.kz_sel[j] / k]]),
                 speed=np.array([math.sqrt(G / k)]))
    g.wave_set = lambda: ws
    x0, z0 = (v.ravel() for v in np.meshgrid(np.arange(32) * 100 / 32, np.arange(32) * 100 / 32))
    for t in (0.0, 2.3):
        a_s, b_g = s.surface(x0, z0, t), g.surface(x0, z0, t)
        for field in ("positions", "normals", "tangents", "binormals", "jacobian"):
            np.testing.assert_allclose(getattr(a_s, field), getattr(b_g, field), atol=1e-12, err_msg=field)


def test_bands_do_not_overlap_and_interpolation_error_is_bounded():
    s = ocean()
    bands = s.bands
    for (lo0, hi0), (lo1, hi1) in zip(bands, bands[1:]):
        assert hi0 == lo1 and lo0 < hi0 < hi1
    for c, (lo, hi) in zip(s.cascades, bands, strict=True):
        k = np.hypot(c.kx_sel, c.kz_sel)
        assert k.min() >= lo and k.max() < hi
        assert hi == pytest.approx(BAND_FRACTION * math.pi * s.n / c.tile)
    # between nodes a kept mode loses at most 1 - cos(k dx / 2) per axis: the worst mode of the band
    # edge at a cell centre, against the direct sum
    s1 = ocean(fft_size=32, cascades=1, tile_sizes=(64.0, 1.0, 0.5))
    c = s1.cascades[0]
    dx = c.tile / s1.n
    x0 = (np.arange(40) + 0.5) * dx + 0.37 * dx * np.sin(np.arange(40))
    z0 = (np.arange(40) * 7 % 32 + 0.5) * dx
    eta = s1.surface(x0, z0, 1.0).positions[:, 1]
    # reference: the direct sum at the rest points (lambda = 1 moves points but y(x0) is eta(x0))
    ref, _, _ = direct(s1, x0, z0, 1.0)
    # per axis the linear interpolant of e^{i k x} is off by at most 1 - cos(k dx / 2) (at the cell
    # centre); bilinear is the product of two such interpolants, |Ix Iz - Tx Tz| <= E_x + E_z
    kmax = np.abs(np.concatenate([c.kx_sel, c.kz_sel])).max()
    bound = 2 * (1 - math.cos(kmax * dx / 2))
    amp = float(np.sum(np.abs(c.h(1.0))))
    assert np.abs(eta - ref.real).max() <= bound * amp
    assert kmax * dx <= math.pi / 4 and bound <= 2 * (1 - math.cos(math.pi / 8))  # 7.6 % per axis


def test_seeded_deterministic_tileable():
    s, s2 = ocean(), ocean()
    rng = np.random.default_rng(3)
    x0, z0 = rng.uniform(-500, 500, (2, 300))
    a, b = s.surface(x0, z0, 5.0), s2.surface(x0, z0, 5.0)
    np.testing.assert_array_equal(a.positions, b.positions)
    other = ocean(seed=2).surface(x0, z0, 5.0)
    assert np.abs(other.positions[:, 1] - a.positions[:, 1]).max() > 0.1
    period = 3200.0  # a common multiple of the tiles 400, 64, 10 m
    c = s.surface(x0 + period, z0 - 2 * period, 5.0)
    np.testing.assert_allclose(c.positions[:, 1], a.positions[:, 1], atol=1e-9)
    np.testing.assert_allclose(c.positions[:, 0] - period, a.positions[:, 0], atol=1e-9)


def test_jacobian_normals_and_velocity_against_finite_differences():
    s = ocean(fft_size=64, tile_sizes=(200.0, 25.0, 5.0), wind_speed=12.0, choppiness=1.3)
    t, h = 4.0, 1e-4
    # at grid nodes of all cascades (x multiple of every dx): the interpolant equals the fields, and
    # the fields' derivatives are the direct sum's
    x0 = np.array([0.0, 25.0, 50.0, 125.0])
    z0 = np.array([0.0, 75.0, 12.5, 187.5])
    surf = s.surface(x0, z0, t)

    def disp(x, z):
        eta, dx, dz = direct(s, x, z, t)
        return np.stack([x + dx.real, eta.real, z + dz.real], -1)

    B = (disp(x0 + h, z0) - disp(x0 - h, z0)) / (2 * h)
    T = (disp(x0, z0 + h) - disp(x0, z0 - h)) / (2 * h)
    np.testing.assert_allclose(surf.binormals, B, atol=1e-6)
    np.testing.assert_allclose(surf.tangents, T, atol=1e-6)
    np.testing.assert_allclose(surf.jacobian, B[:, 0] * T[:, 2] - T[:, 0] * B[:, 2], atol=1e-6)
    n = np.cross(T, B)
    np.testing.assert_allclose(surf.normals, n / np.linalg.norm(n, axis=1)[:, None], atol=1e-6)
    # velocity at fixed rest points (anywhere) against a central difference in t
    x1, z1 = np.random.default_rng(0).uniform(-300, 300, (2, 50))
    v = s.velocity(x1, z1, t)
    fd = (s.surface(x1, z1, t + 1e-4).positions - s.surface(x1, z1, t - 1e-4).positions) / 2e-4
    np.testing.assert_allclose(v, fd, atol=1e-6 * max(1.0, np.abs(fd).max()))
    assert np.abs(v).max() > 0.1


def test_bounds_hold_and_folding_appears_in_a_storm():
    s = ocean(dtype=np.float32, wind_speed=20.0, fetch=500.0, tile_sizes=(1600.0, 256.0, 40.0), choppiness=2.0)
    s.advance(7.0, 1 / 60)
    x0, z0 = np.random.default_rng(1).uniform(-2000, 2000, (2, 20000))
    surf = s.surface(x0, z0, 7.0)
    assert np.abs(surf.positions[:, 1]).max() <= s.max_amp
    assert np.abs(surf.positions[:, 0] - x0).max() <= s.horizontal_offset * (1 + 1e-6)
    assert np.abs(surf.positions[:, 2] - z0).max() <= s.horizontal_offset * (1 + 1e-6)
    assert (surf.jacobian < 0.4).mean() > 1e-3  # folding foam has something to show (measured 1.2 %)
    assert np.isfinite(surf.normals).all() and (surf.normals[:, 1] > 0).all()


def test_finite_depth_dispersion():
    s = ocean(depth=5.0)
    c = s.cascades[0]
    k = np.hypot(c.kx_sel, c.kz_sel)
    np.testing.assert_allclose(c.omega_sel, np.sqrt(G * k * np.tanh(5.0 * k)), rtol=1e-12)
    deep = ocean().cascades[0]
    assert (c.omega_sel < deep.omega_sel).all()


@pytest.mark.parametrize("waves, key", [({"fft_size": 100}, "waves.fft_size"),
                                         ({"tile_sizes": [100.0, 200.0, 5.0]}, "waves.tile_sizes"),
                                         ({"spectrum": "tma"}, "waves.depth")])
def test_scene_rejects_inconsistent_keys(waves, key):
    with pytest.raises(SceneError, match=key.replace(".", r"\.")):
        scene_from_dict({"waves": {"strategy": "spectrum", **waves}})
    # two cascades only compare the first two tiles
    scene_from_dict({"waves": {"cascades": 2, "tile_sizes": [100.0, 50.0, 80.0]}})


def test_no_wind_is_a_scene_error():
    with pytest.raises(SceneError, match="waves.wind_speed"):
        ocean(wind_speed=0.0)


def test_frame_of_a_spectrum_scene():
    from realtime.ocean import build_frame

    sc = scene_from_dict({"waves": {"strategy": "spectrum", "fft_size": 64}, "mesh": {"resolution": 48},
                          "shading": {"foam": "folding"}},
                        base_dir=Path(__file__).resolve().parents[1] / "scenes")
    fr = build_frame(sc, t=2.0, size=(64, 36))
    assert fr.strategy == "spectrum" and fr.visible
    assert np.abs(fr.positions[:, 1]).max() <= fr.max_amp
    assert np.isfinite(fr.jacobian).all() and fr.jacobian.min() < 1.0 < fr.jacobian.max()
