"""The five water strategies of spec §2, the spectral FFT ocean (``spectrum``), and their registry.

``STRATEGIES`` maps the names of :data:`realtime.scene.STRATEGIES` to classes;
``make_strategy(name, scene.waves)`` builds one. All share :class:`base.WaveStrategy`; SumSinus,
Gerstner and GerstnerPerlin derive from :class:`lifecycle_strategy.LifeCycleStrategy`, which owns a
:class:`lifecycle.WaveLifeCycle`. Imports go one way: ``base`` <- ``lifecycle`` <- ``lifecycle_strategy``
<- the strategies <- this registry.

Decisions (details in the modules):

- arrays are float32 on the per-frame path (``dtype=np.float64`` on request; the GerstnerPerlin
  shader twin is always float32); wave phases are reduced mod 2 pi in float64 first;
- the life cycle (:mod:`.lifecycle`) starts in steady state and anchors its death times at the
  first ``advance``: a strategy switched to at time t neither fades in from zero nor jumps;
- Gerstner caps ``sum k a`` at ``steepness`` (J >= 1 - Q > 0, no loops) and says so in ``notes``;
- PerlinNoise normals come from the analytic noise gradient; ``max_amp`` is a proven bound.
"""

from __future__ import annotations

import numpy as np

from realtime.errors import SceneError

from .base import G, Surface, WaveSet, WaveStrategy
from .flat import FlatWater
from .gerstner import Gerstner
from .gerstner_perlin import GerstnerPerlin
from .perlin import PerlinNoise
from .sines import SumSinus
from .spectrum import SpectralOcean

STRATEGIES: dict[str, type[WaveStrategy]] = {
    cls.name: cls for cls in (FlatWater, PerlinNoise, SumSinus, Gerstner, GerstnerPerlin, SpectralOcean)
}


def make_strategy(name: str, waves, *, dtype=np.float32) -> WaveStrategy:
    """Build the strategy ``name`` for the ``[waves]`` section ``waves``.

    Parameters
    ----------
    name : one of ``STRATEGIES``.
    waves : the scene's ``[waves]`` section (``realtime.scene.Waves``).
    dtype : float32 (per-frame path, default) or float64 (tests, analysis).

    Raises
    ------
    SceneError
        Unknown name (the message lists the names).
    """
    try:
        cls = STRATEGIES[name]
    except (KeyError, TypeError):
        raise SceneError("unknown wave strategy", key="waves.strategy", value=name,
                         allowed=" | ".join(STRATEGIES)) from None
    return cls(waves, dtype=dtype)


__all__ = ["G", "STRATEGIES", "Surface", "WaveSet", "WaveStrategy", "make_strategy", "FlatWater",
           "PerlinNoise", "SumSinus", "Gerstner", "GerstnerPerlin", "SpectralOcean"]
