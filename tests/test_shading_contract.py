"""The shading contract (realtime/shading_terms.py): its declarations, its numpy references, and every
(term, mode) through both renderers on the same Frame.

The cross-renderer test switches one term at a time from the base shading (every term exact or absent,
as the judge does) and compares the GL renderer with the Mitsuba twin's matched mode, which shades the
same Frame with the contract's numpy references at its own ray-traced hits.
"""

from __future__ import annotations

import re
import subprocess
import sys

import numpy as np
import pytest

from realtime.errors import SceneError
from realtime.scene import SCHEMA
from realtime.shading_terms import (
    BASE,
    FOG,
    FRESNEL,
    SPECULAR,
    TERMS,
    Mode,
    Param,
    ShadingTerm,
    foam_factor,
    fog,
    fresnel,
    specular,
)

CASES = [(k, m) for k, t in TERMS.items() for m in t.choices]


# ---------------------------------------------------------------------------------------------------
# the declarations
def test_the_schema_and_the_base_shading_are_the_contracts():
    for key, term in TERMS.items():
        k = SCHEMA["shading"][key]
        assert (k.choices, k.default, k.doc) == (term.choices, term.default, term.doc)
        assert term.base in term.choices and term.default in term.choices
    assert BASE == {f"shading__{k}": t.base for k, t in TERMS.items()}
    # the judge's base: the exact Fresnel term, every other term absent
    assert BASE == {"shading__fresnel": "exact", "shading__foam": "off", "shading__fog": "off",
                    "shading__specular": "off"}


def test_every_parameter_is_a_scene_key_and_feeds_its_own_uniform():
    uniforms = [p.uniform for t in TERMS.values() for p in t.params]
    assert len(uniforms) == len(set(uniforms))  # one term per uniform
    for term in TERMS.values():
        assert term.scene_keys[0] == f"shading.{term.key}"
        for key in term.scene_keys:
            section, name = key.split(".")
            assert name in SCHEMA[section], key
    assert FRESNEL.scene_keys == ("shading.fresnel", "shading.fresnel_power", "shading.fresnel_clamp",
                                  "water.ior")
    assert FRESNEL.uniforms("power") == ("fresnelPower", "fresnelClamp")
    assert FRESNEL.uniforms("exact") == ("eta",)
    assert SPECULAR.uniforms("off") == () and FOG.uniforms("exp2") == ("fogDensity", "fogColour")


def test_the_parameters_take_the_frames_values(repo_root):
    from realtime.gl.synthetic import grid_frame
    from realtime.scene import load_scene

    sc = load_scene(repo_root / "scenes" / "storm.toml", ["shading.fresnel_power=3.5", "water.ior=1.5",
                                                          "sun.intensity=2.0"])
    f = grid_frame(sc, n=4)
    assert FRESNEL.arguments(f) == {"p": 3.5, "clamp": 1.0, "eta": 1.5}
    a = SPECULAR.arguments(f)
    np.testing.assert_allclose(a["light_colour"], 2.0 * np.asarray(sc.sun.colour))
    assert np.linalg.norm(a["sun"]) == pytest.approx(1.0, abs=1e-15)
    assert FOG.arguments(f)["colour"] == sc.shading.fog_colour == (0.55, 0.6, 0.65)


def test_the_glsl_names_only_defines_the_contract_declares(repo_root):
    # an undefined macro in "#if FOAM_MODEL == FOAM_FOLDIN" evaluates to 0 without an error: every
    # FRESNEL_/FOAM_/FOG_/SPECULAR_ name in the shaders must be one of the contract's defines
    from realtime.gl.switches import DEFINES

    known = set(DEFINES) | {t.define for t in TERMS.values()}
    pattern = re.compile(r"\b(?:" + "|".join(k.upper() for k in TERMS) + r")_[A-Z0-9_]+\b")
    used = set()
    for f in sorted((repo_root / "realtime" / "shaders").glob("*.glsl")):
        used |= set(pattern.findall(f.read_text()))
    assert used - known == set()
    assert {t.define for t in TERMS.values()} <= used  # every switch is compiled in somewhere
    assert DEFINES["FRESNEL_POWER"] == FRESNEL.mode("power").value == 0


def test_a_bad_declaration_or_mode_is_refused():
    ref = FRESNEL.mode("power").reference
    with pytest.raises(ValueError, match="reads unknown parameters"):
        ShadingTerm("x", "x", {"a": Mode(0, ref, reads=("q",))}, "a", "a")
    with pytest.raises(ValueError, match="share one define value"):
        ShadingTerm("x", "x", {"a": Mode(0, ref), "b": Mode(0, ref)}, "a", "a")
    with pytest.raises(SceneError, match="'shading.x'"):
        ShadingTerm("x", "x", {"a": Mode(0, ref)}, "a", "b")
    with pytest.raises(SceneError, match=r"'shading.fresnel': unknown value \(got 'shlick'\); allowed: "
                                         r"power \| schlick \| exact"):
        fresnel(0.5, "shlick", eta=1.333)
    assert isinstance(Param("p", "u", ("a.b",), lambda f: 1).value(None), int)


def test_the_contract_imports_only_numpy_and_the_errors():
    # the scene schema imports the contract: the contract must not import the schema (or anything heavy)
    code = ("import sys; import realtime.shading_terms; "
            "print(' '.join(m for m in sys.modules if m.split('.')[0] in "
            "('realtime', 'ocean_ref', 'moderngl', 'mitsuba', 'drjit', 'scipy', 'colour')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert set(out.split()) <= {"realtime", "realtime.errors", "realtime.shading_terms"}, out


# ---------------------------------------------------------------------------------------------------
# the numpy references: known values
def test_fresnel_references_known_values():
    n = 1.333
    f0 = ((n - 1) / (n + 1)) ** 2  # 0.02037
    assert f0 == pytest.approx(0.020373, abs=1e-6)
    for method in ("schlick", "exact"):
        assert fresnel(1.0, method, eta=n) == pytest.approx(f0, rel=1e-12)
        assert fresnel(0.0, method, eta=n) == pytest.approx(1.0, abs=1e-12)
    # exact at 45 degrees: Fresnel's sin/tan form, theta_t = asin(sin(45)/n)
    ti = np.radians(45.0)
    tt = np.arcsin(np.sin(ti) / n)
    want = 0.5 * ((np.sin(ti - tt) / np.sin(ti + tt)) ** 2 + (np.tan(ti - tt) / np.tan(ti + tt)) ** 2)
    assert fresnel(np.cos(ti), "exact", eta=n) == pytest.approx(want, rel=1e-12)
    assert fresnel(0.5, "power", p=2.0) == pytest.approx(0.25)
    assert fresnel(1.0, "power", p=0.0) == 1.0  # p = 0: F = 1 everywhere (the shader's special case)
    # the dispatcher gives each method only the keywords it takes
    assert fresnel(0.5, "power", p=2.0, eta=9.0) == fresnel(0.5, "power", p=2.0)


def test_foam_fog_specular_references_known_values():
    from types import SimpleNamespace

    f = SimpleNamespace(foam_heuristic=np.array([0.9, 0.5]), jacobian=np.array([-1.0, 0.2]),
                        rest_positions=np.zeros((2, 3)))
    np.testing.assert_array_equal(foam_factor(f, "heuristic", threshold=0.4), [0.9, 0.5])
    np.testing.assert_allclose(foam_factor(f, "folding", threshold=0.4), [0.0, 0.5])
    np.testing.assert_array_equal(foam_factor(f, "off", threshold=0.4), [1.0, 1.0])
    c = np.array([[0.2, 0.4, 0.8], [1.0, 1.0, 1.0]])
    out, k = fog(c, np.array([1.0, -2.0]), "exp2", colour=(0.6, 0.6, 0.6))
    np.testing.assert_allclose(k, [0.5, 0.25])  # exp2(-|e|)
    np.testing.assert_allclose(out[0], 0.5 * c[0] + 0.5 * 0.6)
    out, k = fog(c, np.array([1.0, -2.0]), "off", colour=(0.6, 0.6, 0.6))
    assert np.array_equal(out, c) and np.array_equal(k, [1.0, 1.0])
    # Phong: looking along the sun's mirror direction gives ks L exactly, 60 degrees off cos^n(60)
    N = np.array([[0.0, 1.0, 0.0]] * 2)
    S = np.array([0.0, np.sqrt(0.5), -np.sqrt(0.5)])
    I = np.array([[0.0, -np.sqrt(0.5), -np.sqrt(0.5)],
                  [np.sin(np.radians(60.0)), -np.sqrt(0.5) * 0.5, -np.sqrt(0.5) * 0.5]])
    kw = dict(ks=2.0, shininess=10.0, light_colour=(1.0, 0.5, 0.25), sun=S)
    glint = specular(np.zeros((2, 3)), I, N, "phong", **kw)
    np.testing.assert_allclose(glint[0], [2.0, 1.0, 0.5], rtol=1e-12)
    np.testing.assert_allclose(glint[1], np.array([2.0, 1.0, 0.5]) * 0.5 ** 10, rtol=1e-12)
    np.testing.assert_array_equal(specular(c, I, N, "off", **kw), c)


# ---------------------------------------------------------------------------------------------------
# every (term, mode) through both renderers
# Bounds of |GL - matched| per pixel (max over RGB) over the pixels both call water, as the exact-mode
# check of tests/test_twin_matched.py: the mean, the 99th percentile, and the 99th percentile of the
# term's own layer. Without the normal map both shade the same interpolated normals: measured mean
# <= 6.8e-6, p99 <= 6.5e-5, layers p99 <= 8.4e-6 (storm, 160x90, llvmpipe). With the GerstnerPerlin
# normal map, float32 texture coordinates (GL) against float64 (the twin) tilt the bump normal by ~1e-4
# and the glint and the bright sky amplify it: measured mean <= 9.0e-5, p99 <= 4.4e-4, layers p99
# <= 1.4e-4 (the Fresnel layer). The rest of the pixels are internal wave silhouettes, where a last-bit
# difference in the hit moves the triangle.
BOUNDS = {False: {"mean": 2e-5, "p99": 1e-4, "layer_p99": 2e-5},
          True: {"mean": 2e-4, "p99": 1e-3, "layer_p99": 5e-4}}
LAYER = {"fresnel": "fresnel", "foam": "foam", "fog": "fog", "specular": None}
# a term's effect (mean |GL(mode) - GL(base)| over the water) must be this many times the mean bound, so
# that the comparison resolves the term (measured: >= 47x, the fog of the GerstnerPerlin view)
RESOLVES = 10.0


@pytest.fixture(scope="module")
def views(repo_root):
    """Two 160x90 Frames: Gerstner on the CPU (storm) and GerstnerPerlin (GPU displacement, normal map);
    folding foam at a threshold of 0.9 so that a third of the vertices carry foam."""
    from realtime.capture import capture
    from realtime.ocean import build_frame
    from realtime.scene import load_scene

    out = {}
    for name in ("storm", "gerstner_perlin"):
        sc = load_scene(repo_root / "scenes" / f"{name}.toml", ["shading.foam_threshold=0.9"])
        fr = build_frame(sc, size=(160, 90))
        base = fr.with_scene(sc.with_values(**BASE))
        out[name] = (sc, fr, capture(base))
    return out


@pytest.fixture(scope="module")
def twin():
    from ocean_ref.twin import Twin

    return Twin("auto")


@pytest.mark.gl
@pytest.mark.mitsuba
@pytest.mark.parametrize("view", ["storm", "gerstner_perlin"])
@pytest.mark.parametrize(("term", "mode"), CASES)
def test_every_term_and_mode_agrees_between_gl_and_the_numpy_reference(views, twin, view, term, mode):
    from ocean_ref.twin.shading import uses_bump_map
    from realtime.capture import capture
    from tests.test_twin_matched import _silhouette_band

    sc, fr, base = views[view]
    f = fr.with_scene(sc.with_values(**{**BASE, f"shading__{term}": mode}))
    gl = capture(f)
    ref = twin.render(f, "matched", progress=False)
    m_gl, m_mi = gl.layers["mask"] > 0.5, ref.layers["mask"] > 0.5
    assert not ((m_gl != m_mi) & ~_silhouette_band(m_mi)).any(), "water coverage differs off silhouettes"
    both = m_gl & m_mi
    assert both.mean() > 0.3
    bound = BOUNDS[uses_bump_map(f)]
    d = np.abs(gl.rgb.astype(np.float64) - ref.rgb).max(-1)[both]
    assert d.mean() <= bound["mean"], d.mean()
    assert np.percentile(d, 99) <= bound["p99"], np.percentile(d, 99)
    if LAYER[term]:
        e = np.abs(gl.layers[LAYER[term]].astype(np.float64) - ref.layers[LAYER[term]])[both]
        assert np.percentile(e, 99) <= bound["layer_p99"], np.percentile(e, 99)
    effect = np.abs(gl.rgb.astype(np.float64) - base.rgb).max(-1)[both].mean()
    if mode == TERMS[term].base:
        assert effect == 0.0  # the base render itself
    else:
        assert effect >= RESOLVES * bound["mean"], effect
    if term == "fresnel":
        # the GL's F against the contract's formula at the GL's own P and N: float32 rounding only
        # (measured max 6.7e-7)
        P, N = (gl.layers[k][both].astype(np.float64) for k in ("P", "N"))
        I = P - np.asarray(f.camera.eye)
        I /= np.linalg.norm(I, axis=1, keepdims=True)
        F = fresnel(np.maximum(-np.einsum("ij,ij->i", I, N), 0.0), mode, **FRESNEL.arguments(f))
        assert np.abs(F - gl.layers["fresnel"][both]).max() <= 2e-6
