"""Statistics of a simulated sea surface, for any wave strategy, over N frames.

What is sampled (:class:`SamplingPlan`): a square of ``extent`` metres centred on the origin, a
regular ``grid x grid`` lattice of *horizontal* (Eulerian) points ``x`` in it, at ``frames`` times
``t_f = start + f * interval``. The strategy is ``realtime.waves.make_strategy(name, scene.waves,
dtype=float64)`` (GerstnerPerlin's shader twin stays float32), its wave life cycle run from 0 in
steps of the scene's ``time.dt`` (a function of t: the same waves :func:`realtime.ocean.build_frame`
gives at each t).

**eta on a regular grid.** Height fields (flat, perlin, sines) give ``eta(x) = y(x)`` directly.
Gerstner surfaces move the rest point ``x0`` to ``x0 + D(x0)``; the surface height *at the grid
point* ``x`` is ``y(x0)`` of the rest point that lands there. :func:`eulerian` finds that ``x0`` by
Newton's method on ``x0 + D(x0) = x`` with the analytic Jacobian matrix ``[[B.x, T.x], [B.z, T.z]]``
of the strategy's Surface (converged to 1e-9 m in float64, to a few float32 ulps of the coordinate for
the float32 shader twin; it is one-to-one because the steepness cap keeps ``J >= 1 - Q > 0``, see
``realtime.waves.gerstner``). So every statistic below is a plain mean over a regular horizontal
grid, i.e. over sea-surface *area*, with no Jacobian weighting (the Lagrangian mean weighted by
``J`` is the same number; a test checks it). Slopes are those of the exact surface normal at that
point, ``(d eta/dx, d eta/dz) = -(N.x, N.z) / N.y``.

**Intervals.** Frames are correlated in time. Each per-frame value (a spatial mean) forms a time
series; it is cut into ``batches`` contiguous batches and the batch means give a Student-t interval
(95 %) of the record's mean, their variance inflated by ``(1 + r1) / (1 - r1)`` when the lag-1
correlation ``r1`` of the batch means is positive (an AR(1) correction). Derived numbers (Hs = 4
sqrt(m0), the unresolved remainder) carry the interval of what they are derived from. That interval
is the *record's* sampling error. Against an input spectrum the realisation matters too: a Gaussian
sea with the measured spectrum on this domain has a spatial variance whose spread is
``var(m0) = 2 sum_k P_k^2`` (``P_k = S_k dk^2`` the variance of bin k; each pair (k, -k) carries an
exponentially distributed energy), which frames of a sea with fixed random amplitudes share, so it is
not divided by the number of frames; ``hs_ensemble`` combines both in quadrature (the windowed bins
are not quite independent: an approximation to within the window's bandwidth).

**Spectra.** Frequency spectrum: ``eta(t)`` at every ``stride``-th grid point, mean removed, a Hann
window over the record, one-sided density in omega normalised so that ``sum S domega`` equals the
window-weighted variance; averaged over the points; the peak ``omega_p`` is the largest bin
(interval: +- half a bin). Wavenumber spectrum: per frame a 2D Hann window ``w`` (outer product of
``numpy.hanning``), ``F = fft2(w (eta - mean))``, density ``S(k) = |F|^2 / (n^2 sum w^2 dk^2)`` with
``dk = 2 pi / extent``, so ``sum S dk^2 = sum w^2 eta^2 / sum w^2`` (the window-weighted variance;
tested on sinusoids of known amplitude). The omnidirectional ``S(|k|)`` bins ``|k|`` in rings of width
``dk``; the directional distribution assigns the energy of each pair (k, -k) to the direction in which
its phase travels, from the lag-1 cross-spectrum between frames ``C(k) = sum F_{f+1}(k) F_f(k)^*``
(a wave ``cos(k.x - omega t)`` turns the phase of bin k by ``-omega dt``), which resolves the
180-degree ambiguity of a single snapshot. The same ``C(k)`` gives the measured frequency
``omega(k) = -arg C(k) / dt`` of the dominant bins, hence their phase speed ``c = omega / |k|``
against the dispersion relation (``|k|`` the length of the energy-weighted mean wavevector of the 3x3
bins around the peak).

**Normal map** (GerstnerPerlin): at ``points`` uniformly random horizontal points per frame (seeded;
a regular grid would sample the 24 m map tile only on a sub-lattice), ``n = normalize(map * 2 - 1)``
sampled bilinearly with repeat at ``uv = x0 / normal_map_tile`` and the shader's bump
``N' = normalize(bumpyness (T n.x + B n.y) + N n.z)`` (``realtime/shaders/water_gp_fs.glsl``); the
surface alone at the same points gives a paired estimate of what the map adds.

**Whitecaps**: the fraction of the grid (of area) where the Jacobian of the horizontal map is below a
threshold, for a sweep of thresholds; ``J < 0`` is the geometric fold (Tessendorf 2001, §3.3), and the
scene's ``shading.foam_threshold`` is where the folding-foam model starts foam.

References
----------
J. Tessendorf, "Simulating Ocean Water", SIGGRAPH course notes, 2001; P. D. Welch, "The use of fast
Fourier transform for the estimation of power spectra", IEEE Trans. Audio Electroacoust. 15(2), 1967;
A. M. Law, W. D. Kelton, *Simulation Modeling and Analysis*, 3rd ed., 2000, §9.5.3 (batch means).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..errors import UsageError
from . import relations as rel

CONFIDENCE = 0.95
THRESHOLDS = tuple(round(0.05 * i, 2) for i in range(-4, 21))  # Jacobian thresholds of the sweep


@dataclass(frozen=True)
class SamplingPlan:
    """Where and when the surface is sampled (see the module docstring)."""

    frames: int = 128
    interval: float = 0.5  # s between frames
    grid: int = 256  # points per side of the regular horizontal grid
    extent: float = 256.0  # m, side of the square
    points: int = 8192  # random points per frame for the normal-map slopes
    start: float = 0.0  # s, time of the first frame
    batches: int = 8
    stride: int = 16  # every stride-th grid point (per axis) feeds the frequency spectrum
    seed: int = 0

    def check(self) -> None:
        """Raise :class:`UsageError` for a plan that cannot give intervals or spectra."""
        if self.frames < 8:
            raise UsageError(f"--frames must be >= 8 (two frames per batch, 4 batches; got {self.frames})")
        if not (math.isfinite(self.interval) and self.interval > 0):
            raise UsageError(f"--interval must be a finite number of seconds > 0 (got {self.interval!r})")
        if not 16 <= self.grid <= 2048:
            raise UsageError(f"--grid must be in [16, 2048] (got {self.grid})")
        if not (math.isfinite(self.extent) and 1.0 <= self.extent <= 1e5):
            raise UsageError(f"--extent must be in [1, 1e5] m (got {self.extent!r})")
        if not (math.isfinite(self.start) and self.start >= 0):
            raise UsageError(f"--start must be a finite number of seconds >= 0 (got {self.start!r})")
        if self.points < 16:
            raise UsageError(f"points per frame must be >= 16 (got {self.points})")

    @property
    def spacing(self) -> float:
        return self.extent / self.grid

    @property
    def n_batches(self) -> int:
        return max(4, min(self.batches, self.frames // 2))


# ----------------------------------------------------------------------------------------------------
# estimates with intervals
@dataclass(frozen=True)
class Estimate:
    """A mean over the record with its 95 % interval ``[lo, hi]``."""

    value: float
    lo: float
    hi: float

    def clip(self, lo: float, hi: float) -> Estimate:
        """The estimate with its interval clipped to what the quantity can be (e.g. [0, 1])."""
        return Estimate(min(max(self.value, lo), hi), min(max(self.lo, lo), hi), min(max(self.hi, lo), hi))

    def widened(self, sd: float) -> Estimate:
        """The interval combined in quadrature with an independent error of standard deviation ``sd``."""
        from scipy.stats import norm

        z = float(norm.ppf(0.5 + CONFIDENCE / 2))
        lo, hi = self.value - self.lo, self.hi - self.value
        return Estimate(self.value, self.value - math.hypot(lo, z * sd), self.value + math.hypot(hi, z * sd))

    def map(self, f) -> Estimate:
        """The estimate through a monotone increasing function (interval end points mapped)."""
        return Estimate(float(f(self.value)), float(f(self.lo)), float(f(self.hi)))

    def to_dict(self) -> dict:
        return {"value": self.value, "interval": [self.lo, self.hi]}

    def __str__(self) -> str:
        return f"{self.value:.4g} [{self.lo:.4g}, {self.hi:.4g}]"


def batch_means(series, batches: int) -> Estimate:
    """Mean of a correlated time series with a batch-means Student-t interval (module docstring)."""
    from scipy.stats import t as student

    x = np.asarray(series, np.float64)
    b = max(2, min(int(batches), x.size))
    m = x.size // b
    means = x[: b * m].reshape(b, m).mean(axis=1)
    mean = float(x.mean())
    var = float(np.var(means, ddof=1)) / b
    if b >= 3 and var > 0:
        d = means - means.mean()
        r1 = float(np.sum(d[1:] * d[:-1]) / np.sum(d * d))
        if r1 > 0:
            var *= (1.0 + r1) / (1.0 - min(r1, 0.9))
    half = float(student.ppf(0.5 + CONFIDENCE / 2, b - 1)) * math.sqrt(var)
    return Estimate(mean, mean - half, mean + half)


def _sqrt0(v: float) -> float:
    return math.sqrt(max(v, 0.0))


# ----------------------------------------------------------------------------------------------------
# the surface at horizontal points
@dataclass(frozen=True)
class EulerianSample:
    """The surface above horizontal points ``x, z``: the rest points ``x0, z0`` that land there, the
    height ``eta``, the slopes ``sx = d eta/dx``, ``sz = d eta/dz``, the Jacobian and the frame."""

    x0: np.ndarray
    z0: np.ndarray
    eta: np.ndarray
    sx: np.ndarray
    sz: np.ndarray
    jacobian: np.ndarray
    tangents: np.ndarray
    binormals: np.ndarray
    normals: np.ndarray
    iterations: int


def eulerian(strategy, x, z, t: float, *, max_iter: int = 60) -> EulerianSample:
    """The surface of ``strategy`` at time ``t`` above the horizontal points ``(x, z)``.

    For strategies that move points horizontally (``horizontal_offset > 0``) the rest points are found
    by Newton's method on ``x0 + D(x0) = x`` (module docstring), each step clipped to the bound
    ``|x - x0| <= horizontal_offset``.

    Raises
    ------
    UsageError
        The inversion did not converge (a folded surface, J <= 0, has no unique x0).
    """
    x = np.asarray(x, np.float64).ravel()
    z = np.asarray(z, np.float64).ravel()
    off = float(strategy.horizontal_offset)
    x0, z0 = x.copy(), z.copy()
    s = strategy.surface(x0, z0, t)
    it = 0
    if off > 0:
        eps = float(np.finfo(np.asarray(s.positions).dtype).eps)
        tol = max(1e-9, 8.0 * eps * (float(np.max(np.abs(x), initial=0.0))
                                      + float(np.max(np.abs(z), initial=0.0)) + off))
        for it in range(1, max_iter + 1):  # noqa: B007 (it: the step count, reported after the loop)
            P = np.asarray(s.positions, np.float64)
            rx, rz = P[:, 0] - x, P[:, 2] - z
            err = float(max(np.max(np.abs(rx), initial=0.0), np.max(np.abs(rz), initial=0.0)))
            if err <= tol:
                break
            B = np.asarray(s.binormals, np.float64)
            T = np.asarray(s.tangents, np.float64)
            det = B[:, 0] * T[:, 2] - T[:, 0] * B[:, 2]
            det = np.where(np.abs(det) > 1e-12, det, 1e-12)
            x0 = np.clip(x0 - (T[:, 2] * rx - T[:, 0] * rz) / det, x - off, x + off)
            z0 = np.clip(z0 - (B[:, 0] * rz - B[:, 2] * rx) / det, z - off, z + off)
            s = strategy.surface(x0, z0, t)
        else:
            folds = bool(np.any(np.asarray(s.jacobian) <= 0.0))
            raise UsageError(f"{strategy.name}: the horizontal displacement could not be inverted at "
                             f"t={t:g} s (max residual {err:.3g} m after {max_iter} Newton steps)"
                             + ("; the surface folds there (breaking waves, waves.steepness_mode = break): "
                                "it has no single height; sample it with waves.steepness_mode=cap"
                                if folds else ""))
    N = np.asarray(s.normals, np.float64)
    ny = N[:, 1]
    return EulerianSample(x0=x0, z0=z0, eta=np.asarray(s.positions, np.float64)[:, 1],
                          sx=-N[:, 0] / ny, sz=-N[:, 2] / ny,
                          jacobian=np.asarray(s.jacobian, np.float64), tangents=s.tangents,
                          binormals=s.binormals, normals=N, iterations=it)


def bumped_normals(sample: EulerianSample, normal_map: np.ndarray, tile: float, bumpyness: float
                   ) -> np.ndarray:
    """The fragment shader's bump: ``N' = normalize(b (T n.x + B n.y) + N n.z)`` (M, 3).

    ``n = normalize(map(uv) * 2 - 1)`` with GL's LINEAR/REPEAT lookup at ``uv = x0 / tile`` (the
    shader's ``vTexCoord * normalMapScale``, ``realtime/shaders/water_gp_fs.glsl``).
    """
    from ..twin.shading import sample_bilinear_repeat  # numpy only; no Mitsuba

    uv = np.stack([sample.x0, sample.z0], -1) / float(tile)
    n = sample_bilinear_repeat(normal_map, uv) * 2.0 - 1.0
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    N = sample.normals / np.linalg.norm(sample.normals, axis=-1, keepdims=True)
    T = np.asarray(sample.tangents, np.float64)
    B = np.asarray(sample.binormals, np.float64)
    Nb = bumpyness * (T * n[:, :1] + B * n[:, 1:2]) + N * n[:, 2:3]
    return Nb / np.linalg.norm(Nb, axis=-1, keepdims=True)


def wind_frame(heading_deg: float) -> tuple[np.ndarray, np.ndarray]:
    """Unit vectors (x, z) upwind (along the wind's heading) and crosswind (90 degrees to it)."""
    h = math.radians(heading_deg)
    return np.array([math.cos(h), math.sin(h)]), np.array([-math.sin(h), math.cos(h)])


def along(sx, sz, d) -> np.ndarray:
    """Slope component along the horizontal unit vector ``d``."""
    return sx * d[0] + sz * d[1]


# ----------------------------------------------------------------------------------------------------
# the clock: the life cycle as build_frame runs it
class Clock:
    """Runs a strategy's life cycle from 0 in steps of ``dt`` (the last step of each call ends at t)."""

    def __init__(self, strategy, dt: float):
        self.strategy, self.dt = strategy, float(dt)
        self.t = 0.0
        strategy.advance(0.0, 0.0)

    def to(self, t: float) -> None:
        while self.t < t:
            nxt = min(self.t + self.dt, t)
            if t - nxt < 1e-9 * self.dt:
                nxt = t
            self.strategy.advance(nxt, nxt - self.t)
            self.t = nxt


# ----------------------------------------------------------------------------------------------------
# spectra helpers
def hann2d(n: int) -> np.ndarray:
    w = np.hanning(n)
    return np.outer(w, w)


def wavenumber_density(eta: np.ndarray, spacing: float, window: np.ndarray | None = None):
    """``(F, S, dk)``: windowed FFT ``F`` of the (n, n) field (axis 0 = z, axis 1 = x), the density
    ``S = |F|^2 / (n^2 sum w^2 dk^2)`` (so ``sum S dk^2`` = window-weighted variance) and ``dk``."""
    n = eta.shape[0]
    w = hann2d(n) if window is None else window
    F = np.fft.fft2(w * (eta - eta.mean()))
    dk = 2.0 * math.pi / (n * spacing)
    S = (F.real ** 2 + F.imag ** 2) / (n * n * float(np.sum(w * w)) * dk * dk)
    return F, S, dk


def wavevectors(n: int, spacing: float) -> tuple[np.ndarray, np.ndarray]:
    """(kx, kz) of the fft2 bins of an (n, n) field with axis 0 = z, axis 1 = x (rad/m)."""
    k = 2.0 * math.pi * np.fft.fftfreq(n, spacing)
    return np.meshgrid(k, k)  # kx varies along axis 1, kz along axis 0


def omni_bins(kmag: np.ndarray, dk: float, kmax: float):
    """Ring index of every bin (|k| in [(i - 1/2) dk, (i + 1/2) dk)), -1 beyond kmax or at k = 0."""
    idx = np.floor(kmag / dk + 0.5).astype(np.int64)
    idx[(kmag > kmax) | (idx == 0)] = -1
    return idx


def frequency_density(series: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """One-sided density S(omega) of the columns of ``series`` (time along axis 0), Hann-windowed,
    normalised so that ``sum S domega`` = window-weighted variance; returns (omega, S averaged)."""
    n = series.shape[0]
    w = np.hanning(n)[:, None]
    X = np.fft.rfft(w * (series - series.mean(axis=0)), axis=0)
    dw = 2.0 * math.pi / (n * dt)
    S = (X.real ** 2 + X.imag ** 2) / (float(np.sum(w * w)) * n * dw)
    S[1:] *= 2.0
    if n % 2 == 0:
        S[-1] /= 2.0  # the Nyquist bin is not doubled
    return np.arange(S.shape[0]) * dw, S.mean(axis=1)


# ----------------------------------------------------------------------------------------------------
# the result
@dataclass
class SeaStateStats:
    """Every number of :func:`measure`, with intervals; :meth:`to_dict` gives plain JSON data."""

    scene: str
    strategy: str
    plan: SamplingPlan
    wind_u10: float
    wind_heading: float
    hs: Estimate
    m0: Estimate
    hs_ensemble: Estimate
    m0_realisation_sd: float
    mean_level: Estimate
    slopes: dict[str, Estimate]
    slopes_bumped: dict[str, Estimate] | None
    whitecap: dict[float, Estimate]
    foam_threshold: float
    jacobian_min: float
    peak_omega: float | None = None
    peak_omega_halfwidth: float | None = None
    freq: tuple[np.ndarray, np.ndarray] | None = None
    omni: dict | None = None
    directional: dict | None = None
    phase_speed: list[dict] = field(default_factory=list)
    spectrum_m0: Estimate | None = None
    notes: list[str] = field(default_factory=list)
    references: dict = field(default_factory=dict)

    @property
    def peak_period(self) -> Estimate | None:
        if not self.peak_omega:
            return None
        w, h = self.peak_omega, self.peak_omega_halfwidth
        return Estimate(2 * math.pi / w, 2 * math.pi / (w + h), 2 * math.pi / max(w - h, 1e-300))

    @property
    def resolved_slopes(self) -> dict[str, Estimate]:
        """What mesh and normal map resolve: the bumped slopes where the strategy has a normal map."""
        return self.slopes_bumped if self.slopes_bumped is not None else self.slopes

    def to_dict(self) -> dict:
        d = {"scene": self.scene, "strategy": self.strategy, "wind_u10": self.wind_u10,
             "wind_heading_deg": self.wind_heading, "confidence": CONFIDENCE,
             "plan": {k: getattr(self.plan, k) for k in self.plan.__dataclass_fields__},
             "hs": self.hs.to_dict(), "m0": self.m0.to_dict(), "hs_ensemble": self.hs_ensemble.to_dict(),
             "m0_realisation_sd": self.m0_realisation_sd, "jacobian_min": self.jacobian_min,
             "mean_level": self.mean_level.to_dict(),
             "slope_variance": {k: v.to_dict() for k, v in self.slopes.items()},
             "slope_variance_with_normal_map": (None if self.slopes_bumped is None else
                                                {k: v.to_dict() for k, v in self.slopes_bumped.items()}),
             "whitecap_coverage": {f"{k:g}": v.to_dict() for k, v in self.whitecap.items()},
             "foam_threshold": self.foam_threshold,
             "phase_speed": self.phase_speed,
             "spectrum_m0": None if self.spectrum_m0 is None else self.spectrum_m0.to_dict(),
             "notes": self.notes, "references": self.references}
        cm = rel.cox_munk_u10(self.wind_u10)
        d["unresolved_slope_variance"] = {k: v.to_dict() for k, v in unresolved(self).items()}
        d["resolved_fraction"] = {k: (self.resolved_slopes[k].value / ref if ref > 0 else None)
                                  for k, ref in (("upwind", cm.upwind), ("crosswind", cm.crosswind),
                                                 ("total", cm.total))}
        tp = self.peak_period
        d["peak_omega"] = None if tp is None else {"value": self.peak_omega,
                                                    "interval": [self.peak_omega - self.peak_omega_halfwidth,
                                                                 self.peak_omega + self.peak_omega_halfwidth]}
        d["peak_period"] = None if tp is None else tp.to_dict()
        if self.omni is not None:
            d["omnidirectional_spectrum"] = {k: np.asarray(v).tolist() for k, v in self.omni.items()}
        if self.directional is not None:
            d["directional_distribution"] = {k: (np.asarray(v).tolist() if isinstance(v, np.ndarray) else v)
                                             for k, v in self.directional.items()}
        return d


# ----------------------------------------------------------------------------------------------------
# the measurement
SLOPE_KEYS = ("upwind", "crosswind", "total", "cross_term")


def _slope_moments(sx, sz, up, cross) -> np.ndarray:
    su, sc = along(sx, sz, up), along(sx, sz, cross)
    return np.array([np.mean(su * su), np.mean(sc * sc), np.mean(su * su + sc * sc), np.mean(su * sc)])


def measure(scene, strategy_name: str | None = None, plan: SamplingPlan = SamplingPlan(), *,
            strategy=None, spectra: bool = True, progress=None) -> SeaStateStats:
    """Measure the sea state of ``scene`` with its (or the named) strategy over ``plan``.

    Parameters
    ----------
    scene : realtime.scene.Scene
    strategy_name : a name of ``realtime.waves.STRATEGIES``; default ``scene.waves.strategy``.
    plan : where and when to sample.
    strategy : a ready strategy instance instead of a name (tests: synthetic seas).
    spectra : False skips the frequency and wavenumber spectra (the glint needs only slopes).
    progress : callable(str) for progress lines (stderr in the CLI), or None.
    """
    from realtime.waves import make_strategy

    plan.check()
    name = strategy_name or scene.waves.strategy
    s = strategy if strategy is not None else make_strategy(name, scene.waves, dtype=np.float64)
    name = getattr(s, "name", name)
    clock = Clock(s, float(scene.time.dt))
    n, L = plan.grid, plan.extent
    d = plan.spacing
    c = (np.arange(n) + 0.5) * d - L / 2  # cell centres, symmetric about the origin
    X, Z = np.meshgrid(c, c)  # axis 0 = z, axis 1 = x
    up, cross = wind_frame(float(scene.waves.wind_direction))
    rng = np.random.default_rng(plan.seed)
    tile = float(scene.waves.normal_map_tile)
    bump = float(scene.shading.bumpyness)
    foam_thr = float(scene.shading.foam_threshold)
    thresholds = sorted(set(THRESHOLDS) | {foam_thr})
    win = hann2d(n)
    kx, kz = wavevectors(n, d)
    kmag = np.hypot(kx, kz)
    dk = 2.0 * math.pi / L
    kmax = math.pi / d
    ring = omni_bins(kmag, dk, kmax)
    nring = int(ring.max()) + 1

    F = plan.frames
    eta_mean = np.empty(F)
    eta_sq = np.empty(F)
    slope_m = np.empty((F, 4))
    bumped_m = np.empty((F, 4)) if s.normal_map(0.0) is not None else None
    paired_m = np.empty((F, 4)) if bumped_m is not None else None
    white = np.empty((F, len(thresholds)))
    sub = slice(plan.stride // 2, None, plan.stride)
    series = np.empty((F,) + X[sub, sub].shape)
    S_sum = np.zeros((n, n)) if spectra else None
    C_sum = np.zeros((n, n), complex) if spectra else None
    omni_f = np.zeros((F, nring)) if spectra else None
    spec_m0 = np.zeros(F)
    dof_var = np.zeros(F)
    jmin = math.inf
    prev = None
    B = plan.n_batches
    C_batches = np.zeros((B, n, n), complex) if spectra else None  # lag-1 cross-spectra per batch
    iters = 0
    times = plan.start + plan.interval * np.arange(F)
    for f, t in enumerate(times):
        clock.to(float(t))
        e = eulerian(s, X, Z, float(t))
        iters = max(iters, e.iterations)
        eta = e.eta.reshape(n, n)
        eta_mean[f] = eta.mean()
        eta_sq[f] = np.mean(eta * eta)
        slope_m[f] = _slope_moments(e.sx, e.sz, up, cross)
        J = e.jacobian
        white[f] = [np.mean(J < th) for th in thresholds]
        jmin = min(jmin, float(np.min(J)))
        series[f] = eta[sub, sub]
        if bumped_m is not None:
            px = rng.uniform(-L / 2, L / 2, plan.points)
            pz = rng.uniform(-L / 2, L / 2, plan.points)
            ep = eulerian(s, px, pz, float(t))
            Nb = bumped_normals(ep, s.normal_map(float(t)), tile, bump)
            bumped_m[f] = _slope_moments(-Nb[:, 0] / Nb[:, 1], -Nb[:, 2] / Nb[:, 1], up, cross)
            paired_m[f] = _slope_moments(ep.sx, ep.sz, up, cross)
        if spectra:
            Fk, S, _ = wavenumber_density(eta, d, win)
            S_sum += S
            P = S * dk * dk  # variance per bin
            spec_m0[f] = float(np.sum(P))
            dof_var[f] = 2.0 * float(np.sum(P * P))  # pairs (k, -k) of a Gaussian sea: exponential energies
            omni_f[f] = np.bincount(ring[ring >= 0], weights=S[ring >= 0] * dk * dk, minlength=nring) / dk
            if prev is not None:
                cs = Fk * np.conj(prev)
                C_sum += cs
                C_batches[min((f - 1) * B // (F - 1), B - 1)] += cs
            prev = Fk
        if progress is not None and (f + 1) % max(1, F // 8) == 0:
            progress(f"waves: {name}: frame {f + 1}/{F} (t = {t:g} s)")

    level = batch_means(eta_mean, B)
    # m0 about the record's mean level: mean(eta^2) - mean(eta)^2 per frame, around the grand mean
    m0_series = eta_sq - 2 * level.value * eta_mean + level.value ** 2
    m0 = batch_means(m0_series, B)
    hs = m0.map(lambda v: 4.0 * _sqrt0(v))
    slopes = {k: batch_means(slope_m[:, i], B) for i, k in enumerate(SLOPE_KEYS)}
    bumped = (None if bumped_m is None else
              {k: batch_means(bumped_m[:, i], B) for i, k in enumerate(SLOPE_KEYS)})
    if paired_m is not None:
        for i, k in enumerate(SLOPE_KEYS):
            bumped[f"{k}_added_by_map"] = batch_means(bumped_m[:, i] - paired_m[:, i], B)
    wc = {th: batch_means(white[:, i], B).clip(0.0, 1.0) for i, th in enumerate(thresholds)}
    # realisation error of a Gaussian sea with the measured spectrum on this domain: the frames of a
    # sea with fixed random amplitudes share it, so it is not divided by the number of frames
    real_sd = math.sqrt(float(np.mean(dof_var))) if spectra else 0.0
    m0_ens = m0.widened(real_sd)

    u10 = float(scene.waves.wind_speed)
    out = SeaStateStats(scene=scene.name, strategy=name, plan=plan, wind_u10=u10,
                        wind_heading=float(scene.waves.wind_direction), hs=hs, m0=m0,
                        hs_ensemble=m0_ens.map(lambda v: 4.0 * _sqrt0(v)), m0_realisation_sd=real_sd,
                        mean_level=level, slopes=slopes, slopes_bumped=bumped, whitecap=wc,
                        foam_threshold=foam_thr, jacobian_min=jmin)
    out.references = references(u10)
    if not out.references["cox_munk_in_fit_range"]:
        lo, hi = rel.COX_MUNK_FIT_RANGE
        out.notes.append(f"U12.5 = {out.references['u12_5']:.3g} m/s lies outside the winds Cox & Munk "
                         f"observed ({lo:g}-{hi:g} m/s): their relation is extrapolated")
    if not out.references["monahan_in_fit_range"]:
        out.notes.append(f"U10 = {u10:g} m/s lies outside the fit range of Monahan & O'Muircheartaigh "
                         f"({rel.MONAHAN_FIT_RANGE[0]:g}-{rel.MONAHAN_FIT_RANGE[1]:g} m/s)")
    life = getattr(getattr(s, "life", None), "cfg", None)
    record = F * plan.interval
    if life is not None and record < 5.0 * float(life.lifetime):
        out.notes.append(f"the record ({record:g} s) is shorter than 5 wave life times "
                         f"(waves.lifetime = {float(life.lifetime):g} s): its intervals cover this record, "
                         f"not the long-run sea of the life cycle (use more --frames)")
    if spectra:
        out.notes.append("Hs 'ensemble' adds the realisation error of a Gaussian sea with the measured "
                         "spectrum on this square (var m0 = 2 sum P_k^2) to the record's interval")
    if iters:
        out.notes.append(f"horizontal displacement inverted by Newton's method (<= {iters} steps per frame)")
    if spectra:
        w_f, S_f = frequency_density(series.reshape(F, -1), plan.interval)
        out.freq = (w_f, S_f)
        if np.max(S_f[1:]) > 0:
            j = int(np.argmax(S_f[1:])) + 1
            out.peak_omega = float(w_f[j])
            out.peak_omega_halfwidth = float(w_f[1]) / 2.0
        S_mean = S_sum / F
        out.spectrum_m0 = batch_means(spec_m0, B)
        om = batch_means_vector(omni_f, B)
        out.omni = {"k": np.arange(nring) * dk, "S": om[0], "lo": om[1], "hi": om[2], "dk": dk, "kmax": kmax}
        out.directional, out.phase_speed = _directions_and_speeds(
            S_mean, C_sum, C_batches, kx, kz, kmag, dk, kmax, plan, float(scene.waves.wind_direction))
    return out


def batch_means_vector(x: np.ndarray, batches: int):
    """:func:`batch_means` column by column: (mean, lo, hi) arrays."""
    est = [batch_means(x[:, i], batches) for i in range(x.shape[1])]
    return (np.array([e.value for e in est]), np.array([e.lo for e in est]), np.array([e.hi for e in est]))


def _directions_and_speeds(S, C, C_batches, kx, kz, kmag, dk, kmax, plan, heading_deg, n_peaks: int = 5):
    """Directional distribution relative to the wind and the phase speed of the dominant bins."""
    dt = plan.interval
    band = (kmag > 0.5 * dk) & (kmag <= kmax)
    # the pair (k, -k) shares |F|^2; its energy goes to the direction whose phase decreases in time
    forward = band & (np.angle(C) < 0)
    E = np.where(forward, 2.0 * S, 0.0)  # energy density of waves travelling along k
    theta = np.degrees(np.arctan2(kz, kx)) - heading_deg
    theta = (theta + 180.0) % 360.0 - 180.0
    edges = np.linspace(-180.0, 180.0, 37)
    hist, _ = np.histogram(theta[forward], bins=edges, weights=E[forward] * dk * dk)
    tot = float(hist.sum())
    D = hist / (tot * np.radians(edges[1] - edges[0])) if tot > 0 else hist
    # circular mean direction and spread (Kuik et al. 1988 style first moments)
    wgt = E[forward]
    th = np.radians(theta[forward])
    a1, b1 = (float(np.sum(wgt * np.cos(th)) / max(np.sum(wgt), 1e-300)),
              float(np.sum(wgt * np.sin(th)) / max(np.sum(wgt), 1e-300)))
    mean_dir = math.degrees(math.atan2(b1, a1))
    spread = math.degrees(math.sqrt(max(2.0 * (1.0 - math.hypot(a1, b1)), 0.0)))
    directional = {"theta_deg": 0.5 * (edges[1:] + edges[:-1]), "D": D, "mean_direction_deg": mean_dir,
                   "spread_deg": spread}
    # phase speeds at the strongest forward bins that are local maxima
    flat = np.argsort(E, axis=None)[::-1]
    speeds = []
    n = S.shape[0]
    taken = []
    for idx in flat[: 200]:
        i, j = divmod(int(idx), n)
        if E[i, j] <= 0 or any(abs(i - a) <= 1 and abs(j - b) <= 1 for a, b in taken):
            continue
        taken.append((i, j))
        ii = (np.arange(i - 1, i + 2) % n)[:, None]
        jj = (np.arange(j - 1, j + 2) % n)[None, :]
        w = S[ii, jj]
        k_c = math.hypot(float(np.sum(w * kx[ii, jj])), float(np.sum(w * kz[ii, jj]))) / float(np.sum(w))
        om = -float(np.angle(C[i, j])) / dt
        om_b = -np.angle(C_batches[:, i, j]) / dt
        est = batch_means(om_b, len(om_b))
        c_disp = float(rel.phase_speed(k_c))
        speeds.append({"k": k_c, "k_bin": float(kmag[i, j]), "direction_deg": float(theta[i, j]),
                       "omega": om, "omega_interval": [est.lo, est.hi], "phase_speed": om / k_c,
                       "phase_speed_interval": [est.lo / k_c, est.hi / k_c],
                       "dispersion_speed": c_disp,
                       "dispersion_speed_bin_range": [
                           float(rel.phase_speed(kmag[i, j] + dk / 2)),
                           float(rel.phase_speed(max(kmag[i, j] - dk / 2, dk / 2)))],
                       "relative_error": om / k_c / c_disp - 1.0,
                       "energy_fraction": float(np.sum(E[ii, jj]) / max(float(np.sum(E)), 1e-300))})
        if len(speeds) >= n_peaks:
            break
    return directional, speeds


def references(u10: float) -> dict:
    """The oceanographic ground truth for a wind ``U10``: PM, Cox-Munk, Monahan (plain data)."""
    u195 = float(rel.u19p5(u10))
    cm = rel.cox_munk_u10(u10)
    lo, hi = rel.MONAHAN_FIT_RANGE
    return {
        "u19_5": u195, "u19_5_log_law": float(rel.u19p5(u10, "log")), "u12_5": cm.wind_12p5,
        "pm_hs": float(rel.pm_hs(u195)), "pm_hs_log_law": float(rel.hs_pm(u10, "log")),
        "pm_m0": float(rel.pm_m0(u195)), "pm_peak_omega": float(rel.pm_peak_omega(u195)),
        "pm_peak_period": float(2 * math.pi / rel.pm_peak_omega(u195)) if u195 > 0 else None,
        "pm_peak_speed": float(rel.pm_peak_speed(u195)) if u195 > 0 else None,
        "cox_munk": {"upwind": [cm.upwind, cm.upwind_scatter],
                     "crosswind": [cm.crosswind, cm.crosswind_scatter],
                     "total": [cm.total, cm.total_scatter]},
        "cox_munk_in_fit_range": bool(rel.COX_MUNK_FIT_RANGE[0] <= cm.wind_12p5 <= rel.COX_MUNK_FIT_RANGE[1]),
        "monahan_coverage": float(rel.monahan_coverage(u10)),
        "monahan_in_fit_range": bool(lo <= u10 <= hi),
    }


def unresolved(stats: SeaStateStats) -> dict[str, Estimate]:
    """Cox-Munk minus what mesh and normal map resolve, per direction (floored at 0), with intervals:
    the interval combines the resolved estimate's interval; Cox-Munk's own scatter is reported beside."""
    cm = rel.cox_munk_u10(stats.wind_u10)
    r = stats.resolved_slopes
    out = {}
    for k, ref in (("upwind", cm.upwind), ("crosswind", cm.crosswind), ("total", cm.total)):
        e = r[k]
        out[k] = Estimate(max(ref - e.value, 0.0), max(ref - e.hi, 0.0), max(ref - e.lo, 0.0))
    return out


__all__ = ["SamplingPlan", "Estimate", "batch_means", "EulerianSample", "eulerian", "bumped_normals",
           "wind_frame", "Clock", "wavenumber_density", "frequency_density", "SeaStateStats", "measure",
           "references", "unresolved", "THRESHOLDS", "CONFIDENCE"]
