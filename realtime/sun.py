"""The sun of an equirect sky: found, measured, flagged, and separated from the map.

Both renderers need the sun's direction (the real-time Phong glint, the twin's emitters), so it is
taken from the sky itself (``sun.direction = "auto"``) instead of being typed in by hand. The rule,
each constant declared once below:

1. Per texel the luminance Y = 0.2126 R + 0.7152 G + 0.0722 B (Rec.709) and the solid angle w of
   Mitsuba's bilinear map (:func:`realtime.envmap.texel_solid_angle`; sum w = 4 pi).
2. The sky level b: the w-weighted median of Y over the upper hemisphere (a sun, clouds or a dark
   ground do not move a median).
3. The peak: the texel of largest Y. A *clear sun* needs Y_peak >= :data:`SUN_CONTRAST` b.
4. The core: the peak's connected component of the texels with Y > T, T = sqrt(Y_peak b) (the
   geometric middle of sky and peak, so the rule does not depend on the map's scale), with
   8-neighbours, across the longitude seam, and every texel of a pole row joined (a pole row is one
   direction). A core wider than a cap of :data:`MAX_SUN_RADIUS_DEG` is not a sun (a bright cloud, an
   overcast sky): then there is *no clear sun* and none is invented.
5. The region: every texel within :data:`MARGIN_TEXELS` row spacings (an angle, measured on the
   sphere) of the core: the anti-aliased rim and the lobes a resampling filter leaves around a bright
   disk. The ring: the next :data:`RING_TEXELS` row spacings; its per-channel median f is the sky the
   sun hides (the fill).
6. Power E_c = sum_region (L_c - f_c) w per channel: exactly what the region adds to the map's radiant
   power over the sky. Direction: the mean of the texel directions weighted by max(Y - Y_f, 0) w,
   normalised, rotated by the map's ``to_world``. Solid angle: Omega = E_Y / Y_top, Y_top the median
   of Y - Y_f over the core texels at least half as bright as the peak: the disk of the sun's level
   that carries the same power (exact for a uniform disk, robust to noise on it; for a sun the map
   does not resolve, the size of its blur). Radiance L = E / Omega, colour = L / max(L).

Flags of a non-physical sun: ``one_channel`` (two channels below :data:`ONE_CHANNEL_RATIO` of the
third), ``ringing`` (negative texels, clipped to 0 on loading, within :data:`RINGING_TEXELS` row
spacings of the region: the negative lobes of a resampling filter), ``unresolved`` (Omega below
:data:`UNRESOLVED_TEXELS` texels: the disk's size is the map's resolution, not the sun's).

:func:`separate_sun` gives the map with the region set to the fill and the power it removed, which
the physical twin puts into an analytic emitter (:mod:`ocean_ref.twin.physical`).
"""

from __future__ import annotations

import math
import weakref
from dataclasses import dataclass

import numpy as np

from .envmap import EnvMap, clipping_percent, texel_solid_angle

LUMINANCE = np.array([0.2126, 0.7152, 0.0722])  # Rec.709 / sRGB primaries, D65
SUN_CONTRAST = 20.0  # peak luminance / sky level needed for a clear sun
MAX_SUN_RADIUS_DEG = 10.0  # a core wider than this cap (equal area) is a cloud, not a sun
MARGIN_TEXELS = 2.0  # region = core grown by this many row spacings (rim + filter lobes)
RING_TEXELS = 2.0  # the ring beyond the region that gives the fill
RINGING_TEXELS = 8.0  # negative texels this close to the region count as the sun's ringing
ONE_CHANNEL_RATIO = 0.02  # a sun whose second channel is below this share of the first is one-channel
UNRESOLVED_TEXELS = 8.0  # a disk below this many texels (radius 1.6) is not resolved by the map
MISMATCH_DEG = 1.0  # a hand-set sun direction further than this from the sky's sun gets a warning


@dataclass(frozen=True, eq=False)
class SkySun:
    """The sun found in a sky (see the module docs for the rule); ``found`` False: no clear sun.

    ``direction`` is a world unit vector (the map's rotation applied); ``power`` (3,) the per-channel
    integral of (L - fill) over ``region`` (H, W) bool; ``solid_angle`` (sr), ``radiance`` (3,) and
    ``colour`` (3,, max 1) describe the equivalent uniform disk; ``angular_radius`` (deg) is its radius.
    """

    found: bool
    reason: str = ""  # why there is no clear sun
    direction: np.ndarray | None = None
    solid_angle: float = 0.0
    radiance: np.ndarray | None = None
    colour: np.ndarray | None = None
    power: np.ndarray | None = None
    fill: np.ndarray | None = None
    region: np.ndarray | None = None
    contrast: float = 0.0  # Y_peak / sky level
    sky_level: float = 0.0
    flags: tuple[str, ...] = ()
    notes: tuple[str, ...] = ()
    clipping_percent: np.ndarray | None = None  # what clipping the map's negatives added, % per channel

    @property
    def angular_radius(self) -> float:
        """Radius (degrees) of the cap of ``solid_angle``: Omega = 2 pi (1 - cos r)."""
        return math.degrees(math.acos(max(-1.0, 1.0 - self.solid_angle / (2.0 * math.pi))))

    @property
    def separable(self) -> bool:
        """Whether an emitter can carry this sun: found, positive power in every channel, not one-channel."""
        return bool(self.found and "one_channel" not in self.flags and np.all(self.power > 0))


@dataclass(frozen=True)
class SunEmitter:
    """The analytic sun of a separated sky: a uniform disk of ``solid_angle`` about ``direction``
    whose radiance ``radiance`` carries ``power`` (= radiance * solid_angle)."""

    direction: np.ndarray
    solid_angle: float
    radiance: np.ndarray
    power: np.ndarray


# ----------------------------------------------------------------------------------------------------
def _luminance(a: np.ndarray) -> np.ndarray:
    return np.asarray(a, np.float64) @ LUMINANCE


def _row_theta(H: int) -> np.ndarray:
    return np.arange(H) * (np.pi / (H - 1))


def _dirs(H: int, W: int, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
    """Local unit directions of texels (rows[k], cols[k]) in Mitsuba's placement (envmap module docs)."""
    th = rows * (np.pi / (H - 1))
    ph = 2.0 * np.pi * (cols + 0.5) / W
    return np.stack([np.sin(th) * np.sin(ph), np.cos(th), -np.sin(th) * np.cos(ph)], -1)


def _weighted_median(x: np.ndarray, w: np.ndarray) -> float:
    o = np.argsort(x, kind="stable")
    c = np.cumsum(w[o])
    return float(x[o][np.searchsorted(c, 0.5 * c[-1])]) if c[-1] > 0 else 0.0


def _component(mask: np.ndarray, seed: tuple[int, int]) -> np.ndarray:
    """The connected component of ``mask`` holding ``seed``: 8-neighbours, the longitude seam wraps,
    and all texels of a pole row are one direction."""
    from scipy import ndimage
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    lab, n = ndimage.label(mask, structure=np.ones((3, 3), bool))
    if lab[seed] == 0:
        return np.zeros_like(mask)
    pairs = []
    first, last = lab[:, 0], lab[:, -1]
    for dy in (-1, 0, 1):  # the seam: column W-1 touches column 0 in rows i-1, i, i+1
        a = first[max(0, dy):len(first) + min(0, dy)]
        b = last[max(0, -dy):len(last) + min(0, -dy)]
        pairs.append(np.stack([a, b], -1))
    for row in (lab[0], lab[-1]):  # a pole row is one point
        ids = np.unique(row[row > 0])
        if len(ids) > 1:
            pairs.append(np.stack([ids[:-1], ids[1:]], -1))
    p = np.concatenate(pairs) if pairs else np.zeros((0, 2), int)
    p = p[(p[:, 0] > 0) & (p[:, 1] > 0)]
    g = coo_matrix((np.ones(len(p)), (p[:, 0], p[:, 1])), shape=(n + 1, n + 1))
    _, comp = connected_components(g, directed=False)
    return (lab > 0) & (comp[lab] == comp[lab[seed]])


def _cap_texels(H: int, W: int, centre: np.ndarray, radius: float) -> tuple[np.ndarray, np.ndarray]:
    """(rows, cols) of every texel whose centre may lie within ``radius`` (rad) of the local unit
    vector ``centre``: a band of rows, and of columns unless the cap reaches a pole."""
    th_c = math.acos(max(-1.0, min(1.0, float(centre[1]))))
    ph_c = math.atan2(centre[0], -centre[2]) % (2 * math.pi)
    dt = math.pi / (H - 1)
    r0 = max(0, math.floor((th_c - radius) / dt))
    r1 = min(H - 1, math.ceil((th_c + radius) / dt))
    rows = np.arange(r0, r1 + 1)
    if th_c - radius <= 0.0 or th_c + radius >= math.pi or radius >= math.pi / 2:
        cols = np.arange(W)
    else:
        half = math.asin(min(1.0, math.sin(radius) / math.sin(th_c))) + 2 * math.pi / W
        c0 = math.floor((ph_c - half) / (2 * math.pi) * W - 0.5)
        c1 = math.ceil((ph_c + half) / (2 * math.pi) * W - 0.5)
        cols = np.unique(np.arange(c0, c1 + 1) % W)
    R, C = np.meshgrid(rows, cols, indexing="ij")
    return R.ravel(), C.ravel()


def _angle_to_set(points: np.ndarray, ref: np.ndarray) -> np.ndarray:
    """Angle (rad) from each of ``points`` (N, 3) to the nearest of ``ref`` (M, 3), unit vectors."""
    from scipy.spatial import cKDTree

    chord, _ = cKDTree(ref).query(points, k=1)
    return 2.0 * np.arcsin(np.clip(chord / 2.0, 0.0, 1.0))


def find_sun(env: EnvMap) -> SkySun:
    """Find, measure and flag the sun of ``env`` by the rule of the module docs.

    Parameters
    ----------
    env : realtime.envmap.EnvMap
        The sky (its ``rotation`` turns the found direction into the world; its ``negatives``, when
        known, give the ringing flag and the clipping energy).

    Returns
    -------
    SkySun
        ``found`` False with a ``reason`` when the sky has no clear sun.
    """
    data = np.asarray(env.data)
    H, W = data.shape[:2]
    w_row = texel_solid_angle(H, W)
    clip = clipping_energy(env)
    Y = _luminance(data)
    upper = _row_theta(H) <= math.pi / 2
    Yu = Y[upper].ravel()
    wu = np.repeat(w_row[upper], W)
    b = _weighted_median(Yu, wu)
    peak = np.unravel_index(int(np.argmax(Y)), Y.shape)
    y_peak = float(Y[peak])
    if not y_peak > 0.0:
        return SkySun(False, "the sky is black", clipping_percent=clip)
    contrast = y_peak / b if b > 0 else math.inf
    if contrast < SUN_CONTRAST:
        return SkySun(False, f"the brightest texel is only {contrast:.3g}x the sky's median (a clear sun "
                      f"needs {SUN_CONTRAST:g}x)", contrast=contrast, sky_level=b, clipping_percent=clip)
    T = math.sqrt(y_peak * max(b, y_peak * 1e-8))
    core = _component(Y > T, peak)
    cr, cc = np.nonzero(core)
    omega_core = float(w_row[cr].sum())
    r_core = math.degrees(math.acos(max(-1.0, 1.0 - omega_core / (2 * math.pi))))
    if r_core > MAX_SUN_RADIUS_DEG:
        return SkySun(False, f"the bright region about the peak spans a cap of {r_core:.3g} deg radius "
                      f"(a sun is below {MAX_SUN_RADIUS_DEG:g} deg): a cloud or an overcast sky",
                      contrast=contrast, sky_level=b, clipping_percent=clip)
    dt = math.pi / (H - 1)
    core_d = _dirs(H, W, cr, cc)
    centre = (core_d * (Y[cr, cc] * w_row[cr])[:, None]).sum(0)
    centre /= np.linalg.norm(centre)
    extent = float(np.max(np.arccos(np.clip(core_d @ centre, -1.0, 1.0))))
    margin, ring = MARGIN_TEXELS * dt, RING_TEXELS * dt
    rows, cols = _cap_texels(H, W, centre, extent + margin + ring + dt)
    ang = _angle_to_set(_dirs(H, W, rows, cols), core_d)
    in_reg = ang <= margin
    in_ring = (ang > margin) & (ang <= margin + ring)
    rr, rc = rows[in_reg], cols[in_reg]
    region = np.zeros((H, W), bool)
    region[rr, rc] = True
    region |= core
    rr, rc = np.nonzero(region)
    ring_px = data[rows[in_ring], cols[in_ring]].astype(np.float64)
    if not len(ring_px):  # a map too coarse for a ring: the sky's median colour
        ring_px = data[upper].reshape(-1, 3).astype(np.float64)
    fill = np.median(ring_px, axis=0)
    excess = data[rr, rc].astype(np.float64) - fill
    w = w_row[rr]
    power = (excess * w[:, None]).sum(0)
    if not float(power @ LUMINANCE) > 0.0:
        return SkySun(False, "the peak is no brighter than the sky around it", contrast=contrast,
                      sky_level=b, clipping_percent=clip)
    ey = np.maximum(excess @ LUMINANCE, 0.0) * w
    local = (_dirs(H, W, rr, rc) * ey[:, None]).sum(0)
    local /= np.linalg.norm(local)
    direction = env.to_world @ local
    y_fill = float(fill @ LUMINANCE)
    top = Y[cr, cc] - y_fill
    top = float(np.median(top[top >= 0.5 * top.max()]))  # the disk's level, robust to noise
    omega = float(power @ LUMINANCE) / max(top, 1e-30)
    radiance = power / omega
    colour = radiance / max(float(np.max(radiance)), 1e-30)
    flags, notes = [], []
    srt = np.sort(power)[::-1]
    if srt[1] <= ONE_CHANNEL_RATIO * srt[0]:
        flags.append("one_channel")
        notes.append(f"the sky's sun is non-physical: its power is in one channel only (R, G, B = "
                     f"{_fmt(power)}); it is not separated into an emitter")
    neg = env.negatives
    if neg is not None and len(neg):
        nd = _dirs(H, W, neg[:, 0], neg[:, 1])
        near = _angle_to_set(nd, _dirs(H, W, rr, rc)) <= RINGING_TEXELS * dt
        if near.any():
            flags.append("ringing")
            notes.append(f"the sky's sun rings: {int(near.sum())} of the negative channel values lie within "
                         f"{math.degrees(RINGING_TEXELS * dt):.2g} deg of it (min {neg[near, 3].min():.4g}), "
                         f"the negative lobes of a resampling filter")
    texel = float(w_row[peak[0]])
    if omega < UNRESOLVED_TEXELS * texel:
        flags.append("unresolved")
        notes.append(f"the map does not resolve the sun's disk: its equivalent solid angle {omega:.3g} sr "
                     f"is {omega / texel:.2g} texels, the blur of the map (an upper bound of the sun's)")
    return SkySun(True, "", direction=direction, solid_angle=omega, radiance=radiance, colour=colour,
                  power=power, fill=fill, region=region, contrast=contrast, sky_level=b,
                  flags=tuple(flags), notes=tuple(notes), clipping_percent=clip)


def _fmt(v, unit: str = "") -> str:
    return ", ".join(f"{x:.3g}{unit}" for x in np.asarray(v, np.float64))


def clipping_energy(env: EnvMap) -> np.ndarray:
    """What clipping the map's negative channel values to 0 added, per channel, in % of the (clipped)
    map's radiant power (:func:`realtime.envmap.clipping_percent`); zeros when nothing was clipped or
    the negatives are unknown."""
    return clipping_percent(env.data, env.negatives)


_CACHE: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def sun_of(env: EnvMap) -> SkySun:
    """:func:`find_sun`, computed once per EnvMap object (the Frames of a sequence share their sky)."""
    s = _CACHE.get(env)
    if s is None:
        s = _CACHE[env] = find_sun(env)
    return s


def separate_sun(env: EnvMap, sun: SkySun | None = None) -> tuple[np.ndarray, SunEmitter]:
    """The map with the sun's region set to the fill, and the emitter that carries what it removed.

    Power is conserved by construction: radiant_power(map) = radiant_power(returned map) +
    emitter.power (to float32 rounding of the map), with emitter.power = ``sun.power``.

    Raises
    ------
    ValueError
        The sky has no separable sun (:attr:`SkySun.separable`).
    """
    sun = sun_of(env) if sun is None else sun
    if not sun.separable:
        raise ValueError("the sky has no separable sun: " + (sun.reason or ", ".join(sun.flags)))
    out = np.array(env.data, np.float32)
    out[sun.region] = sun.fill.astype(np.float32)
    em = SunEmitter(direction=np.asarray(sun.direction, np.float64), solid_angle=float(sun.solid_angle),
                    radiance=np.asarray(sun.radiance, np.float64), power=np.asarray(sun.power, np.float64))
    return out, em


def _rot_y(deg: float) -> np.ndarray:
    return EnvMap(np.zeros((2, 2, 3), np.float32), float(deg)).to_world


def add_sun_disk(data: np.ndarray, direction, angular_radius_deg: float, radiance, *, rotation: float = 0.0,
                 samples_per_texel: float = 64.0) -> np.ndarray:
    """A copy of the equirect ``data`` with a uniform disk of ``radiance`` (rgb) about the world
    ``direction`` added, as Mitsuba's bilinear map holds it: the disk, as stratified points (a
    Fibonacci lattice on the cap), is splatted with the bilinear lookup's weights and divided by the
    texel solid angle, so the map gains exactly L Omega (radiant power) and its radiance-weighted mean
    direction is the disk's (a sun with a known answer for :func:`find_sun`; any size, at the poles,
    across the seam).
    """
    out = np.array(data, np.float64)
    H, W = out.shape[:2]
    w_row = texel_solid_angle(H, W)
    alpha = math.radians(angular_radius_deg)
    omega = 2.0 * math.pi * (1.0 - math.cos(alpha))
    z = np.asarray(direction, np.float64) / np.linalg.norm(direction)
    th = math.acos(max(-1.0, min(1.0, float((z @ _rot_y(rotation))[1]))))  # polar angle of the centre
    dt = math.pi / (H - 1)
    rows = slice(max(0, math.floor((th - alpha) / dt)), min(H, math.ceil((th + alpha) / dt) + 1))
    n = int(max(256, samples_per_texel * omega / float(w_row[rows].min())))  # the smallest texel it covers
    k = np.arange(n) + 0.5
    cos_t = 1.0 - (1.0 - math.cos(alpha)) * k / n  # uniform in solid angle
    phi = k * math.pi * (3.0 - math.sqrt(5.0))  # golden angle
    sin_t = np.sqrt(np.maximum(0.0, 1.0 - cos_t ** 2))
    a = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(a, z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    pts = (sin_t * np.cos(phi))[:, None] * x + (sin_t * np.sin(phi))[:, None] * y + cos_t[:, None] * z
    v = pts @ _rot_y(rotation)  # local = R^T d
    u = (np.arctan2(v[:, 0], -v[:, 2]) / (2 * math.pi)) % 1.0
    fx_, fy_ = u * W - 0.5, np.arccos(np.clip(v[:, 1], -1.0, 1.0)) / math.pi * (H - 1)
    x0, y0 = np.floor(fx_).astype(int), np.floor(fy_).astype(int)
    fx, fy = fx_ - x0, fy_ - y0
    e = np.asarray(radiance, np.float64) * omega / n  # power of each point
    for dx, dy, wgt in ((0, 0, (1 - fx) * (1 - fy)), (1, 0, fx * (1 - fy)), (0, 1, (1 - fx) * fy),
                        (1, 1, fx * fy)):
        rows = np.clip(y0 + dy, 0, H - 1)
        np.add.at(out, (rows, (x0 + dx) % W), (wgt / w_row[rows])[:, None] * e)
    return out.astype(np.float32)


# ----------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class SunChoice:
    """The sun direction a scene uses with its sky, and what to tell the user about it.

    ``mismatch`` is the warning (also in ``notes``) when a hand-set direction is more than
    :data:`MISMATCH_DEG` off the sky's sun; ``--strict`` turns it into an error.
    """

    direction: np.ndarray
    auto: bool
    notes: tuple[str, ...]
    mismatch: str | None = None
    off_deg: float | None = None


def angle_deg(a, b) -> float:
    a = np.asarray(a, np.float64) / np.linalg.norm(a)
    b = np.asarray(b, np.float64) / np.linalg.norm(b)
    return math.degrees(math.atan2(np.linalg.norm(np.cross(a, b)), float(a @ b)))


def choose_sun(sun_section, env: EnvMap, fallback) -> SunChoice:
    """The direction of ``sun_section.direction`` (a vec3, or "auto") with ``env``'s sun.

    "auto" takes the sky's sun, or ``fallback`` with a note when the sky has none. A hand-set
    direction is checked against the sky's sun unless ``sun_section.radiance > 0`` (then the sun is
    not in the map: the scene adds it).
    """
    found = sun_of(env)
    src = env.source or "the sky"
    notes = list(found.notes) if found.found else []
    d = sun_section.direction
    if isinstance(d, str):  # "auto"
        if found.found:
            return SunChoice(found.direction, True, tuple(notes))
        fb = np.asarray(fallback, np.float64) / np.linalg.norm(fallback)
        notes.append(f"sun.direction = \"auto\": no clear sun in {src} ({found.reason}); using the default "
                     f"direction [{_fmt(fb)}]")
        return SunChoice(fb, True, tuple(notes))
    d = np.asarray(d, np.float64) / np.linalg.norm(d)
    if not found.found or float(sun_section.radiance) > 0.0:
        return SunChoice(d, False, tuple(notes))
    off = angle_deg(d, found.direction)
    if off <= MISMATCH_DEG:
        return SunChoice(d, False, tuple(notes), off_deg=off)
    msg = (f"sun.direction [{_fmt(d)}] is {off:.3g} deg off the sun of {src} at [{_fmt(found.direction)}] "
           f"(more than {MISMATCH_DEG:g} deg): the glint is priced where the sky has no sun; set "
           f"sun.direction = \"auto\" or correct it")
    return SunChoice(d, False, tuple(notes + [msg]), mismatch=msg, off_deg=off)


def scene_sun(scene, env: EnvMap) -> SunChoice:
    """:func:`choose_sun` of ``scene.sun`` with the scene schema's fallback direction."""
    from .scene import AUTO_FALLBACK_DIRECTION

    return choose_sun(scene.sun, env, AUTO_FALLBACK_DIRECTION)
