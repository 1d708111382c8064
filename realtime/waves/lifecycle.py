"""The wave life cycle of SumSinus, Gerstner and GerstnerPerlin (thesis §5.2.3, spec §2.3).

Each of the ``wave_count`` waves holds a current and a target amplitude and a death time. Per frame
(:meth:`WaveLifeCycle.advance`):

1. a living wave whose death time has passed starts fading out;
2. a fading wave loses one *fade step* ``target * dt / fade_time`` per frame;
3. when its amplitude reaches or falls below 0 it is re-drawn with new random parameters (amplitude 0
   that frame) and then gains one fade step of its new target per frame until it reaches it; its
   new death time is then drawn.

Drawing (around the ``[waves]`` base values, uniform distributions):

- wavelength ``l = wavelength * (1 + wavelength_spread * U(-1, 1))``, ``k = 2 pi / l``;
- direction ``wind_direction + direction_spread * U(-1, 1)`` degrees (heading in x/z from +x
  towards +z), phase ``U(0, 2 pi)``;
- target amplitude ``a = amplitude * l / wavelength``: proportional to the wavelength, so every wave
  has the same steepness ``k a = 2 pi amplitude / wavelength`` (a longer wave is higher, not
  steeper);
- life time ``lifetime * U(0.5, 1.5)`` counted from the moment the wave is fully faded in.

Determinism: one ``numpy.random.Generator`` seeded with ``seed`` is consumed in a fixed order (wave
index order, five draws per wave), so the same seed and the same sequence of ``advance`` calls give
the same waves.

Clock: time belongs to the application. A new life cycle starts *in steady state* (every wave at its
target amplitude) and its death times are anchored at the time of the first ``advance`` call, so a
strategy created or switched to at time t neither fades in from zero nor jumps; phases use the
absolute time t (``theta = k D.(x, z) - omega t + phase``).

Dispersion: ``'deep'`` is deep water ``omega = sqrt(g k)``, phase speed ``c = sqrt(g / k)``.
``'thesis'`` reproduces the thesis' time term ``f * time * (c / 500)`` with ``f = c / l`` and
``c = sqrt(g l / 2 pi)``: ``f c = g / (2 pi)`` for every wavelength, and ``time`` is GLUT's elapsed
milliseconds, so ``time / 500 = 2 t`` with t in seconds; hence ``omega = THESIS_TIME_FACTOR * g /
(2 pi)`` (= g / pi ~ 3.12 rad/s) for all waves, which breaks dispersion (all waves share one
frequency).

Steepness (Gerstner only, ``limit_steepness=True``): the sum of ``k_i a_i`` over the target
amplitudes is capped at the scene's ``steepness`` Q (<= 1). If the drawn set exceeds it, all
amplitudes are scaled by ``Q / sum k_i a_i``. Why that suffices: ``I - d(x,z)/d(x0,z0) =
sum_i k_i a_i cos(theta_i) D_i D_i^T`` is symmetric with eigenvalues ``|l1| + |l2| <= sum k_i a_i
= q``, so ``J = (1 - l1)(1 - l2) >= 1 - q > 0`` for Q < 1: the horizontal map stays one-to-one and
Gerstner crests never loop (Q = 1 allows a cusp, J = 0). ``limited`` and ``note`` record the cap.

References
----------
Thesis (OceanApp) §3.2, §5.2.3, §5.2.4; J. Tessendorf, "Simulating Ocean Water" (2001), §3.1-3.2.
"""

from __future__ import annotations

import math

import numpy as np

from realtime.errors import SceneError

from .base import G, WaveSet

ALIVE, FADING_OUT, FADING_IN = 0, 1, 2
THESIS_TIME_FACTOR = 1000.0 / 500.0  # thesis: time in ms divided by 500 -> 2 * (time in s)


def omega_of(k: np.ndarray, dispersion: str) -> np.ndarray:
    """Angular frequency of waves of wavenumber ``k`` under the dispersion relation named."""
    k = np.asarray(k, np.float64)
    if dispersion == "deep":
        return np.sqrt(G * k)  # deep water: omega^2 = g k
    if dispersion == "thesis":
        return np.full_like(k, THESIS_TIME_FACTOR * G / (2 * math.pi))  # f * c = g / (2 pi)
    raise SceneError("unknown dispersion relation", key="waves.dispersion", value=dispersion,
                     allowed="deep | thesis")


class WaveLifeCycle:
    """Wave parameters and their life cycle (see the module docstring).

    Parameters
    ----------
    waves : the scene's ``[waves]`` section.
    limit_steepness : cap ``sum k a`` at ``waves.steepness`` (Gerstner); SumSinus does not need it.
    label : strategy name used in the note.
    """

    def __init__(self, waves, *, limit_steepness: bool = False, label: str = "gerstner"):
        self.cfg = waves
        self.n = int(waves.wave_count)
        if self.n < 1:
            raise SceneError("needs at least one wave", key="waves.wave_count", value=waves.wave_count,
                             allowed="integers in [1, 64]")
        self.dispersion = waves.dispersion
        omega_of(np.ones(1), self.dispersion)  # validate early
        self.limit_steepness = limit_steepness
        self.label = label
        self.rng = np.random.default_rng(int(waves.seed))
        n = self.n
        self.wavelength = np.empty(n)
        self.heading = np.empty(n)  # radians
        self.phase = np.empty(n)
        self.target = np.empty(n)
        self.life = np.empty(n)
        self.amp = np.empty(n)
        self.death = np.empty(n)
        self.state = np.full(n, ALIVE, np.int8)
        for i in range(n):
            self._draw(i)
        self.amp[:] = self.target  # steady state: no fade-in from zero at start
        self.death[:] = self.life  # relative to the anchor (first advance)
        self.started = False
        self.t = 0.0
        self.frames = 0
        self._update_scale()

    # ------------------------------------------------------------------ drawing
    def _draw(self, i: int) -> None:
        """Draw new parameters for wave i (fixed order of five draws: deterministic by seed)."""
        c = self.cfg
        r = self.rng.random(5)
        lam = c.wavelength * (1.0 + c.wavelength_spread * (2 * r[0] - 1))
        self.wavelength[i] = lam
        self.heading[i] = math.radians(c.wind_direction + c.direction_spread * (2 * r[1] - 1))
        self.phase[i] = 2 * math.pi * r[2]
        self.target[i] = c.amplitude * lam / c.wavelength
        self.life[i] = c.lifetime * (0.5 + r[3])
        # r[4] is reserved so that the draw order stays fixed if a parameter is added.

    def _update_scale(self) -> None:
        """Uniform amplitude scale that keeps ``sum k a`` <= Q (Gerstner)."""
        ka = float(np.sum(self.k * self.target))
        self.steepness_sum = ka
        q = float(self.cfg.steepness)
        self.scale = 1.0
        if self.limit_steepness and ka > q:
            self.scale = q / ka if ka > 0 else 1.0
        self.limited = self.scale < 1.0

    # ------------------------------------------------------------------ derived parameters
    @property
    def k(self) -> np.ndarray:
        """Wavenumbers ``k = 2 pi / l`` (1/m)."""
        return 2 * math.pi / self.wavelength

    @property
    def direction(self) -> np.ndarray:
        """(n, 2) unit directions (x, z)."""
        return np.stack([np.cos(self.heading), np.sin(self.heading)], -1)

    @property
    def omega(self) -> np.ndarray:
        """Angular frequencies (rad/s) of the chosen dispersion relation."""
        return omega_of(self.k, self.dispersion)

    @property
    def amplitude(self) -> np.ndarray:
        """Current amplitudes as displayed (after the steepness scale)."""
        return self.amp * self.scale

    @property
    def note(self) -> str:
        """Empty, or what the steepness limit did (for the Frame's notes)."""
        if not self.limited:
            return ""
        return (f"{self.label}: steepness limit engaged: sum k*a of the drawn waves = "
                f"{self.steepness_sum:.3f} > steepness {self.cfg.steepness:g}; amplitudes scaled by "
                f"{self.scale:.3f} so that crests do not loop (Jacobian > 0)")

    def wave_set(self) -> WaveSet:
        """The current waves, packed as the GPU gets them."""
        k, om = self.k, self.omega
        return WaveSet(k=k, amplitude=self.amplitude.copy(), phase=self.phase.copy(), omega=om,
                       direction=self.direction, speed=om / k)

    def fade_step(self, dt: float) -> np.ndarray:
        """Per-wave amplitude change of a frame of length ``dt``: ``target * dt / fade_time``."""
        return self.target * dt / self.cfg.fade_time

    # ------------------------------------------------------------------ the per-frame update
    def advance(self, t: float, dt: float) -> None:
        """One frame of the life cycle at time ``t`` with frame length ``dt`` (seconds)."""
        if not (math.isfinite(t) and math.isfinite(dt)) or dt < 0:
            raise SceneError("advance needs a finite time and a frame step >= 0", key="time.dt",
                             value=(t, dt), allowed="finite t, dt >= 0")
        if not self.started:
            self.death += t  # anchor the life cycle at the application's clock
            self.started = True
        self.t = t
        self.frames += 1
        # 1. death times reached -> start fading out
        self.state[(self.state == ALIVE) & (t >= self.death)] = FADING_OUT
        step = self.fade_step(dt)
        # 2. fade out; at or below zero -> re-draw (amplitude 0 this frame), then fade in
        out = np.flatnonzero(self.state == FADING_OUT)
        self.amp[out] -= step[out]
        redrawn = out[self.amp[out] <= 0]
        for i in redrawn:  # few waves per frame; the draw order must stay deterministic
            self._draw(int(i))
            self.amp[i] = 0.0
            self.state[i] = FADING_IN
        fin = np.flatnonzero(self.state == FADING_IN)
        fin = np.setdiff1d(fin, redrawn, assume_unique=True)
        if fin.size:
            self.amp[fin] += self.fade_step(dt)[fin]
            done = fin[self.amp[fin] >= self.target[fin]]
            self.amp[done] = self.target[done]
            self.state[done] = ALIVE
            self.death[done] = t + self.life[done]
        if redrawn.size:
            self._update_scale()
