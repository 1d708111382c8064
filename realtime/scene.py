"""The scene model: TOML scene files read into immutable, validated dataclasses.

A scene file has one table per section (``[camera]``, ``[projector]``, ``[sun]``, ``[environment]``,
``[water]``, ``[shading]``, ``[waves]``, ``[mesh]``, ``[time]``, ``[reference]``). Every key is
declared once in :data:`SCHEMA` with its type, default, range and meaning; the loader rejects unknown
keys and bad values with a :class:`~realtime.errors.SceneError` naming the file, the key, the value
and what is allowed. :func:`apply_overrides` applies ``key.path=value`` strings (the CLI's ``--set``)
through the same validation.

Conventions (``architecture.md``): y up, metres, seconds, angles in degrees in files.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .errors import SceneError
from .shading_terms import FRESNEL_CLAMP_DEFAULT, FRESNEL_CLAMP_DOC, TERMS

STRATEGIES = ("flat", "perlin", "sines", "gerstner", "gerstner_perlin", "spectrum")
SHIPPED_SCENES = Path(__file__).resolve().parents[1] / "scenes"  # the presets: scenes/<name>.toml


@dataclass(frozen=True)
class Key:
    """Declaration of one scene key: its type, default, range and meaning."""

    kind: str  # 'float' | 'int' | 'str' | 'bool' | 'vec3' | 'vec2i' | 'path' | 'direction' (vec3 or "auto")
    default: Any
    doc: str
    lo: float | None = None
    hi: float | None = None
    choices: tuple[str, ...] | None = None
    lo_open: bool = False  # lo excluded

    def allowed(self) -> str:
        if self.choices:
            return " | ".join(self.choices)
        what = {"float": "a number", "int": "an integer", "str": "a string", "bool": "true or false",
                "vec3": "an array of 3 numbers", "vec2i": "an array of 2 integers",
                "path": "a file path (relative to the scene file)",
                "direction": "\"auto\" or an array of 3 numbers"}[self.kind]
        if self.lo is not None or self.hi is not None:
            lo = "-inf" if self.lo is None else f"{self.lo:g}"
            hi = "inf" if self.hi is None else f"{self.hi:g}"
            what += f" in {'(' if self.lo_open else '['}{lo}, {hi}]"
            if self.kind in ("vec3", "vec2i", "direction"):
                what += " per component"
        return what


def _k(kind, default, doc, lo=None, hi=None, choices=None, lo_open=False):
    return Key(kind, default, doc, lo, hi, choices, lo_open)


# sun.direction = "auto" in a sky without a clear sun: the direction the scene default was before "auto"
AUTO_FALLBACK_DIRECTION = (0.0, 0.35, -1.0)


def _switch(term) -> Key:
    """A fidelity switch of [shading]: its modes, default and meaning come from the shading contract."""
    return _k("str", term.default, term.doc, choices=term.choices)


# Every key of every section; the defaults reproduce the thesis' hard-coded values where it had them.
SCHEMA: dict[str, dict[str, Key]] = {
    "camera": {
        "eye": _k("vec3", (0.0, 6.0, 30.0), "camera position (m)", -1e5, 1e5),
        "target": _k("vec3", (0.0, 0.0, 0.0), "point looked at (m)", -1e5, 1e5),
        "up": _k("vec3", (0.0, 1.0, 0.0), "up vector", -1.0, 1.0),
        "fov": _k("float", 50.0, "vertical field of view (degrees)", 1.0, 170.0),
        "near": _k("float", 0.1, "near plane (m)", 0.0, 1e3, lo_open=True),
        "far": _k("float", 5000.0, "far plane (m); large, for the sky", 1.0, 1e7),
        "resolution": _k("vec2i", (640, 360), "image width and height (pixels)", 8, 8192),
        "exposure": _k("float", -1.0, "exposure of previews and the viewer (stops); images stay linear",
                       -20.0, 20.0),
        "max_height": _k("float", 100.0, "camera height cap (m), keeps the camera below the skybox top",
                         0.0, 1e5, lo_open=True),
    },
    "projector": {
        "far": _k("float", 400.0, "far plane of the projector frustum that places the mesh (m)",
                  1.0, 1e5),
    },
    "sun": {
        "direction": _k("direction", "auto", "direction towards the sun (normalised on load), or \"auto\": "
                        "the sun found in the sky (realtime/sun.py; a sky without a clear sun falls back "
                        f"to {list(AUTO_FALLBACK_DIRECTION)} with a note); a hand-set direction more than "
                        "1 deg off the sky's sun gets a warning (--strict: an error)", -1.0e3, 1.0e3),
        "model": _k("str", "direction", "the real-time glint's sun: direction = at infinity along "
                    "sun.direction (the port); position = the thesis' sunPosition, a point at "
                    "sun.position, L = normalize(sunPosition - P) per pixel (the sky and the physical "
                    "twin keep sun.direction)", choices=("direction", "position")),
        "position": _k("vec3", (0.0, 1000.0, 0.0), "the sun's position (m) with sun.model = position",
                       -1e7, 1e7),
        "colour": _k("vec3", (1.0, 0.95, 0.88), "sun colour (linear Rec.709)", 0.0, 1e3),
        "intensity": _k("float", 1.0, "multiplier of the sun colour (realtime light colour)", 0.0, 1e6),
        "angular_diameter": _k("float", 0.53, "sun disk angular diameter (degrees), physical mode",
                               0.01, 20.0),
        "radiance": _k("float", 0.0,
                       "sun disk radiance for the physical twin; 0 = the sun is already in the sky map",
                       0.0, 1e9),
    },
    "environment": {
        "file": _k("path", "env/sky.exr", "equirectangular HDR sky (EXR), row 0 = zenith"),
        "rotation": _k("float", 0.0, "rotation of the sky about +Y (degrees)", -360.0, 360.0),
        "scale": _k("float", 1.0, "radiance multiplier of the sky", 0.0, 1e6),
        "clamp": _k("float", 65504.0, "largest radiance kept; larger values are clipped (with a note)",
                    0.0, 1e9, lo_open=True),
    },
    "water": {
        "ior": _k("float", 1.333, "index of refraction of water against air", 1.0, 3.0, lo_open=True),
        # The thesis' refractedColor (0.32, 0.39, 0.56) and fog colour 0.8 were 8-bit display values
        # (no linear workflow in 2005); this pipeline is linear Rec.709, so the defaults are those
        # values decoded with the sRGB EOTF (IEC 61966-2-1).
        "deep_colour": _k("vec3", (0.0835, 0.1260, 0.2738),
                          "constant colour of the deep water, linear (the thesis' refractedColor "
                          "(0.32, 0.39, 0.56) in display sRGB)", 0.0, 1e3),
        "absorption": _k("vec3", (0.45, 0.0638, 0.0145),
                         "absorption coefficient of the water body (1/m, R,G,B), physical mode", 0.0, 1e3),
        "scattering": _k("vec3", (0.0027, 0.0045, 0.0078),
                         "scattering coefficient of the water body (1/m, R,G,B), physical mode", 0.0, 1e3),
        "depth": _k("float", 200.0, "depth of the water body below the rest plane (m)", 0.1, 1e5),
    },
    "shading": {
        "fresnel": _switch(TERMS["fresnel"]),
        "fresnel_power": _k("float", 5.0, "exponent p of the thesis' (1 - cos)^p term", 0.0, 64.0),
        "fresnel_clamp": _k("bool", FRESNEL_CLAMP_DEFAULT, FRESNEL_CLAMP_DOC),
        "foam": _switch(TERMS["foam"]),
        "foam_threshold": _k("float", 0.4, "folding foam: full foam where the Jacobian J <= 0, none where "
                             "J >= this threshold", 0.0, 2.0, lo_open=True),
        "foam_albedo": _k("float", 0.6, "diffuse albedo of foam (physical mode)", 0.0, 1.0),
        "foam_tile": _k("float", 8.0, "world size of one foam texture tile (m)", 0.01, 1e4),
        "fog": _switch(TERMS["fog"]),
        "fog_density": _k("float", 0.0006, "fog density per metre (exp2 fog)", 0.0, 10.0),
        "fog_colour": _k("vec3", (0.6038, 0.6038, 0.6038),
                         "fog colour, linear (the thesis' 0.8 grey in display sRGB)", 0.0, 1e3),
        "specular": _switch(TERMS["specular"]),
        "ks": _k("float", 1.0, "specular coefficient Ks", 0.0, 1e6),
        "light_colour": _k("vec3", (1.0, 1.0, 1.0), "light colour of the highlight", 0.0, 1e6),
        "shininess": _k("float", 200.0, "Phong exponent n", 1.0, 1e5),
        "bumpyness": _k("float", 0.5, "strength of the GerstnerPerlin normal map", 0.0, 10.0),
        "supersample": _k("int", 1, "supersampling factor per axis for anti-aliased captures", 1, 8),
    },
    "waves": {
        "strategy": _k("str", "gerstner_perlin", "wave strategy", choices=STRATEGIES),
        "wind_direction": _k("float", 30.0, "wind heading in the x/z plane (degrees from +x towards +z)",
                             -360.0, 360.0),
        "wind_speed": _k("float", 8.0, "wind speed at 10 m (m/s), the thesis' windForce: with sea_state "
                         "= wind it sets the waves' amplitude (Pierson-Moskowitz Hs); the judge's sea-state "
                         "and whitecap relations read it", 0.0, 60.0),
        "sea_state": _k("str", "scene", "where the base amplitude comes from: scene = waves.amplitude, "
                        "every wave the same steepness (the port's choice); wind = the Pierson-Moskowitz "
                        "sea of wind_speed (realtime/waves/wind.py), waves.amplitude unused",
                        choices=("scene", "wind")),
        "wave_speed": _k("float", 1.0, "the thesis' waveSpeed: multiplier of every wave's time term "
                         "omega t (1 = the dispersion relation's speed)", 0.0, 100.0),
        "wavelength": _k("float", 24.0, "base wavelength (m)", 0.01, 1e4),
        "wavelength_spread": _k("float", 0.5, "relative spread of drawn wavelengths", 0.0, 0.95),
        "amplitude": _k("float", 0.4, "base amplitude (m) with sea_state = scene", 0.0, 100.0),
        "amplitude_spread": _k("float", 0.0, "relative spread of drawn amplitudes around the base "
                               "(0: every wave the base steepness)", 0.0, 0.95),
        "direction_spread": _k("float", 35.0, "spread of wave directions around the wind (degrees)",
                               0.0, 180.0),
        "wave_count": _k("int", 8, "number of waves (sines, gerstner, gerstner_perlin)", 1, 64),
        "lifetime": _k("float", 20.0, "mean life time of a wave (s) before it fades and is re-drawn",
                       0.1, 1e6),
        "fade_time": _k("float", 2.0, "time a wave takes to fade out or in (s)", 0.01, 1e4),
        "steepness": _k("float", 0.9, "steepness_mode = cap: largest allowed sum of k*a (Gerstner)",
                        0.0, 1.0),
        "steepness_mode": _k("str", "cap", "Gerstner waves that would fold: cap = scale every amplitude "
                             "so that sum k*a <= steepness (never folds); break = as steep as drawn, the "
                             "wave that folds the sum breaks (fades out at once) and the fold is foam",
                             choices=("cap", "break")),
        "transition": _k("str", "fade", "a run-time parameter change: fade = new targets entering through "
                         "the life cycle (waves fade out and in); immediate = every wave re-drawn at once "
                         "(debugging)", choices=("fade", "immediate")),
        "octaves": _k("int", 4, "octaves of Perlin noise", 1, 12),
        "persistence": _k("float", 0.75, "amplitude ratio between noise octaves", 0.0, 1.0),
        "noise_scale": _k("float", 0.05, "spatial frequency of the first noise octave (1/m)", 1e-6, 1e3),
        "noise_speed": _k("float", 0.3, "speed of the noise along its time axis (1/s)", 0.0, 1e3),
        "normal_map_size": _k("int", 256, "GerstnerPerlin normal map size (texels)", 8, 4096),
        "normal_map_feature": _k("float", 8.0, "noise feature size of the normal map (texels): 1 = the "
                                 "thesis' per-texel noise with a new layer every millisecond; > 1 = "
                                 "smooth bumps evolving at noise_speed", 1.0, 256.0),
        "normal_map_tile": _k("float", 16.0, "world size of one normal-map tile (m)", 0.01, 1e4),
        "dispersion": _k("str", "deep", "dispersion relation: deep water omega = sqrt(g k), or the "
                         "thesis' own time term", choices=("deep", "thesis")),
        "seed": _k("int", 1, "seed of every random choice", 0, 2**31 - 1),
        # the spectral FFT ocean (strategy 'spectrum'; realtime/waves/spectrum.py, spectra.py)
        "spectrum": _k("str", "jonswap", "frequency spectrum of the spectral ocean",
                       choices=("phillips", "pierson_moskowitz", "jonswap", "tma")),
        "spreading": _k("str", "mitsuyasu", "directional spreading of the spectral ocean (cos2 = "
                        "Tessendorf's |k.w|^2)", choices=("mitsuyasu", "hasselmann", "donelan_banner", "cos2")),
        "fetch": _k("float", 100.0, "fetch (km): JONSWAP and TMA", 0.0, 1e5, lo_open=True),
        "depth": _k("float", 0.0, "water depth of the dispersion and of TMA (m); 0 = deep water",
                    0.0, 1e4),
        "gamma": _k("float", 3.3, "JONSWAP peak enhancement gamma", 1.0, 10.0),
        "swell": _k("float", 0.0, "Horvath's swell xi: elongation of the spreading (0 = none)", 0.0, 2.0),
        "choppiness": _k("float", 1.0, "choppy displacement lambda (Tessendorf): 0 = height field, 1 = "
                         "first-order (Gerstner-like) horizontal motion", 0.0, 2.0),
        "cascades": _k("int", 3, "FFT cascades of the spectral ocean (the first n of tile_sizes)", 1, 3),
        "fft_size": _k("int", 256, "FFT grid points per side of each cascade (a power of two)", 16, 1024),
        "tile_sizes": _k("vec3", (400.0, 64.0, 10.0), "tile size (m) of each cascade, strictly "
                         "decreasing; each keeps the wavenumbers of its own band", 0.01, 1e5),
    },
    "mesh": {
        "resolution": _k("int", 128, "grid points per side of the projected mesh", 2, 2048),
    },
    "time": {
        "t": _k("float", 0.0, "simulation time of a capture (s); at most 1e7 s: the time terms "
                "omega t and noise_speed t are reduced in float64 before the float32 shaders, keeping "
                "about 1e-6 rad up to here (realtime/waves/lifecycle.py, TIME_MAX)", 0.0, 1e7),
        "scale": _k("float", 1.0, "time scale of the viewer", 0.0, 100.0),
        "dt": _k("float", 1.0 / 60.0, "frame step of a stepped run (s): the sea-state sampler's clock; "
                 "the life cycle itself is a function of t", 1e-4, 1.0),
    },
    "reference": {
        "mode": _k("str", "physical", "Mitsuba twin mode", choices=("matched", "physical")),
        "spp": _k("int", 64, "samples per pixel of the reference", 1, 1 << 20),
        "seed": _k("int", 0, "sampler seed of the reference", 0, 2**31 - 1),
        "max_depth": _k("int", 8, "path length limit of the physical twin", 1, 256),
        "deep_model": _k("str", "emitter", "physical deep-water term: emitter of radiance C*eta^2 "
                         "under the surface, or a homogeneous water medium", choices=("emitter", "medium")),
        "separate_sun": _k("bool", True, "physical twin: take the sky's sun (or the scene's sun.radiance "
                           "disk) out of the map into an analytic disk emitter of the same power, so "
                           "next-event estimation reaches it; where the sky has no separable sun the map "
                           "stays as it is"),
        "glint": _k("str", "phong", "physical sun-glint roughness (with shading.specular = phong): "
                    "Beckmann alpha mapped from the Phong exponent, or from the slope variance the surface "
                    "does not resolve (Cox & Munk 1954 minus resolved)", choices=("phong", "cox_munk")),
    },
}

TOP_LEVEL = {"name": _k("str", "", "scene name"), "description": _k("str", "", "what the scene shows")}


def _section_class(name: str, keys: dict[str, Key]):
    fields = [(k, Any, field(default=v.default)) for k, v in keys.items()]
    cls = dataclasses.make_dataclass(name.capitalize(), fields, frozen=True)
    cls.__doc__ = f"[{name}] section: " + "; ".join(f"{k}: {v.doc}" for k, v in keys.items())
    return cls


SECTION_TYPES = {name: _section_class(name, keys) for name, keys in SCHEMA.items()}
Camera = SECTION_TYPES["camera"]
Projector = SECTION_TYPES["projector"]
Sun = SECTION_TYPES["sun"]
Environment = SECTION_TYPES["environment"]
Water = SECTION_TYPES["water"]
Shading = SECTION_TYPES["shading"]
Waves = SECTION_TYPES["waves"]
Mesh = SECTION_TYPES["mesh"]
Time = SECTION_TYPES["time"]
Reference = SECTION_TYPES["reference"]


@dataclass(frozen=True)
class Scene:
    """An immutable, validated scene. Build with :func:`load_scene` or :func:`scene_from_dict`."""

    name: str
    description: str
    source: str  # the file it came from ('' if built in memory)
    base_dir: str  # relative paths resolve against this folder
    camera: Any
    projector: Any
    sun: Any
    environment: Any
    water: Any
    shading: Any
    waves: Any
    mesh: Any
    time: Any
    reference: Any

    @property
    def env_path(self) -> Path:
        p = Path(self.environment.file)
        return p if p.is_absolute() else Path(self.base_dir) / p

    def to_dict(self) -> dict:
        """The scene as plain data (the inverse of :func:`scene_from_dict`)."""
        d: dict[str, Any] = {"name": self.name, "description": self.description}
        for s in SCHEMA:
            d[s] = {k: (list(v) if isinstance(v, tuple) else v)
                    for k, v in dataclasses.asdict(getattr(self, s)).items()}
        return d

    def digest(self) -> str:
        """A short hash of everything that determines the images (for metadata and caches)."""
        blob = json.dumps(self.to_dict(), sort_keys=True).encode()
        try:
            blob += self.env_path.read_bytes()
        except OSError:
            pass
        return hashlib.sha256(blob).hexdigest()[:16]

    def replace(self, **sections) -> Scene:
        """A copy with whole sections replaced, e.g. ``scene.replace(shading=...)``."""
        return dataclasses.replace(self, **sections)

    def with_values(self, **dotted) -> Scene:
        """A copy with validated values, keys as ``section__key``: ``with_values(shading__fog='off')``."""
        return apply_overrides(self, [f"{k.replace('__', '.')}={_toml_value(v)}" for k, v in dotted.items()])


# ----------------------------------------------------------------------------------------------------
# validation
def _num(v) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


def _check_range(key: Key, v: float, where: str, file: str, shown: Any) -> None:
    if not math.isfinite(v):
        raise SceneError("value is not finite", file=file, key=where, value=shown, allowed=key.allowed())
    if key.lo is not None and (v < key.lo or (key.lo_open and v <= key.lo)):
        raise SceneError("value out of range", file=file, key=where, value=shown, allowed=key.allowed())
    if key.hi is not None and v > key.hi:
        raise SceneError("value out of range", file=file, key=where, value=shown, allowed=key.allowed())


def _coerce(key: Key, v: Any, where: str, file: str) -> Any:
    """Check one value against its declaration and return it in canonical form."""
    bad = lambda msg="wrong type": SceneError(msg, file=file, key=where, value=v, allowed=key.allowed())
    if key.kind == "float":
        if not _num(v):
            raise bad()
        _check_range(key, float(v), where, file, v)
        return float(v)
    if key.kind == "int":
        if isinstance(v, float) and v.is_integer():
            v = int(v)
        if not isinstance(v, int) or isinstance(v, bool):
            raise bad()
        _check_range(key, v, where, file, v)
        return int(v)
    if key.kind == "bool":
        if not isinstance(v, bool):
            raise bad()
        return v
    if key.kind in ("str", "path"):
        if not isinstance(v, str):
            raise bad()
        if key.choices and v not in key.choices:
            raise bad("unknown value")
        if key.kind == "path" and not v:
            raise bad("empty path")
        return v
    if key.kind == "direction" and isinstance(v, str):
        if v != "auto":
            raise bad("unknown value")
        return v
    if key.kind in ("vec3", "vec2i", "direction"):
        n = 2 if key.kind == "vec2i" else 3
        if not isinstance(v, list | tuple) or len(v) != n:
            raise bad(f"expected {n} components")
        out = []
        for c in v:
            if key.kind == "vec2i":
                if isinstance(c, float) and c.is_integer():
                    c = int(c)
                if not isinstance(c, int) or isinstance(c, bool):
                    raise bad()
            elif not _num(c):
                raise bad()
            _check_range(key, float(c), where, file, v)
            out.append(int(c) if key.kind == "vec2i" else float(c))
        return tuple(out)
    raise AssertionError(key.kind)


def _unknown(name: str, known, where: str, file: str) -> SceneError:
    import difflib

    close = difflib.get_close_matches(name, list(known), n=1)
    hint = f"unknown key (did you mean '{close[0]}'?)" if close else "unknown key"
    return SceneError(hint, file=file, key=where, allowed=", ".join(known))


def _cross_checks(sc: Scene, file: str) -> None:
    """Checks that involve more than one key."""
    c = sc.camera
    if c.near >= c.far:
        raise SceneError("near must be smaller than far", file=file, key="camera.near", value=c.near,
                         allowed=f"(0, camera.far={c.far:g})")
    if sc.projector.far <= c.near:
        raise SceneError("projector far must exceed the camera's near plane", file=file,
                         key="projector.far", value=sc.projector.far, allowed=f"> camera.near={c.near:g}")
    f = [t - e for t, e in zip(c.target, c.eye, strict=True)]
    if math.hypot(*f) < 1e-9:
        raise SceneError("eye and target coincide", file=file, key="camera.target", value=list(c.target),
                         allowed="a point different from camera.eye")
    up = c.up
    cross = (f[1] * up[2] - f[2] * up[1], f[2] * up[0] - f[0] * up[2], f[0] * up[1] - f[1] * up[0])
    if math.hypot(*cross) < 1e-9 * max(math.hypot(*f), 1.0):
        raise SceneError("up is zero or parallel to the view direction", file=file, key="camera.up",
                         value=list(up), allowed="a vector not parallel to target - eye")
    if sc.sun.direction != "auto" and math.hypot(*sc.sun.direction) < 1e-9:
        raise SceneError("sun direction is zero", file=file, key="sun.direction",
                         value=list(sc.sun.direction), allowed="a non-zero vector towards the sun")
    _spectrum_checks(sc.waves, file)
    if c.eye[1] > c.max_height:
        raise SceneError("camera is above the height cap", file=file, key="camera.eye",
                         value=list(c.eye), allowed=f"eye.y <= camera.max_height={c.max_height:g}")


def _spectrum_checks(w, file: str) -> None:
    """The spectral ocean's keys that depend on each other."""
    n = int(w.fft_size)
    if n & (n - 1):
        raise SceneError("fft_size must be a power of two", file=file, key="waves.fft_size", value=n,
                         allowed="16, 32, ..., 1024")
    tiles = list(w.tile_sizes)[: int(w.cascades)]
    if any(b >= a for a, b in zip(tiles, tiles[1:])):
        raise SceneError("tile sizes of the cascades in use must decrease strictly", file=file,
                         key="waves.tile_sizes", value=list(w.tile_sizes),
                         allowed=f"L0 > L1 > L2 for the first waves.cascades={w.cascades}")
    if w.spectrum == "tma" and not w.depth > 0:
        raise SceneError("the TMA spectrum needs a finite depth", file=file, key="waves.depth",
                         value=w.depth, allowed="a depth > 0 (m) with waves.spectrum = \"tma\"")


def scene_from_dict(data: dict, *, source: str = "", base_dir: str | Path = ".") -> Scene:
    """Validate plain data (as read from TOML) into a :class:`Scene`.

    Raises
    ------
    SceneError
        For an unknown section or key, a wrong type, a value out of range, or inconsistent keys.
    """
    file = source or "<scene>"
    if not isinstance(data, dict):
        raise SceneError("a scene must be a table", file=file)
    top = {}
    for k, v in data.items():
        if k in TOP_LEVEL:
            top[k] = _coerce(TOP_LEVEL[k], v, k, file)
        elif k not in SCHEMA:
            raise _unknown(k, list(TOP_LEVEL) + list(SCHEMA), k, file)
    sections = {}
    for s, keys in SCHEMA.items():
        raw = data.get(s, {})
        if not isinstance(raw, dict):
            raise SceneError("expected a table", file=file, key=s, value=raw, allowed=f"[{s}] with keys "
                             + ", ".join(keys))
        vals = {}
        for k, v in raw.items():
            where = f"{s}.{k}"
            if k not in keys:
                raise _unknown(k, keys, where, file)
            vals[k] = _coerce(keys[k], v, where, file)
        if s == "sun" and isinstance(vals.get("direction"), tuple):
            d = vals["direction"]
            n = math.hypot(*d)
            if n > 0:
                vals["direction"] = tuple(x / n for x in d)
        sections[s] = SECTION_TYPES[s](**vals)
    name = top.get("name") or (Path(source).stem if source else "scene")
    sc = Scene(name=name, description=top.get("description", ""), source=str(source),
               base_dir=str(base_dir), **sections)
    _cross_checks(sc, file)
    return sc


def load_scene(path: str | Path, overrides: list[str] | None = None) -> Scene:
    """Read and validate a scene file, then apply ``key.path=value`` overrides.

    ``path`` may also be the bare name of a shipped scene (``scenes/<name>.toml``), a preset:
    ``load_scene("thesis")`` is OceanApp as the thesis wrote it.

    Raises
    ------
    SceneError
        The file is missing, is not valid TOML, or fails validation (the message names the file, key,
        value and what is allowed).
    """
    p = Path(path)
    if not p.exists() and p.suffix == "" and len(p.parts) == 1 and (SHIPPED_SCENES / f"{p}.toml").is_file():
        p = SHIPPED_SCENES / f"{p}.toml"  # a preset: the name of a shipped scene ("thesis", "storm", ...)
    try:
        text = p.read_bytes().decode("utf-8")
    except FileNotFoundError:
        raise SceneError("scene file not found", file=str(p)) from None
    except IsADirectoryError:
        raise SceneError("is a directory, not a scene file", file=str(p)) from None
    except (OSError, UnicodeDecodeError) as e:
        raise SceneError(f"cannot read scene file: {e}", file=str(p)) from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise SceneError(f"not valid TOML: {e}", file=str(p)) from None
    sc = scene_from_dict(data, source=str(p), base_dir=p.parent)
    return apply_overrides(sc, overrides or [])


def _toml_value(v: Any) -> str:
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    return repr(v)


def parse_override(text: str) -> tuple[str, str, Any]:
    """Split ``section.key=value``; the value is parsed as TOML, or kept as a bare string."""
    if "=" not in text:
        raise SceneError("override must look like section.key=value", key=text,
                         allowed="e.g. shading.fog=off or camera.eye=[0,5,20]")
    path, raw = text.split("=", 1)
    path = path.strip()
    if path.count(".") != 1:
        raise SceneError("override key must be section.key", key=path,
                         allowed="sections: " + ", ".join(SCHEMA))
    section, key = path.split(".")
    try:
        value = tomllib.loads(f"v = {raw.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw.strip()  # bare word: fresnel=exact
    return section, key, value


def apply_overrides(scene: Scene, overrides: list[str]) -> Scene:
    """Apply ``section.key=value`` strings (validated exactly like the file) and return a new scene."""
    if not overrides:
        return scene
    data = scene.to_dict()
    for text in overrides:
        section, key, value = parse_override(text)
        if section not in SCHEMA:
            raise _unknown(section, list(SCHEMA), f"{section}.{key}", "--set")
        if key not in SCHEMA[section]:
            raise _unknown(key, SCHEMA[section], f"{section}.{key}", "--set")
        data[section][key] = value
    return scene_from_dict(data, source=scene.source, base_dir=scene.base_dir)


def describe_schema() -> str:
    """The scene format as Markdown (used by the README and ``ocean-ref scene-format``)."""
    lines = []
    for s, keys in SCHEMA.items():
        lines.append(f"\n### `[{s}]`\n")
        lines.append("| key | default | allowed | meaning |\n|---|---|---|---|")
        for k, v in keys.items():
            lines.append(f"| `{k}` | `{_toml_value(v.default)}` | {v.allowed()} | {v.doc} |")
    return "\n".join(lines)
