"""The base of the strategies whose waves have a life cycle: SumSinus, Gerstner, GerstnerPerlin.

Imports go one way: :mod:`.base` (the interface) <- :mod:`.lifecycle` (the waves' life cycle) <- this
module (the strategy that owns one) <- the strategies.
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from .base import WaveSet, WaveStrategy
from .lifecycle import WaveLifeCycle


class LifeCycleStrategy(WaveStrategy):
    """A strategy whose waves are a :class:`realtime.waves.lifecycle.WaveLifeCycle` (SumSinus, Gerstner,
    GerstnerPerlin): the life cycle, ``max_amp`` = sum of the current amplitudes, the steepness notes."""

    limit_steepness: ClassVar[bool] = False  # Gerstner: waves.steepness_mode (cap or break) applies
    moves_horizontally: ClassVar[bool] = False  # Gerstner: |x - x0|, |z - z0| <= sum a_i

    def __init__(self, waves, *, dtype=np.float32):
        self.dtype = np.dtype(dtype)
        self.cfg = waves
        self.life = WaveLifeCycle(waves, limit_steepness=self.limit_steepness, label=self.name)

    def advance(self, t: float, dt: float) -> None:
        self.life.advance(t, dt)

    @property
    def max_amp(self) -> float:
        return float(np.sum(self.life.amplitude))  # |y| <= sum a_i

    @property
    def horizontal_offset(self) -> float:
        return float(np.sum(self.life.amplitude)) if self.moves_horizontally else 0.0

    def retarget(self, waves, t: float) -> None:
        """New ``[waves]`` values at time ``t``, entering through the life cycle (waves fade to them)."""
        self.cfg = waves
        self.life.retarget(waves, t)

    @property
    def limited(self) -> bool:
        """True when the steepness cap scaled the amplitudes down."""
        return self.life.limited

    @property
    def notes(self) -> tuple[str, ...]:
        return self.life.notes

    def summary(self) -> str:
        return self.life.summary()

    def wave_set(self) -> WaveSet:
        return self.life.wave_set()
