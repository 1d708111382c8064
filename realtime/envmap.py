"""Environment maps: one float32 equirect array (H, W, 3), Y up, row 0 = zenith, in Mitsuba's mapping.

Mapping (recipes §2, Mitsuba ``envmap``): for a local direction v,
``u = atan2(v.x, -v.z) / 2pi`` (wrapped), ``v = acos(v.y) / pi``; column j sits at ``u = (j + .5) / W``
and row i at ``v = i / (H - 1)`` (rows lie on the poles). The image centre looks along +Z.
A rotation about +Y by ``rotation`` degrees is the sky's ``to_world``.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import EnvMapError


@dataclass(frozen=True, eq=False)
class EnvMap:
    """An equirect sky. ``data`` is float32 (H, W, 3), finite and >= 0; ``rotation`` in degrees about +Y."""

    data: np.ndarray
    rotation: float = 0.0
    source: str = ""
    notes: tuple[str, ...] = ()
    # the channel values clipped to 0 on loading, as rows of (row, column, channel, value < 0), already
    # times the scale; None when unknown (an EnvMap built straight from an array)
    negatives: np.ndarray | None = None

    @property
    def to_world(self) -> np.ndarray:
        """3x3 rotation local -> world (about +Y, right-handed, as ``ScalarTransform4f().rotate``)."""
        a = np.radians(self.rotation)
        c, s = np.cos(a), np.sin(a)
        return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])

    def lookup(self, d: np.ndarray) -> np.ndarray:
        """Bilinear radiance for world directions ``d`` (..., 3), exactly as Mitsuba's envmap."""
        return env_lookup(self.data, d, self.to_world)

    @property
    def shape(self):
        return self.data.shape


def env_lookup(env: np.ndarray, d: np.ndarray, R: np.ndarray | None = None) -> np.ndarray:
    """Numpy twin of Mitsuba's ``envmap.eval`` (bilinear, u wraps, v clamps); ``R`` = to_world."""
    d = np.asarray(d, np.float64)
    if R is not None:
        d = d @ R  # local = R^T d
    H, W = env.shape[:2]
    d = d / np.linalg.norm(d, axis=-1, keepdims=True)
    u = (np.arctan2(d[..., 0], -d[..., 2]) / (2 * np.pi)) % 1.0
    v = np.arccos(np.clip(d[..., 1], -1.0, 1.0)) / np.pi
    x = u * W - 0.5
    y = v * (H - 1)  # Mitsuba: rows on the poles
    x0 = np.floor(x).astype(np.int64)
    y0 = np.floor(y).astype(np.int64)
    fx = (x - x0)[..., None]
    fy = (y - y0)[..., None]
    xa, xb = x0 % W, (x0 + 1) % W
    ya, yb = np.clip(y0, 0, H - 1), np.clip(y0 + 1, 0, H - 1)
    e = env.astype(np.float64)
    return ((1 - fx) * (1 - fy) * e[ya, xa] + fx * (1 - fy) * e[ya, xb]
            + (1 - fx) * fy * e[yb, xa] + fx * fy * e[yb, xb])


def direction_of_texel(H: int, W: int) -> np.ndarray:
    """World (unrotated) direction of each texel centre in Mitsuba's placement, (H, W, 3)."""
    u = (np.arange(W) + 0.5) / W
    v = np.arange(H) / (H - 1)
    U, V = np.meshgrid(u, v)
    phi, th = 2 * np.pi * U, np.pi * V
    return np.stack([np.sin(th) * np.sin(phi), np.cos(th), -np.sin(th) * np.cos(phi)], -1)


def validate_env(data: np.ndarray, source: str = "<array>", clamp: float = 65504.0,
                 scale: float = 1.0) -> tuple[np.ndarray, tuple[str, ...]]:
    """Check an HDR array; clip negatives and values above ``clamp`` (with notes), reject NaN/inf.

    Raises
    ------
    EnvMapError
        Wrong shape, too small, NaN or infinite pixels.
    """
    data, notes, _ = validate_env_keeping_negatives(data, source, clamp, scale)
    return data, notes


def validate_env_keeping_negatives(data: np.ndarray, source: str = "<array>", clamp: float = 65504.0,
                                   scale: float = 1.0) -> tuple[np.ndarray, tuple[str, ...], np.ndarray]:
    """:func:`validate_env`, also returning the clipped negatives as (row, column, channel, value) rows
    (times ``scale``): what the clipping added is then known (:func:`realtime.sun.clipping_energy`)."""
    a = np.asarray(data)
    if a.ndim == 2:
        a = np.repeat(a[..., None], 3, axis=-1)
    if a.ndim != 3 or a.shape[2] not in (1, 3, 4):
        raise EnvMapError(f"{source}: expected an (H, W, 3) RGB image, got shape {a.shape}")
    if a.shape[2] == 1:
        a = np.repeat(a, 3, axis=-1)
    a = a[..., :3].astype(np.float32)
    H, W = a.shape[:2]
    if H < 2 or W < 2:
        raise EnvMapError(f"{source}: environment map of {W}x{H} is too small; need at least 2x2")
    notes = []
    bad = ~np.isfinite(a)
    if bad.any():
        ys, xs = np.nonzero(bad.any(-1))
        raise EnvMapError(f"{source}: {int(bad.sum())} NaN or infinite channel values (first at row "
                          f"{ys[0]}, column {xs[0]}); an HDR sky must be finite")
    neg = a < 0
    ys, xs, cs = np.nonzero(neg)
    negatives = np.stack([ys, xs, cs, a[ys, xs, cs].astype(np.float64) * scale], -1).reshape(-1, 4)
    if neg.any():
        neg_note = f"{int(neg.sum())} negative channel values (min {float(a.min()):.4g}) clipped to 0"
        notes.append(neg_note)
        a = np.maximum(a, 0.0)
    big = a > clamp
    if big.any():
        notes.append(f"{int(big.sum())} channel values above {clamp:g} (max {float(a.max()):.4g}) clipped")
        a = np.minimum(a, np.float32(clamp))
    if scale != 1.0:
        a = a * np.float32(scale)
    a = np.ascontiguousarray(a, dtype=np.float32)
    if len(negatives):
        pct = ", ".join(f"{x:.3g}%" for x in clipping_percent(a, negatives))
        notes[notes.index(neg_note)] = (f"{neg_note}: the clipping adds {pct} of the map's radiant power "
                                        "(R, G, B)")
    return a, tuple(notes), negatives


def load_env(path: str | Path, *, rotation: float = 0.0, clamp: float = 65504.0, scale: float = 1.0,
             quiet: bool = False) -> EnvMap:
    """Read an equirect HDR EXR (RGB) as an :class:`EnvMap`; corrections are reported as warnings."""
    from .exr import read_exr

    p = Path(path)
    layers = read_exr(p).layers
    rgb = layers.get("RGB", layers.get("RGBA"))
    if rgb is None:
        raise EnvMapError(f"{p}: no RGB channels in the EXR (has: {', '.join(layers) or 'none'})")
    data, notes, negatives = validate_env_keeping_negatives(rgb, str(p), clamp=clamp, scale=scale)
    if notes and not quiet:
        for n in notes:
            warnings.warn(f"{p}: {n}", stacklevel=2)
    return EnvMap(data, float(rotation), str(p), notes, negatives)


def env_from_scene(scene, quiet: bool = True) -> EnvMap:
    e = scene.environment
    return load_env(scene.env_path, rotation=e.rotation, clamp=e.clamp, scale=e.scale, quiet=quiet)


def constant_env(rgb=(1.0, 1.0, 1.0), size=(8, 4)) -> EnvMap:
    """A uniform sky of radiance ``rgb`` (for analytic tests: flat sea under a constant sky)."""
    W, H = size
    return EnvMap(np.broadcast_to(np.asarray(rgb, np.float32), (H, W, 3)).copy(), 0.0, "constant")


def smooth_env(size=(256, 128)) -> EnvMap:
    """A smooth analytic sky (texel = 0.5 + 0.5 d) whose lookups test the mapping, not the filtering."""
    W, H = size
    return EnvMap((0.5 + 0.5 * direction_of_texel(H, W)).astype(np.float32), 0.0, "smooth")


def texel_solid_angle(H: int, W: int) -> np.ndarray:
    """Solid angle (sr) that each texel of a row carries in Mitsuba's bilinear map, shape (H,).

    The lookup interpolates between rows placed at theta_i = i dt (dt = pi / (H - 1), poles included),
    so texel i weighs the sphere with its tent function: (2 pi / W) times the integral of the tent
    times sin(theta) d theta, i.e. sin(theta_i) 2 (1 - cos dt) / dt inside and 1 - sin(dt) / dt on
    the pole rows. The tents partition unity, so the weights sum to exactly 4 pi, and
    ``sum L w`` is the exact integral of the radiance field Mitsuba's ``envmap`` sees.
    """
    dt = np.pi / (H - 1)
    w = np.sin(np.arange(H) * dt) * 2.0 * (1.0 - np.cos(dt)) / dt
    w[0] = w[-1] = 1.0 - np.sin(dt) / dt
    return w * (2.0 * np.pi / W)


def radiant_power(data: np.ndarray) -> np.ndarray:
    """The map's radiant power: the integral of its radiance over the sphere, per channel, ``sum L w``
    (radiance units times sr), float64 (3,)."""
    a = np.asarray(data, np.float64)
    return np.einsum("hwc,h->c", a, texel_solid_angle(*a.shape[:2]))


def clipping_percent(data: np.ndarray, negatives: np.ndarray | None) -> np.ndarray:
    """What clipping ``negatives`` ((row, column, channel, value < 0) rows) to 0 added to ``data`` (the
    clipped map), per channel, in % of its radiant power (:func:`radiant_power`); zeros without any."""
    out = np.zeros(3)
    if negatives is None or not len(negatives):
        return out
    H, W = data.shape[:2]
    w = texel_solid_angle(H, W)[negatives[:, 0].astype(int)]
    np.add.at(out, negatives[:, 2].astype(int), -negatives[:, 3] * w)
    p = radiant_power(data)
    return np.where(p > 0, 100.0 * out / np.where(p > 0, p, 1.0), 0.0)
