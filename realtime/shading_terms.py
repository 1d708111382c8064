"""The shading contract as data: every fidelity switch of the water shading, declared once.

The real-time water shading (``realtime/shaders/shading.glsl``) has four switchable terms, each a scene
key of ``[shading]``: the Fresnel factor, the foam factor, the distance fog and the sun's highlight. A
:class:`ShadingTerm` holds everything the two renderers and the judge need to know about one of them:

* its modes in the schema's order, the scene default (the thesis' real-time choice) and the **base**
  mode, exact or absent, from which the judge switches one term at a time;
* the GLSL: the define the water programs are compiled with (``FRESNEL_MODEL``) and the integer of each
  mode's define (``FRESNEL_POWER = 0``, ...);
* its parameters: the scene keys each is made of and the uniform it feeds (``shading.fresnel_power``
  -> ``fresnelPower``), and which of them each mode reads (the GLSL compiler drops the others);
* per mode the numpy reference, in float64: what the shader computes, written once. The Mitsuba twin's
  matched mode shades with these, the analysis fits and plots them, the tests compare the GL renderer
  against them.

Every other place reads this module: the scene schema's choices and defaults (:mod:`realtime.scene`),
the GL programs' defines and uniforms (:mod:`realtime.gl.switches`, :mod:`realtime.gl.uniforms`), the
twin's matched shading (``ocean_ref/twin/shading.py``), the experiments' base shading and the Fresnel
analysis. Numerical parameters (``water.ior``, ``shading.fresnel_power``, ...) keep their defaults in
the schema; the references take them as arguments.

Per family a registry and a dispatcher in the style of colour-science: :data:`FRESNEL_METHODS` and
:func:`fresnel`, :data:`FOAM_METHODS` and :func:`foam_factor`, :data:`FOG_METHODS` and :func:`fog`,
:data:`SPECULAR_METHODS` and :func:`specular`; a dispatcher passes each method the keyword arguments it
accepts. This module holds only data and numpy (the scene schema imports it).

References
----------
.. [1] M. Born, E. Wolf, *Principles of Optics*, 7th ed., 1999, §1.5.2 (Fresnel formulae).
.. [2] C. Schlick, "An Inexpensive BRDF Model for Physically-based Rendering", Computer Graphics
   Forum 13(3), 1994.
.. [3] M. Pharr, W. Jakob, G. Humphreys, *Physically Based Rendering*, 4th ed., §9.3 (FrDielectric).
.. [4] B. T. Phong, "Illumination for computer generated pictures", Communications of the ACM 18(6),
   1975.
.. [5] J. Tessendorf, "Simulating Ocean Water", SIGGRAPH course notes, 2001 (the Jacobian of the
   horizontal displacement as a folding measure).
"""

from __future__ import annotations

import inspect
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from .errors import SceneError


# ---------------------------------------------------------------------------------------------------
# the numpy references (float64), one per mode
def _cos(cos_i) -> np.ndarray:
    return np.clip(np.asarray(cos_i, np.float64), 0.0, 1.0)


def fresnel_power(cos_i, p: float, clamp: float = 1.0) -> np.ndarray:
    """The thesis' term ``pow(1 + dot(I, N), p) = (1 - cos(theta_i))^p`` (``I`` points eye -> surface).

    ``cos_i = -dot(I, N)`` as it comes, in [-1, 1]. With ``clamp`` (``shading.fresnel_clamp``, the
    port's default) the cosine is clipped to [0, 1] first, so F stays in [0, 1]. Without it the term is
    the thesis' as written: a normal facing away from the eye (a bumped normal on a wave's back,
    ``cos_i < 0``) gives ``1 - cos_i > 1`` and F > 1, which the colour's lerp then extrapolates.
    ``p = 0`` gives 1 everywhere (numpy's ``0^0 = 1``; the shader special-cases GLSL's undefined
    ``pow(0, 0)``).
    """
    c = _cos(cos_i) if clamp else np.clip(np.asarray(cos_i, np.float64), -1.0, 1.0)
    return (1.0 - c) ** float(p)


def fresnel_schlick(cos_i, eta: float) -> np.ndarray:
    """Schlick's approximation ``F0 + (1 - F0)(1 - cos)^5`` with ``F0 = ((eta - 1)/(eta + 1))^2`` ([2]_)."""
    f0 = ((eta - 1.0) / (eta + 1.0)) ** 2
    return f0 + (1.0 - f0) * (1.0 - _cos(cos_i)) ** 5


def fresnel_exact(cos_i, eta: float) -> np.ndarray:
    """Unpolarised Fresnel reflectance from air into a dielectric of relative index ``eta`` >= 1.

    Parameters
    ----------
    cos_i : array_like
        Cosine of the incidence angle, clipped to [0, 1].
    eta : float
        Relative index of refraction (water against air: the scene's ``water.ior``).

    Returns
    -------
    ndarray
        ``F`` in [0, 1]: 1 at grazing incidence, ``((eta-1)/(eta+1))^2`` at normal incidence.

    Notes
    -----
    Snell: ``sin^2 theta_t = sin^2 theta_i / eta^2`` (no total internal reflection from the air side);
    ``r_s = (cos_i - eta cos_t) / (cos_i + eta cos_t)``, ``r_p = (eta cos_i - cos_t) / (eta cos_i + cos_t)``,
    ``F = (r_s^2 + r_p^2) / 2`` ([1]_ eq. 1.5.20; [3]_ §9.3.1).
    """
    c = _cos(cos_i)
    sin2_t = (1.0 - c * c) / (eta * eta)
    cos_t = np.sqrt(np.maximum(1.0 - sin2_t, 0.0))
    rs = (c - eta * cos_t) / (c + eta * cos_t)  # perpendicular polarisation
    rp = (eta * c - cos_t) / (eta * c + cos_t)  # parallel polarisation
    return 0.5 * (rs * rs + rp * rp)


def foam_heuristic(frame, breaking: float = 0.0) -> np.ndarray:
    """The thesis' per-vertex foam factor ``dot((0, 1, 0), N_vertex)`` (1 = clear water): tilted flanks
    get foam. With ``breaking`` (``waves.steepness_mode = "break"``) a vertex where the surface folds
    (``J <= 0``, a breaking crest, [5]_) is full foam too."""
    h = np.asarray(frame.foam_heuristic, np.float64)
    if breaking:
        h = np.where(np.asarray(frame.jacobian, np.float64) <= 0.0, 0.0, h)
    return h


def foam_folding(frame, threshold: float) -> np.ndarray:
    """``clamp(J / threshold, 0, 1)`` per vertex, ``J`` the Jacobian of the horizontal displacement
    ([5]_): full foam where the surface folds (``J <= 0``), none where ``J >= threshold``."""
    return np.clip(np.asarray(frame.jacobian, np.float64) / threshold, 0.0, 1.0)


def foam_off(frame) -> np.ndarray:
    """No foam: the factor is 1 at every vertex."""
    return np.ones(len(frame.rest_positions))


def fog_exp2(radiance, exponent, colour) -> tuple[np.ndarray, np.ndarray]:
    """The exp2 distance fog: ``f = exp2(-|e|)``, ``mix(colour, radiance, f)``; returns (radiance, f).

    ``exponent`` is the interpolated per-vertex ``|P - E| * fog_density`` (M,), ``radiance`` (M, 3).
    """
    f = np.exp2(-np.abs(np.asarray(exponent, np.float64)))
    fc = np.asarray(colour, np.float64)
    return fc + (np.asarray(radiance, np.float64) - fc) * f[:, None], f


def fog_off(radiance, exponent) -> tuple[np.ndarray, np.ndarray]:
    """No fog: the radiance unchanged and a fog factor of 1."""
    return np.asarray(radiance, np.float64), np.ones(np.shape(exponent))


def specular_phong(radiance, I, N, ks: float, shininess: float, light_colour, sun,
                   sun_position=(0.0, 0.0, 0.0, 0.0), P=None) -> np.ndarray:
    """The Phong glint ([4]_): ``radiance + ks L max(-I.R_l, 0)^n``, ``R_l = 2 (N.S) N - S`` with ``S``
    the unit direction towards the sun and ``L`` the light colour. ``S = sun`` for a sun at infinity;
    with ``sun_position = (x, y, z, 1)`` (``sun.model = "position"``, the thesis' sunPosition) it is
    ``normalize(sun_position.xyz - P)`` per point ``P`` (M, 3)."""
    S = np.asarray(sun, np.float64)
    sp = np.asarray(sun_position, np.float64)
    if sp[3] > 0.5:
        if P is None:
            raise ValueError("a sun at a position needs the shaded points P")
        S = sp[:3] - np.asarray(P, np.float64)
        S = S / np.linalg.norm(S, axis=-1, keepdims=True)
        Rl = 2.0 * np.einsum("ij,ij->i", N, S)[:, None] * N - S
        s = np.maximum(-np.einsum("ij,ij->i", I, Rl), 0.0) ** shininess
        return np.asarray(radiance, np.float64) + ks * np.asarray(light_colour, np.float64) * s[:, None]
    Rl = 2.0 * (N @ S)[:, None] * N - S
    s = np.maximum(-np.einsum("ij,ij->i", I, Rl), 0.0) ** shininess
    return np.asarray(radiance, np.float64) + ks * np.asarray(light_colour, np.float64) * s[:, None]


def specular_off(radiance, I, N) -> np.ndarray:
    """No highlight: the radiance unchanged."""
    return np.asarray(radiance, np.float64)


# ---------------------------------------------------------------------------------------------------
# the declarations
def filter_kwargs(function: Callable, **kwargs) -> dict:
    """The entries of ``kwargs`` that ``function`` accepts as keyword arguments (colour-science's rule)."""
    names = inspect.signature(function).parameters
    return {k: v for k, v in kwargs.items() if k in names}


@dataclass(frozen=True)
class Param:
    """One parameter of a term: the reference's argument ``name``, the GLSL ``uniform`` it feeds, the
    scene ``keys`` (``section.key``) it is made of, and ``value(frame)``, its value for a Frame."""

    name: str
    uniform: str
    keys: tuple[str, ...]
    value: Callable[[Any], Any]


def _scene_key(name: str, uniform: str, dotted: str) -> Param:
    """A parameter that is one scene key, as the Frame's scene holds it."""
    section, key = dotted.split(".")
    return Param(name, uniform, (dotted,), lambda frame: getattr(getattr(frame.scene, section), key))


def _unit(v) -> np.ndarray:
    d = np.asarray(v, np.float64)
    return d / np.linalg.norm(d)


@dataclass(frozen=True)
class Mode:
    """One mode of a term: the integer of its GLSL define, its numpy reference, the term's parameters
    it reads (by name; the GLSL compiler drops the others' uniforms) and the Frame's per-vertex fields
    it reads."""

    value: int
    reference: Callable
    reads: tuple[str, ...] = ()
    fields: tuple[str, ...] = ()


@dataclass(frozen=True)
class ShadingTerm:
    """A fidelity switch of the shading (see the module docs).

    ``key`` is the scene key (``[shading] key``) and, upper-cased, the prefix of its GLSL defines;
    ``modes`` are in the schema's order; ``default`` is the scene default, ``base`` the judge's exact or
    absent starting point.
    """

    key: str
    doc: str
    modes: dict[str, Mode]
    default: str
    base: str
    params: tuple[Param, ...] = ()

    def __post_init__(self):
        for m in (self.default, self.base):
            self.mode(m)
        names = {p.name for p in self.params}
        for name, m in self.modes.items():
            if not set(m.reads) <= names:
                raise ValueError(f"shading.{self.key} = {name} reads unknown parameters "
                                 f"{sorted(set(m.reads) - names)}")
        if len({m.value for m in self.modes.values()}) != len(self.modes):
            raise ValueError(f"shading.{self.key}: two modes share one define value")

    @property
    def choices(self) -> tuple[str, ...]:
        return tuple(self.modes)

    @property
    def methods(self) -> dict[str, Callable]:
        """The registry mode -> numpy reference."""
        return {k: m.reference for k, m in self.modes.items()}

    @property
    def define(self) -> str:
        """The define that selects the mode in the water programs, e.g. ``FRESNEL_MODEL``."""
        return f"{self.key.upper()}_MODEL"

    @property
    def mode_defines(self) -> dict[str, int]:
        """Each mode's define, ``{"FRESNEL_POWER": 0, ...}``: what the GLSL compares ``define`` against."""
        return {f"{self.key.upper()}_{k.upper()}": m.value for k, m in self.modes.items()}

    @property
    def scene_keys(self) -> tuple[str, ...]:
        """Every scene key the term reads: its switch and the keys behind its parameters."""
        keys = [f"shading.{self.key}"]
        for p in self.params:
            keys += [k for k in p.keys if k not in keys]
        return tuple(keys)

    def mode(self, name: str) -> Mode:
        """The declaration of mode ``name``.

        Raises
        ------
        SceneError
            ``name`` is not a mode of this term (the message names the key and the allowed modes).
        """
        m = self.modes.get(name) if isinstance(name, str) else None
        if m is None:
            raise SceneError("unknown value", key=f"shading.{self.key}", value=name,
                             allowed=" | ".join(self.modes))
        return m

    def uniforms(self, mode: str) -> tuple[str, ...]:
        """The uniforms ``mode`` reads (the program's active ones among this term's)."""
        reads = self.mode(mode).reads
        return tuple(p.uniform for p in self.params if p.name in reads)

    def arguments(self, frame) -> dict[str, Any]:
        """Every parameter's value for ``frame``, by name (what the references take as keywords)."""
        return {p.name: p.value(frame) for p in self.params}

    def __call__(self, mode: str, *args, **kwargs):
        """The reference of ``mode`` on ``args``; of ``kwargs`` it gets the ones it accepts."""
        f = self.mode(mode).reference
        return f(*args, **filter_kwargs(f, **kwargs))

    def on(self, frame, *args):
        """The reference of the Frame's mode of this term, with the Frame's parameters."""
        return self(getattr(frame.shading, self.key), *args, **self.arguments(frame))


FRESNEL = ShadingTerm(
    key="fresnel", doc="Fresnel model",
    modes={"power": Mode(0, fresnel_power, reads=("p", "clamp")),
           "schlick": Mode(1, fresnel_schlick, reads=("eta",)),
           "exact": Mode(2, fresnel_exact, reads=("eta",))},
    default="power", base="exact",
    params=(_scene_key("p", "fresnelPower", "shading.fresnel_power"),
            Param("clamp", "fresnelClamp", ("shading.fresnel_clamp",),
                  lambda frame: float(bool(frame.scene.shading.fresnel_clamp))),
            _scene_key("eta", "eta", "water.ior")))

# The switch of the thesis' unclamped power term (read by FRESNEL's power mode only): its default, here
# once, and the schema's [shading] fresnel_clamp declaration takes it.
FRESNEL_CLAMP_DEFAULT = True
FRESNEL_CLAMP_DOC = ("power Fresnel: clip cos(theta_i) to [0, 1] (true, the port's choice) or use the "
                     "thesis' pow(1 + dot(I, N), p) as written, > 1 on back-facing bumped normals")

FOAM = ShadingTerm(
    key="foam", doc="foam model",
    modes={"heuristic": Mode(0, foam_heuristic, reads=("breaking",), fields=("foam_heuristic", "jacobian")),
           "off": Mode(1, foam_off),
           "folding": Mode(2, foam_folding, reads=("threshold",), fields=("jacobian",))},
    default="heuristic", base="off",
    params=(_scene_key("threshold", "foamThreshold", "shading.foam_threshold"),
            Param("breaking", "foamBreaking", ("waves.steepness_mode",),
                  lambda frame: float(frame.scene.waves.steepness_mode == "break"))))

FOG = ShadingTerm(
    key="fog", doc="fog model",
    modes={"exp2": Mode(1, fog_exp2, reads=("density", "colour")),
           "off": Mode(0, fog_off)},
    default="exp2", base="off",
    params=(_scene_key("density", "fogDensity", "shading.fog_density"),
            _scene_key("colour", "fogColour", "shading.fog_colour")))

SPECULAR = ShadingTerm(
    key="specular", doc="sun highlight model",
    modes={"phong": Mode(1, specular_phong, reads=("ks", "shininess", "light_colour", "sun", "sun_position")),
           "off": Mode(0, specular_off)},
    default="phong", base="off",
    params=(_scene_key("ks", "ks", "shading.ks"),
            _scene_key("shininess", "shininess", "shading.shininess"),
            Param("light_colour", "lightColour", ("sun.colour", "sun.intensity", "shading.light_colour"),
                  lambda frame: frame.light_colour),
            Param("sun", "sunDirection", ("sun.direction",), lambda frame: _unit(frame.sun_direction)),
            Param("sun_position", "sunPosition", ("sun.model", "sun.position"),
                  lambda frame: np.array([*frame.scene.sun.position,
                                          float(frame.scene.sun.model == "position")]))))

# The registry of the terms, in the order of the schema's [shading] section.
TERMS: dict[str, ShadingTerm] = {t.key: t for t in (FRESNEL, FOAM, FOG, SPECULAR)}

# Every term in its exact or absent mode: where the judge starts (``section__key`` as Scene.with_values).
BASE: dict[str, str] = {f"shading__{k}": t.base for k, t in TERMS.items()}

FRESNEL_METHODS = FRESNEL.methods
FOAM_METHODS = FOAM.methods
FOG_METHODS = FOG.methods
SPECULAR_METHODS = SPECULAR.methods


def fresnel(cos_i, method: str = FRESNEL.base, **kwargs) -> np.ndarray:
    """F(cos) by ``method`` of :data:`FRESNEL_METHODS`; ``kwargs``: ``p`` (power), ``eta`` (the others)."""
    return FRESNEL(method, cos_i, **kwargs)


def foam_factor(frame, method: str = FOAM.base, **kwargs) -> np.ndarray:
    """The per-vertex foam factor of ``frame`` by ``method`` of :data:`FOAM_METHODS` (``threshold``)."""
    return FOAM(method, frame, **kwargs)


def fog(radiance, exponent, method: str = FOG.base, **kwargs) -> tuple[np.ndarray, np.ndarray]:
    """(fogged radiance, fog factor) by ``method`` of :data:`FOG_METHODS` (``colour``)."""
    return FOG(method, radiance, exponent, **kwargs)


def specular(radiance, I, N, method: str = SPECULAR.base, **kwargs) -> np.ndarray:
    """The radiance with the highlight of ``method`` of :data:`SPECULAR_METHODS` (``ks``, ``shininess``,
    ``light_colour``, ``sun``)."""
    return SPECULAR(method, radiance, I, N, **kwargs)
