"""The water-strategy interface (spec §2): one update per frame, switchable at run time.

A strategy owns its wave parameters and their life cycle; the clock is the application's, so switching
strategies never jumps in time. ``surface`` is pure numpy and is what the Frame holds; for
GerstnerPerlin it is the twin of the vertex shader.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

G = 9.81  # gravity (m/s^2)


@dataclass(frozen=True, eq=False)
class Surface:
    """The displaced surface at the grid points (all arrays (N, ...), in the strategy's dtype:
    float32 on the per-frame path, float64 when the strategy was made with ``dtype=np.float64``).

    ``binormals`` is dP/dx0 and ``tangents`` dP/dz0 (spec §2.4: B and T), ``normals = T x B``
    normalised (points up). ``jacobian`` is the determinant of the horizontal map (x0, z0) -> (x, z):
    1 for height fields, < 0 where a Gerstner crest folds over (foam by folding).
    """

    positions: np.ndarray
    normals: np.ndarray
    tangents: np.ndarray
    binormals: np.ndarray
    jacobian: np.ndarray


@dataclass(frozen=True, eq=False)
class WaveSet:
    """Per-wave parameters of the sum-of-waves strategies, as the GPU gets them (arrays of length n).

    ``omega`` is the angular frequency used in ``theta = k D.(x, z) - omega t + phase``.
    """

    k: np.ndarray
    amplitude: np.ndarray
    phase: np.ndarray
    omega: np.ndarray
    direction: np.ndarray  # (n, 2): (x, z) unit vectors
    speed: np.ndarray  # phase speed c = omega / k

    def __len__(self) -> int:
        return len(self.k)

    def describe(self) -> str:
        """The amplitudes as drawn, one line: ``drawn: n waves a lo-hi m (sum) sum k*a q``."""
        a = np.asarray(self.amplitude, np.float64)
        return (f"drawn: {len(a)} waves a {a.min():.3g}-{a.max():.3g} m (sum {a.sum():.3g}) "
                f"sum k*a {float(np.sum(self.k * a)):.3g}")

    def kapf(self) -> np.ndarray:
        """(n, 4) float32: (k, amplitude, phase, omega) — the thesis' packed ``kapf`` uniform."""
        return np.stack([self.k, self.amplitude, self.phase, self.omega], -1).astype(np.float32)

    def dirspeed(self) -> np.ndarray:
        """(n, 4) float32: (D.x, 0, D.z, c) — the thesis' packed ``dirspeed`` uniform."""
        d = self.direction
        return np.stack([d[:, 0], np.zeros(len(d)), d[:, 1], self.speed], -1).astype(np.float32)


class WaveStrategy(ABC):
    """Base of the five strategies. Subclasses register themselves by ``name``."""

    name: ClassVar[str]
    label: ClassVar[str]
    gpu_displacement: ClassVar[bool] = False  # True: the vertex shader displaces (GerstnerPerlin)

    @abstractmethod
    def advance(self, t: float, dt: float) -> None:
        """Run the life cycle up to time ``t`` (one frame of length ``dt``)."""

    @abstractmethod
    def surface(self, x0: np.ndarray, z0: np.ndarray, t: float) -> Surface:
        """Displace the rest points (x0, z0) at time ``t`` (vectorised, no per-vertex loops)."""

    @property
    @abstractmethod
    def max_amp(self) -> float:
        """Bound on |y| of the surface (the mesh's vertical safety band)."""

    @property
    def horizontal_offset(self) -> float:
        """Bound on the horizontal displacement (the mesh's safety offset); 0 for height fields."""
        return 0.0

    @property
    def notes(self) -> tuple[str, ...]:
        """Sentences the Frame carries about what the strategy did (e.g. a steepness limit)."""
        return ()

    def summary(self) -> str:
        """The amplitudes actually drawn, one line for the HUD (empty without discrete waves)."""
        return ""

    def wave_set(self) -> WaveSet | None:
        """Current per-wave parameters (None for strategies without discrete waves)."""
        return None

    def normal_map(self, t: float) -> np.ndarray | None:
        """The bump normal map (S, S, 3) float32 packed to [0, 1], or None."""
        return None
