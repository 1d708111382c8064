"""The *physical* twin: Mitsuba path tracing of the same mesh, sky and camera (no real-time shortcut).

Per term of the real-time model, what replaces it (architecture.md, "fidelity switches"):

* Fresnel power term -> a smooth ``dielectric`` (int_ior = ``water.ior``, ext_ior = 1), exact Fresnel,
  with traced wave-to-wave inter-reflections (``path``/``volpath``, ``reference.max_depth``).
* constant deep colour -> transmitted light, ``reference.deep_model``:
  ``emitter``: a flat, upward-facing area emitter of radiance C eta^2 just below the lowest trough, the
  water's own footprint (no larger than the water, so no camera ray sees it past the mesh edge); the
  eta^2 cancels the radiance compression 1/eta^2 of the transmission into the water, so the smooth
  surface reproduces F L + (1 - F) C exactly in expectation (recipes §4, option A; Veach 1997 §5.2);
  ``medium``: a homogeneous water body, sigma_a = ``water.absorption`` and sigma_s = ``water.scattering``
  (defaults from pure-water absorption, Pope & Fry 1997, and pure-seawater scattering, Morel 1974 /
  Smith & Baker 1981, at about 600/550/450 nm), a Rayleigh-like phase function (molecular scattering,
  Morel 1974) and a black floor at ``water.depth``: the body colour is then physical.
* foam heuristic -> a Lambertian foam layer of albedo ``shading.foam_albedo`` (whitecaps: 0.4-0.6 in the
  visible, Whitlock et al. 1982; Koepke 1984 for the effective albedo) mixed into the water BSDF with the
  weight foam_tex(uv) * (1 - foamFactor) by :mod:`ocean_ref.twin.foam_bsdf` (unbiased; ``blendbsdf`` is not).
* Phong glint -> the microfacet term: ``roughdielectric`` (Beckmann) with alpha from the Phong exponent n.
  The thesis' lobe (R_l.V)^n spans about twice the half-vector angle, so it equals a Blinn-Phong
  distribution of exponent 4n (cos^n 2t ~ cos^4n t near the peak); Walter et al. 2007, eq. 25, then give
  alpha_b = sqrt(2 / (4n + 2)) (n = 200 -> 0.050). With ``reference.glint = cox_munk`` alpha^2 is the
  slope variance the surface does not resolve instead (Cox & Munk 1954 minus resolved, as Bruneton et al.
  2010 do; :mod:`ocean_ref.seastate.glint`). With ``specular = off`` (or alpha 0) the surface is smooth.
* sun: ``sun.radiance = 0`` means the sun is already in the sky map (the shipped sky); otherwise the
  scene adds a disk of that radiance (times ``sun.colour``) and ``sun.angular_diameter``. With
  ``reference.separate_sun`` (default) the sun is an analytic emitter: the sky's sun
  (:func:`realtime.sun.find_sun`) is taken out of the map (its region set to the surrounding sky,
  :func:`realtime.sun.separate_sun`) and becomes a uniform disk of its measured solid angle and power,
  a black sphere at :data:`SUN_DISTANCE` with an area emitter (Mitsuba has no cone emitter): next-event
  estimation samples its cone exactly (``sphere`` samples the visible cap uniformly by solid angle), so
  it reaches the sun through rough glints, the fog and the water body, and smooth surfaces still see
  it in reflection. The sphere hides the sky behind it, so its radiance is the sun's plus that sky's:
  map minus sun plus emitter keeps the radiant power (tested to 0.1 %). Without separation (or a sky
  without a separable sun) the scene's disk is rasterised into the map conserving E = L Omega_sun
  (:func:`sun_in_sky`) and the envmap emitter importance-samples it.
* exp2 fog -> a homogeneous participating medium, sigma_t = fog_density ln 2 (so the transmittance is
  exp2(-density d), exactly the real-time fog factor), single-scattering albedo ``shading.fog_colour``,
  isotropic phase, inside a null-BSDF sphere around the eye and the water that is also the sensor's
  medium (recipes §6); rendered with ``volpath``. The sky beyond the sphere is reached unfogged.
* GerstnerPerlin bump map -> a ``normalmap`` BSDF with the Frame's normal map, re-expressed in
  Mitsuba's (dp/du, n x dp/du, n) frame with the bumpyness baked in (see :func:`mitsuba_normal_map`).
  The sampled mirror direction is exactly the reflection about the contract's N' (tested to 5e-7);
  Mitsuba 3.9's ``normalmap`` also weighs the sampled lobe (0.993 measured for a 9 degree tilt seen at
  grazing angles, instead of 1 for a mirror), so a bump-mapped physical image is not exactly
  F(N') L(R') + (1 - F) C: a shading-normal convention of the renderer, below 1 % here.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import RenderError
from . import foam_bsdf
from .description import MeshData, instantiate
from .description import ref as shared
from .scene import camera_to_world, envmap_dict, sensor_dict, set_mesh_buffers, structure_key
from .shading import foam_factor_per_vertex, uses_bump_map

LN2 = math.log(2.0)
EMITTER_GAP = 0.05  # m between the lowest trough and the deep-water emitter
# m from the eye to the sun sphere: parallax across a 1 km scene 1e-4 rad (0.006 deg), and float32
# positions (1 m apart there) still place it to 1e-7 rad
SUN_DISTANCE = 1.0e7


def phong_to_beckmann_alpha(shininess: float) -> float:
    """Beckmann roughness of the thesis' Phong glint (R_l.V)^n: alpha = sqrt(2 / (4n + 2)) (Walter 2007)."""
    return math.sqrt(2.0 / (4.0 * float(shininess) + 2.0))


def glint_alpha(frame) -> float:
    """Beckmann alpha of the physical glint: ``reference.glint = 'phong'`` maps the Phong exponent
    (:func:`phong_to_beckmann_alpha`); ``'cox_munk'`` takes the slope variance the surface does not
    resolve (:func:`ocean_ref.seastate.glint.glint_roughness`; 0 = nothing left: a smooth surface)."""
    if frame.scene.reference.glint == "cox_munk":
        from ..seastate.glint import glint_roughness  # numpy statistics, no Mitsuba

        return glint_roughness(frame.scene, frame.strategy).alpha
    return phong_to_beckmann_alpha(frame.shading.shininess)


def relative_eta(frame) -> float:
    return float(frame.water.ior) / 1.0


def sun_in_sky(env, direction, radiance_rgb, angular_diameter_deg: float) -> np.ndarray:
    """A copy of the sky with a sun disk of radiance ``radiance_rgb`` added, conserving E = L Omega_sun.

    The disk (usually smaller than a texel) is splatted onto the 4 texels around its direction with the
    bilinear weights of the lookup; each gets w L Omega_sun / Omega_texel, Omega_texel =
    (2 pi / W)(pi / (H - 1)) sin(theta) for Mitsuba's row placement theta_i = pi i / (H - 1).
    """
    data = np.array(env.data, np.float64)
    H, W = data.shape[:2]
    d = np.asarray(direction, np.float64)
    d = d / np.linalg.norm(d)
    v = d @ env.to_world  # local direction
    u = (math.atan2(v[0], -v[2]) / (2 * math.pi)) % 1.0
    th = math.acos(max(-1.0, min(1.0, v[1])))
    x, y = u * W - 0.5, th / math.pi * (H - 1)
    x0, y0 = math.floor(x), math.floor(y)
    fx, fy = x - x0, y - y0
    omega_sun = 2.0 * math.pi * (1.0 - math.cos(math.radians(angular_diameter_deg) / 2.0))
    L = np.asarray(radiance_rgb, np.float64)
    for (dx, dy), w in (((0, 0), (1 - fx) * (1 - fy)), ((1, 0), fx * (1 - fy)), ((0, 1), (1 - fx) * fy),
                        ((1, 1), fx * fy)):
        row = min(max(y0 + dy, 0), H - 1)
        sin_t = max(math.sin(math.pi * row / (H - 1)), math.sin(math.pi / (2 * (H - 1))))  # pole rows
        omega_texel = (2 * math.pi / W) * (math.pi / (H - 1)) * sin_t
        data[row, (x0 + dx) % W] += w * L * omega_sun / omega_texel
    return data.astype(np.float32)


def sun_sphere_radius(half_angle: float, distance: float = SUN_DISTANCE) -> float:
    """Radius of the sphere at ``distance`` that subtends the cap of ``half_angle`` (rad), nudged (by
    0.1 % for a 0.27 deg sun, at most 1 %) so that Mitsuba's float32 cone of it,
    cos a = sqrt(1 - (r/d)^2), is the geometric one to 1e-4 of 1 - cos a. Unnudged, the float32 cos a
    of a 0.27 deg sun is up to 1/2 ulp off in 1 - cos a = 1e-5, and direction sampling and ray hits
    disagree by 0.3 % (measured on a diffuse plane under a 0.265 deg sphere sun: +0.31 % without,
    -0.05 % with a 0.1 % window; a 0.3 deg sun: +0.009 % without, -0.0003 % with)."""
    f32 = np.float32
    r0 = distance * math.sin(half_angle)
    cand = (r0 * (1.0 + np.linspace(-1e-2, 1e-2, 200001))).astype(np.float32)
    x = cand * (f32(1.0) / f32(distance))
    cos32 = np.sqrt(f32(1.0) - x * x).astype(np.float64)
    exact = np.sqrt(1.0 - (cand.astype(np.float64) / distance) ** 2)
    err = np.abs(cos32 - exact)
    # of the radii whose float32 cone is right to 1e-4 of 1 - cos a (or the best one), the nearest r0
    good = err <= max(float(err.min()), 1e-4 * (1.0 - math.cos(half_angle)))
    return float(cand[good][int(np.argmin(np.abs(cand[good] - r0)))])


def cap_solid_angle(radius: float, distance: float = SUN_DISTANCE) -> float:
    """Solid angle of a sphere of ``radius`` seen from ``distance``: 2 pi (1 - cos a), no cancellation."""
    s2 = (radius / distance) ** 2
    return 2.0 * math.pi * s2 / (1.0 + math.sqrt(1.0 - s2))


def separated_sky(frame):
    """``(sky map, SunEmitter)`` of the physical twin, or ``(None, None)`` to keep the map as it is.

    ``sun.radiance > 0``: the scene's disk (colour x radiance, ``sun.angular_diameter``) at
    ``frame.sun_direction`` over the unchanged map; else the sky's own sun, separated
    (:func:`realtime.sun.separate_sun`) when it is separable.
    """
    from realtime.sun import SunEmitter, separate_sun, sun_of

    sun, env = frame.sun, frame.environment
    if not frame.scene.reference.separate_sun:
        return None, None
    if sun.radiance > 0.0:
        omega = 2.0 * math.pi * (1.0 - math.cos(math.radians(sun.angular_diameter) / 2.0))
        L = np.asarray(sun.colour, np.float64) * sun.radiance
        return np.asarray(env.data), SunEmitter(direction=frame.sun_direction, solid_angle=omega,
                                                radiance=L, power=L * omega)
    found = sun_of(env)
    if not found.separable:
        return None, None
    return separate_sun(env, found)


def mitsuba_normal_map(frame) -> np.ndarray:
    """The Frame's normal map as Mitsuba's ``normalmap`` expects it, bumpyness included.

    The contract: N' = normalize(b (T n.x + B n.y) + N n.z) with T = dP/dz0, B = dP/dx0. Mitsuba's
    shading frame on this mesh is s = dp/du ~ B (u = x0 / foam_tile), t = n x s ~ -T, so the texel
    becomes normalize(b n.y, -b n.x, n.z) (exact where T, B, N are orthonormal; a flat sea's frame is).
    """
    n = np.asarray(frame.normal_map, np.float64) * 2.0 - 1.0
    n /= np.maximum(np.linalg.norm(n, axis=-1, keepdims=True), 1e-12)
    b = float(frame.shading.bumpyness)
    m = np.stack([b * n[..., 1], -b * n[..., 0], n[..., 2]], -1)
    m /= np.maximum(np.linalg.norm(m, axis=-1, keepdims=True), 1e-12)
    return ((m + 1.0) * 0.5).astype(np.float32)


def foam_vertex_weight(frame) -> np.ndarray:
    """1 - foamFactor per vertex, clipped to [0, 1] (the per-vertex factor of the foam weight)."""
    return np.clip(1.0 - foam_factor_per_vertex(frame), 0.0, 1.0).astype(np.float32)


def _shading_key(frame) -> tuple:
    sc = frame.scene
    d = sc.to_dict()
    return (structure_key(frame), str(d["shading"]), str(d["water"]), str(d["sun"]),
            str(d["reference"]), frame.strategy, frame.normal_map is not None)


def _same_env(a, b) -> bool:
    return a is b or (a.rotation == b.rotation and a.data.shape == b.data.shape
                      and np.array_equal(a.data, b.data))


class PhysicalScene:
    """The path-traced Mitsuba scene of a Frame; :meth:`update` moves the mesh in place when it can.

    ``description`` is the scene as a :mod:`ocean_ref.twin.description` dictionary, the one source of
    both the rendered scene and ``ocean-ref export``; ``build=False`` only describes it.
    """

    def __init__(self, mi, frame, build: bool = True):
        self.mi = mi
        foam_bsdf.register(mi)
        if build:
            self._build(frame)
        else:
            self.description = self._describe(frame)

    # -- pieces ----------------------------------------------------------------------------------
    def _water_bsdf(self, frame) -> dict:
        mi = self.mi
        sh = frame.shading
        eta = relative_eta(frame)
        alpha = glint_alpha(frame) if sh.specular == "phong" else 0.0
        if alpha > 0.0:
            water = {"type": "roughdielectric", "distribution": "beckmann",
                     "alpha": alpha, "int_ior": eta, "ext_ior": 1.0}
        else:
            water = {"type": "dielectric", "int_ior": eta, "ext_ior": 1.0}
        if sh.foam != "off":
            foam = np.array(frame.foam_texture, np.float32)[..., None].copy()  # writable (H, W, 1)
            tex = {"type": "bitmap", "bitmap": mi.Bitmap(foam),
                   "raw": True, "filter_type": "bilinear", "wrap_mode": "repeat"}
            water = {"type": foam_bsdf.PLUGIN_NAME, "water": water,
                     "foam": {"type": "diffuse", "reflectance": float(sh.foam_albedo)},
                     "foam_texture": tex,
                     "vertex_weight": {"type": "mesh_attribute", "name": "vertex_foam"}}
        if uses_bump_map(frame):
            scale = frame.shading.foam_tile / frame.scene.waves.normal_map_tile
            nm = {"type": "bitmap", "bitmap": mi.Bitmap(mitsuba_normal_map(frame)), "raw": True,
                  "filter_type": "bilinear", "wrap_mode": "repeat",
                  "to_uv": mi.ScalarTransform4f().scale([scale, scale, 1.0])}
            water = {"type": "normalmap", "normalmap": nm, "bsdf": water}
        return water

    def _lights(self, frame) -> dict:
        """The sky's emitters: ``{"sky": envmap}``, plus ``"sun"`` (a far black sphere with an area
        emitter) when the sun is separated (module docs, :func:`separated_sky`)."""
        from realtime.envmap import env_lookup

        env, sun = frame.environment, frame.sun
        data, em = separated_sky(frame)
        self.sun_emitter = em
        if em is None:
            if sun.radiance > 0.0:
                data = sun_in_sky(env, frame.sun_direction, np.asarray(sun.colour) * sun.radiance,
                                  sun.angular_diameter)
            return {"sky": envmap_dict(self.mi, env, data)}
        d = np.asarray(em.direction, np.float64) / np.linalg.norm(em.direction)
        half = math.acos(max(-1.0, 1.0 - em.solid_angle / (2.0 * math.pi)))
        r = sun_sphere_radius(half)
        # the sphere hides the (separated) sky in its cap: its radiance carries that sky too
        hidden = env_lookup(data, d, env.to_world)
        L = np.asarray(em.power, np.float64) / cap_solid_angle(r) + hidden
        centre = np.asarray(frame.camera.eye, np.float64) + SUN_DISTANCE * d
        return {"sky": envmap_dict(self.mi, env, data),
                "sun": {"type": "sphere", "center": list(centre), "radius": r,
                        "bsdf": {"type": "diffuse", "reflectance": 0.0},
                        "emitter": {"type": "area", "radiance": {"type": "rgb", "value": list(L)}}}}

    def _sensor(self, frame, **kw) -> dict:
        """The camera; with a sun sphere its far plane lies beyond the sphere (direct views of the sun)."""
        d = sensor_dict(self.mi, frame.camera, **kw)
        if self.sun_emitter is not None:
            d["far_clip"] = max(float(d["far_clip"]), 2.0 * SUN_DISTANCE)
        return d

    def _floor_positions(self, frame, y: float) -> np.ndarray:
        P = np.array(frame.positions, np.float32)
        P[:, 1] = y
        return P

    def _build(self, frame) -> None:
        self.description = self._describe(frame)
        self.scene = instantiate(self.mi, self.description)
        self.params = self.mi.traverse(self.scene)
        self.eye = tuple(frame.camera.eye)
        self.frame = frame

    def _describe(self, frame) -> dict:
        """The scene description of ``frame`` (sets the keys :meth:`update` checks)."""
        sh, water, ref = frame.shading, frame.water, frame.scene.reference
        self.key = _shading_key(frame)
        self.frame = frame
        self.has_water = bool(frame.visible and len(frame.indices))
        if not self.has_water:
            # the camera sees only sky (the real-time skybox is not fogged either): the sky alone
            self.fog = self.medium_deep = False
            self.floor_y = np.inf
            return {"type": "scene", **self._lights(frame),
                    "sensor": self._sensor(frame, sampler={
                        "type": "independent", "sample_count": 1}),
                    "integrator": {"type": "path", "max_depth": int(ref.max_depth)}}
        E = np.asarray(frame.camera.eye, np.float64)
        self.fog = sh.fog == "exp2" and sh.fog_density > 0.0
        self.medium_deep = ref.deep_model == "medium"
        # media shared by several objects are declared once at the top level and referenced
        d = {"type": "scene"}
        props = {"bsdf": self._water_bsdf(frame)}
        if self.fog:
            d["fog"] = {"type": "homogeneous", "sigma_t": float(sh.fog_density) * LN2,
                        "albedo": {"type": "rgb", "value": list(np.clip(sh.fog_colour, 0, 1))},
                        "phase": {"type": "isotropic"}}
            props["exterior"] = shared("fog")
        if self.medium_deep:
            a = np.asarray(water.absorption, np.float64)
            s = np.asarray(water.scattering, np.float64)
            t = a + s
            alb = np.where(t > 0, s / np.where(t > 0, t, 1.0), 0.0)
            d["water_body"] = {"type": "homogeneous", "sigma_t": {"type": "rgb", "value": list(t)},
                               "albedo": {"type": "rgb", "value": list(alb)}, "phase": {"type": "rayleigh"}}
            props["interior"] = shared("water_body")
        attrs = {"vertex_foam": foam_vertex_weight(frame)} if sh.foam != "off" else {}
        d["ocean"] = MeshData(frame.positions, frame.indices, frame.normals, frame.uvs, attrs, props)
        d.update(self._lights(frame))
        # below every trough this strategy can make (max_amp bounds |y|), so later frames fit too
        y_min = min(float(np.min(frame.positions[:, 1])), -abs(float(frame.max_amp)))
        if self.medium_deep:
            # black floor of the water body; its normal points up into the water (its exterior)
            self.floor_y = -float(water.depth) if -float(water.depth) < y_min else y_min - EMITTER_GAP
            fl = {"bsdf": {"type": "diffuse", "reflectance": 0.0}, "exterior": shared("water_body")}
        else:
            # C eta^2 cancels the 1/eta^2 radiance compression of the transmission (recipes §4 A); just
            # below the lowest trough, so rays refracted near the mesh edge still meet it
            self.floor_y = y_min - EMITTER_GAP
            C = np.asarray(water.deep_colour, np.float64) * relative_eta(frame) ** 2
            fl = {"bsdf": {"type": "diffuse", "reflectance": 0.0},
                  "emitter": {"type": "area", "radiance": {"type": "rgb", "value": list(C)}}}
        d["floor"] = MeshData(self._floor_positions(frame, self.floor_y), frame.indices, props=fl)
        sampler = {"type": "independent", "sample_count": 1}
        if self.fog:
            r = float(np.max(np.linalg.norm(frame.positions.astype(np.float64) - E, axis=1)))
            r = max(r, abs(E[1] - self.floor_y)) * 1.05 + 1.0
            self.fog_radius = r
            d["fogball"] = {"type": "sphere", "center": list(E), "radius": r, "bsdf": {"type": "null"},
                            "interior": shared("fog")}
        d["sensor"] = self._sensor(frame, sampler=sampler, medium=shared("fog") if self.fog else None)
        media = self.fog or self.medium_deep
        d["integrator"] = {"type": "volpath" if media else "path", "max_depth": int(ref.max_depth)}
        return d

    # -- per frame -------------------------------------------------------------------------------
    def update(self, frame) -> bool:
        """Move to ``frame`` in place through ``mi.traverse`` (True), or rebuild (False).

        In place needs the same vertex/face counts, projection, sky, shading and (with fog) the same eye,
        and a floor still below the lowest trough.
        """
        if not (self.has_water and frame.visible and len(frame.indices)):
            self._build(frame)
            return False
        y_min = float(np.min(frame.positions[:, 1]))
        same = (_shading_key(frame) == self.key and y_min > self.floor_y
                and _same_env(frame.environment, self.frame.environment)
                and (not self.fog or tuple(frame.camera.eye) == self.eye))
        if not same:
            self._build(frame)
            return False
        p = self.params
        set_mesh_buffers(p, frame.positions, frame.indices, frame.normals, frame.uvs, prefix="ocean.",
                         commit=False)
        if frame.shading.foam != "off":
            p["ocean.vertex_foam"] = flat_attr(p, "ocean.vertex_foam", foam_vertex_weight(frame))
        set_mesh_buffers(p, self._floor_positions(frame, self.floor_y), frame.indices, prefix="floor.",
                         commit=False)
        p["sensor.to_world"] = camera_to_world(self.mi, frame.camera)
        p.update()
        self.frame = frame
        return True

    def render_pass(self, spp: int, seed: int) -> np.ndarray:
        """One pass of ``spp`` samples per pixel with sampler seed ``seed``: (H, W, 3) float32 mean."""
        img = self.mi.render(self.scene, seed=int(seed), spp=int(spp))
        a = np.array(img, dtype=np.float32)
        if a.ndim != 3 or a.shape[2] < 3:
            raise RenderError(f"Mitsuba returned an image of shape {a.shape}, expected (H, W, 3)")
        return a[..., :3]


def flat_attr(params, key: str, a: np.ndarray):
    return type(params[key])(np.ascontiguousarray(a.ravel()))
