"""The wave life cycle of SumSinus, Gerstner and GerstnerPerlin (thesis §5.2.3, docs/design.md §2.3),
as a function of time.

Each of the ``wave_count`` waves lives through *incarnations*: it fades in from 0 to its target
amplitude, lives, fades out to 0 and is re-drawn with new random parameters. The thesis steps this
per frame (one amplitude step per frame); here the amplitude of wave i at time t is computed in
closed form, so a frame at t = 1e6 s costs what one at t = 1 s does (no stepping from 0):

- a fade is linear in time, ``target * (time since it began) / fade_time``: per frame of length dt
  the amplitude moves by at most ``target * dt / fade_time``, the thesis' fade step;
- every wave has a life ``L_i = lifetime * U(0.5, 1.5)`` drawn once, so its incarnations sit on a
  fixed grid of *slots* of length ``P_i = 2 fade_time + L_i`` (fade in, live ``L_i``, fade out): the
  slot of time t is ``floor((t - s_i) / P_i)``, one division;
- the first incarnation is the steady state (every wave at its target at the anchor t0, the time of
  the first :meth:`WaveLifeCycle.advance`; it dies at ``t0 + L_i``), so a strategy created or
  switched to at time t neither fades in from zero nor jumps;
- incarnation j >= 1 of wave i draws its parameters from its own generator seeded with
  ``(seed, epoch, i, j)``, the first from one generator seeded with ``seed`` in wave order: the same
  seed gives the same waves at the same t, whatever the frames in between.

Drawing (around the ``[waves]`` base values, uniform distributions; five numbers per incarnation):

- wavelength ``l = wavelength (1 + wavelength_spread U(-1, 1))``, ``k = 2 pi / l``;
- heading ``wind_direction + direction_spread U(-1, 1)`` degrees (in x/z from +x towards +z), phase
  ``U(0, 2 pi)``;
- target amplitude ``a = a0 (1 + amplitude_spread U(-1, 1))`` with the base ``a0``:
  ``sea_state = "scene"``: ``a0 = amplitude l / wavelength`` (every wave the same steepness
  ``2 pi amplitude / wavelength``); ``"wind"``: ``a0`` carries the Pierson-Moskowitz Hs of
  ``wind_speed`` (:mod:`realtime.waves.wind`);
- the life (first incarnation only, see above).

Time term: ``theta = k D.(x, z) - wave_speed omega t + phase`` (``waves.wave_speed``, the thesis'
waveSpeed; ``omega`` from :func:`omega_of`). ``'deep'`` dispersion is ``omega = sqrt(g k)``;
``'thesis'`` reproduces the thesis' ``f * time * (c / 500)`` with ``f = c / l``, ``c = sqrt(g l / 2
pi)`` and ``time`` in GLUT milliseconds: ``f c = g / (2 pi)`` for every wavelength and ``time / 500 =
2 t``, so ``omega = THESIS_TIME_FACTOR g / (2 pi)`` (~3.12 rad/s) for all waves (no dispersion).

Steep Gerstner waves (``limit_steepness``; ``waves.steepness_mode``). The horizontal map folds
(J < 0, a crest loops) only where an eigenvalue of ``sum_i k_i a_i cos(theta_i) D_i D_i^T`` exceeds
1; over the sea the phases take every combination, so the sum folds somewhere iff
``lambda_max(M) > 1`` for ``M = sum_i k_i a_i D_i D_i^T`` (:func:`fold_measure`; one direction:
``sum k a > 1``, the thesis' ``k a > 1``).

- ``"cap"``: all amplitudes are scaled by ``Q / sum k_i a_i`` when ``sum k_i a_i`` of the current
  amplitudes exceeds ``Q = waves.steepness`` (the scale moves with the fades, so while it acts one
  wave's growth shrinks the others); since ``|l1| + |l2| <= sum k a``, ``J >= 1 - Q > 0``: the
  sea never folds (never towers either).
- ``"break"``: the waves keep their drawn amplitudes. An incarnation whose arrival makes the set fold
  (M of its target and the other waves' targets at the end of its fade-in) *breaks*: it lives for no
  time, i.e. its death is brought forward to the moment it is fully faded in, and it fades out
  through the life cycle; at the anchor, the waves of the steady state that fold it (largest share of
  M's top eigenvalue first) break at once. While a breaking wave is up the sum can fold; the shading
  marks J <= 0 as foam (``shading.foam``, realtime/shading_terms.py), so no crest loops unmarked.
  ``notes`` names every breaking wave.

Run-time changes (:meth:`WaveLifeCycle.retarget`): new base values start an *epoch* at the change
time tc. Wave i's current incarnation begins to fade out at ``c_i = tc + i fade_time / n`` (staggered,
so the sea never empties at once) and the wave's slots of the new epoch start when it reaches 0. An
epoch is the checkpoint of the state at the change; within it everything stays closed form.

References
----------
Thesis (OceanApp) §3.2, §3.3, §5.2.3, §5.2.4; J. Tessendorf, "Simulating Ocean Water" (2001),
§3.1-3.2.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from realtime.errors import SceneError

from .base import G, WaveSet
from .wind import wind_amplitude

ALIVE, FADING_OUT, FADING_IN, ABSENT = 0, 1, 2, 3
THESIS_TIME_FACTOR = 1000.0 / 500.0  # thesis: time in ms divided by 500 -> 2 * (time in s)
FOLD = 1.0  # lambda_max(M) above which the sum of Gerstner waves folds somewhere (module docs)
DRAWS = 5  # random numbers per incarnation: wavelength, heading, phase, life, amplitude


def omega_of(k: np.ndarray, dispersion: str) -> np.ndarray:
    """Angular frequency of waves of wavenumber ``k`` under the dispersion relation named."""
    k = np.asarray(k, np.float64)
    if dispersion == "deep":
        return np.sqrt(G * k)  # deep water: omega^2 = g k
    if dispersion == "thesis":
        return np.full_like(k, THESIS_TIME_FACTOR * G / (2 * math.pi))  # f * c = g / (2 pi)
    raise SceneError("unknown dispersion relation", key="waves.dispersion", value=dispersion,
                     allowed="deep | thesis")


def fold_measure(ka: np.ndarray, direction: np.ndarray) -> tuple[float, np.ndarray]:
    """``lambda_max`` of ``M = sum_i ka_i D_i D_i^T`` and each wave's share ``ka_i (D_i.u)^2`` of it
    (u its eigenvector); the sum of Gerstner waves folds somewhere iff ``lambda_max > FOLD``."""
    ka = np.asarray(ka, np.float64)
    dx, dz = direction[:, 0], direction[:, 1]
    a, b, c = float(np.sum(ka * dx * dx)), float(np.sum(ka * dx * dz)), float(np.sum(ka * dz * dz))
    lam = 0.5 * (a + c) + math.hypot(0.5 * (a - c), b)
    u = np.array([b, lam - a]) if abs(b) > 1e-300 else (np.array([1.0, 0.0]) if a >= c else
                                                         np.array([0.0, 1.0]))
    u = u / np.linalg.norm(u)
    return lam, ka * (dx * u[0] + dz * u[1]) ** 2


@dataclass(frozen=True)
class Params:
    """One incarnation's drawn parameters."""

    wavelength: float
    heading: float  # radians
    phase: float
    target: float
    omega: float  # including wave_speed

    @property
    def k(self) -> float:
        return 2 * math.pi / self.wavelength

    @property
    def direction(self) -> np.ndarray:
        return np.array([math.cos(self.heading), math.sin(self.heading)])


def draw_params(cfg, r: np.ndarray) -> Params:
    """The parameters of one incarnation from its five uniform numbers ``r`` (module docs)."""
    lam = cfg.wavelength * (1.0 + cfg.wavelength_spread * (2 * r[0] - 1))
    if cfg.sea_state == "wind":
        a0 = wind_amplitude(cfg.wind_speed, cfg.wave_count, cfg.amplitude_spread)
    else:
        a0 = cfg.amplitude * lam / cfg.wavelength
    omega = float(omega_of(np.array([2 * math.pi / lam]), cfg.dispersion)[0]) * float(cfg.wave_speed)
    heading = math.radians(cfg.wind_direction + cfg.direction_spread * (2 * r[1] - 1))
    return Params(wavelength=lam, heading=heading,
                  phase=2 * math.pi * r[2], target=a0 * (1.0 + cfg.amplitude_spread * (2 * r[4] - 1)),
                  omega=omega)


@dataclass
class Epoch:
    """The waves' schedule under one set of base values (module docs: run-time changes).

    ``start[i]``: where wave i's slots begin (epoch 0: the end of the steady-state incarnation);
    ``cut[i]``: when the next epoch makes its current incarnation fade out (inf while none).
    """

    index: int
    cfg: object
    n: int
    fade: float
    life: np.ndarray
    start: np.ndarray
    cut: np.ndarray
    head: list | None = None  # epoch 0: the steady-state incarnations (Params)
    head_death: np.ndarray | None = None
    cache: dict = field(default_factory=dict)

    @property
    def period(self) -> np.ndarray:
        return 2 * self.fade + self.life


@dataclass(frozen=True)
class WaveState:
    """What one wave is at one time: its incarnation's key and parameters, amplitude and phase."""

    key: tuple
    params: Params
    amp: float
    state: int
    death: float
    breaking: bool


class WaveLifeCycle:
    """Wave parameters and their life cycle as a function of time (see the module docstring).

    Parameters
    ----------
    waves : the scene's ``[waves]`` section.
    limit_steepness : Gerstner: apply ``waves.steepness_mode`` (cap or break); SumSinus cannot fold.
    label : strategy name used in the notes.
    """

    def __init__(self, waves, *, limit_steepness: bool = False, label: str = "gerstner"):
        self.n = int(waves.wave_count)
        if self.n < 1:
            raise SceneError("needs at least one wave", key="waves.wave_count", value=waves.wave_count,
                             allowed="integers in [1, 64]")
        omega_of(np.ones(1), waves.dispersion)  # validate early
        self.limit_steepness = limit_steepness
        self.label = label
        self.cfg = waves
        rng = np.random.default_rng(int(waves.seed))
        r = np.stack([rng.random(DRAWS) for _ in range(self.n)])  # wave order, five draws each
        self._life_u = r[:, 3]  # each wave's life draw, kept through every epoch
        head = [draw_params(waves, r[i]) for i in range(self.n)]
        life = waves.lifetime * (0.5 + self._life_u)
        self.epochs = [Epoch(0, waves, self.n, float(waves.fade_time), life, np.full(self.n, np.nan),
                             np.full(self.n, np.inf), head=head, head_death=np.full(self.n, np.nan))]
        self.started = False
        self.t = 0.0
        self.frames = 0
        self.evaluations = 0  # incarnations drawn (closed form: independent of t; tests count them)
        self._anchor(0.0)  # provisional: the first advance anchors at its time
        self._evaluate(0.0)

    # ------------------------------------------------------------------ the schedule
    @property
    def _breaks(self) -> bool:
        return self.limit_steepness and self.cfg.steepness_mode == "break"

    def _anchor(self, t0: float) -> None:
        """Anchor epoch 0 at the application's clock; the steady state's folding waves break at once."""
        e = self.epochs[0]
        self.t0 = t0
        e.cache.clear()
        death = t0 + e.life
        if self._breaks:
            ka = np.array([p.k * p.target for p in e.head])
            D = np.stack([p.direction for p in e.head])
            alive = np.ones(e.n, bool)
            while alive.any():
                lam, share = fold_measure(np.where(alive, ka, 0.0), D)
                if lam <= FOLD:
                    break
                worst = int(np.argmax(np.where(alive, share, -1.0)))
                alive[worst] = False
                death[worst] = t0  # the breaking process: fade out from now
        e.head_death = death
        e.start = death + e.fade

    def _params(self, e: Epoch, i: int, j: int) -> Params:
        """Incarnation j >= 1 of wave i in epoch e (cached; its own seeded generator)."""
        key = ("p", i, j)
        p = e.cache.get(key)
        if p is None:
            r = np.random.default_rng([int(e.cfg.seed), e.index, i, j]).random(DRAWS)
            p = e.cache[key] = draw_params(e.cfg, r)
            self.evaluations += 1
            if len(e.cache) > 16 * (e.n + 8):
                e.cache.clear()
                e.cache[key] = p
        return p

    def _incarnation(self, e: Epoch, i: int, t: float) -> tuple[int, float]:
        """(slot j, time into the slot) of wave i at t in epoch e; j = 0 is epoch 0's steady state."""
        if e.head is not None and t < e.start[i]:
            return 0, t - self.t0
        j = int(math.floor((t - e.start[i]) / e.period[i])) + 1
        return j, t - e.start[i] - (j - 1) * e.period[i]

    def _target_at(self, e: Epoch, i: int, t: float) -> Params | None:
        """The parameters of wave i's incarnation at t (None before its first slot, or if not in e)."""
        if i >= e.n or (e.head is None and t < e.start[i]):
            return None
        j, _ = self._incarnation(e, i, t)
        return e.head[i] if j == 0 else self._params(e, i, j)

    def _breaking(self, e: Epoch, i: int, j: int, p: Params) -> bool:
        """Does incarnation j of wave i fold the set when fully faded in (module docs)?"""
        if not self._breaks or j == 0:
            return False
        key = ("b", i, j)
        b = e.cache.get(key)
        if b is None:
            t_in = e.start[i] + (j - 1) * e.period[i] + e.fade
            ps = [p] + [q for m in range(e.n) if m != i for q in (self._target_at(e, m, t_in),) if q]
            lam, _ = fold_measure(np.array([q.k * q.target for q in ps]), np.stack([q.direction for q in ps]))
            b = e.cache[key] = lam > FOLD
        return b

    def _in_epoch(self, e: Epoch, i: int, t: float) -> WaveState:
        """Wave i at time t by epoch e's schedule alone."""
        F = e.fade
        j, tau = self._incarnation(e, i, t)
        if j == 0:
            p, d = e.head[i], float(e.head_death[i])
            if t < d:
                return WaveState((e.index, i, 0), p, p.target, ALIVE, d, False)
            return WaveState((e.index, i, 0), p, max(p.target * (1 - (t - d) / F), 0.0), FADING_OUT, d,
                             d == self.t0 and self._breaks)
        p = self._params(e, i, j)
        brk = self._breaking(e, i, j, p)
        life = 0.0 if brk else float(e.life[i])
        d = t - tau + F + life
        if tau < F:
            return WaveState((e.index, i, j), p, p.target * tau / F, FADING_IN, d, brk)
        if tau < F + life:
            return WaveState((e.index, i, j), p, p.target, ALIVE, d, brk)
        if tau < 2 * F + life:
            return WaveState((e.index, i, j), p, p.target * (1 - (tau - F - life) / F), FADING_OUT, d, brk)
        return WaveState((e.index, i, j), p, 0.0, ABSENT, d, brk)

    def wave_at(self, i: int, t: float) -> WaveState | None:
        """Wave i at time t over all epochs (None where it has no incarnation: a wave removed or not yet
        begun after a change of ``wave_count``)."""
        for idx in range(len(self.epochs) - 1, -1, -1):
            e = self.epochs[idx]
            if i >= e.n or not (e.head is not None or t >= e.start[i]):
                continue
            if e.head is None and e.cut[i] < e.start[i]:
                continue  # changed again before this epoch's slots began: it never showed
            if t >= e.cut[i]:  # the next epoch cut this one: its incarnation at the cut fades out
                s = self._in_epoch(e, i, e.cut[i])
                if s.amp <= 0.0:
                    return None
                amp = s.amp - s.params.target * (t - e.cut[i]) / e.fade
                if amp <= 0.0:  # faded out: the next epoch's slots begin here (or the wave is gone)
                    return None
                return WaveState(s.key, s.params, amp, FADING_OUT, min(s.death, e.cut[i]), s.breaking)
            return self._in_epoch(e, i, t)
        return None

    def _evaluate(self, t: float) -> None:
        """Fill the per-wave arrays of time t (the closed form; a handful of operations per wave)."""
        waves = [self.wave_at(i, t) for i in range(self.width)]
        live = [w for w in waves if w is not None]
        if not live:  # every wave gone (not reachable: an epoch always has >= 1 wave); keep the last
            live = [self._in_epoch(self.epochs[-1], 0, t)]
        self._waves = live
        self.wavelength = np.array([w.params.wavelength for w in live])
        self.heading = np.array([w.params.heading for w in live])
        self.phase = np.array([w.params.phase for w in live])
        self.target = np.array([w.params.target for w in live])
        self._omega = np.array([w.params.omega for w in live])
        self.amp = np.array([w.amp for w in live])
        self.state = np.array([w.state for w in live], np.int8)
        self.death = np.array([w.death for w in live])
        self.breaking = np.array([w.breaking for w in live])
        self._update_scale()

    @property
    def width(self) -> int:
        """How many wave slots any epoch still uses (a change of wave_count fades the extra ones)."""
        return max(e.n for e in self.epochs)

    def _update_scale(self) -> None:
        """Cap mode: the uniform amplitude scale that keeps ``sum k a`` <= Q (Gerstner), of the current
        amplitudes (continuous in time; in the steady state those are the targets)."""
        ka = float(np.sum(self.k * self.amp))
        self.steepness_sum = ka
        q = float(self.cfg.steepness)
        self.scale = 1.0
        if self.limit_steepness and self.cfg.steepness_mode == "cap" and ka > q:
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
        """Angular frequencies (rad/s): the dispersion relation's times ``wave_speed``."""
        return self._omega

    @property
    def amplitude(self) -> np.ndarray:
        """Current amplitudes as drawn (after the steepness scale of cap mode)."""
        return self.amp * self.scale

    @property
    def fold(self) -> float:
        """``lambda_max`` of the current waves (> 1: the sum folds somewhere; module docs)."""
        return fold_measure(self.k * self.amplitude, self.direction)[0]

    @property
    def notes(self) -> tuple[str, ...]:
        """What the steepness mode did (for the Frame's notes and stderr)."""
        out = []
        if self.limited:
            out.append(f"{self.label}: steepness limit engaged: sum k*a of the drawn waves = "
                       f"{self.steepness_sum:.3f} > steepness {self.cfg.steepness:g}; amplitudes scaled by "
                       f"{self.scale:.3f} so that crests do not loop (Jacobian > 0)")
        up = np.flatnonzero(self.breaking & (self.amp > 0))
        if up.size:
            ka = self.k * self.amplitude
            out.append(f"{self.label}: breaking: wave(s) {', '.join(str(int(i)) for i in up)} (k*a "
                       f"{', '.join(f'{ka[i]:.3f}' for i in up)}) fold the sum (lambda_max of the drawn "
                       f"set {fold_measure(self.k * self.target, self.direction)[0]:.3f} > 1): fading out "
                       f"since t={min(float(self.death[i]) for i in up):.2f} s, the fold J <= 0 drawn as "
                       "foam")
        return tuple(out)

    @property
    def note(self) -> str:
        """The notes as one line (empty when the steepness mode did nothing)."""
        return "; ".join(self.notes)

    def summary(self) -> str:
        """The amplitudes actually drawn, one line (HUD)."""
        return (self.wave_set().describe()
                + (f" capped x{self.scale:.3f}" if self.limited else "")
                + (f" breaking {int(np.sum(self.breaking & (self.amp > 0)))}" if self.breaking.any() else ""))

    def wave_set(self) -> WaveSet:
        """The current waves, packed as the GPU gets them."""
        k, om = self.k, self.omega
        return WaveSet(k=k, amplitude=self.amplitude.copy(), phase=self.phase.copy(), omega=om.copy(),
                       direction=self.direction, speed=om / k)

    def fade_step(self, dt: float) -> np.ndarray:
        """Per-wave amplitude change of a frame of length ``dt``: ``target * dt / fade_time``."""
        return self.target * dt / self.cfg.fade_time

    # ------------------------------------------------------------------ the per-frame update
    def advance(self, t: float, dt: float) -> None:
        """The life cycle at time ``t`` (``dt``, the frame length, is checked; the state is a function
        of t: no stepping)."""
        if not (math.isfinite(t) and math.isfinite(dt)) or dt < 0:
            raise SceneError("advance needs a finite time and a frame step >= 0", key="time.dt",
                             value=(t, dt), allowed="finite t, dt >= 0")
        if not self.started:
            self._anchor(t)
            self.started = True
        self.t = t
        self.frames += 1
        self._prune(t)
        self._evaluate(t)

    def retarget(self, waves, t: float) -> None:
        """New base values at time ``t`` (a run-time change): a new epoch (module docs)."""
        if not self.started:
            self.advance(t, 0.0)
        old = self.epochs[-1]
        n = int(waves.wave_count)
        omega_of(np.ones(1), waves.dispersion)
        F = float(waves.fade_time)
        cut = t + np.arange(self.width) * F / max(n, 1)
        start = np.full(n, t)
        for i in range(self.width):
            s = self.wave_at(i, float(cut[i]))
            if s is not None and s.amp > 0:  # fades from its amplitude at the cut at its own rate
                end = cut[i] + s.amp / s.params.target * self._epoch_of(s).fade
            else:
                end = cut[i]
            if i < n:
                start[i] = end
        for e in self.epochs:
            e.cut = np.minimum(e.cut, np.pad(cut, (0, max(0, e.n - len(cut))), constant_values=np.inf)[: e.n])
        life = waves.lifetime * (0.5 + np.resize(self._life_u, n))
        self.epochs.append(Epoch(old.index + 1, waves, n, F, life, start, np.full(n, np.inf)))
        self.cfg = waves
        self._prune(t)
        self._evaluate(self.t)

    def _epoch_of(self, s: WaveState) -> Epoch:
        return next(e for e in self.epochs if e.index == s.key[0])

    def _prune(self, t: float) -> None:
        """Drop epochs nothing can see any more (every wave of the next epoch begun; a checkpoint)."""
        while (len(self.epochs) > 1 and np.all(self.epochs[1].start <= t)
               and np.all(self.epochs[0].cut + self.epochs[0].fade <= t)):
            self.epochs.pop(0)
