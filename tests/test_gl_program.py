"""GLSL loading: includes and defines expand with a line map; errors name the .glsl file and line; no EGL
gives a one-line GLContextError (and exit code 4 from the CLI), never a traceback."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

import pytest

from realtime.errors import ShaderError
from realtime.gl.program import expand

VS = """#version 330 core
in vec3 p;
void main() { gl_Position = vec4(p, 1.0); }
"""


def write(d, name, text):
    (d / name).write_text(textwrap.dedent(text))
    return d / name


def test_expand_maps_every_line_to_its_file(tmp_path):
    write(tmp_path, "inc.glsl", "float f() {\n    return FOO;\n}\n")
    write(tmp_path, "main.glsl", '#version 330 core\n#include "inc.glsl"\n#include "inc.glsl"\nout vec4 c;\n'
          "void main() { c = vec4(f()); }\n")
    src = expand(tmp_path / "main.glsl", {"FOO": 1.5, "N": 3})
    lines = src.text.splitlines()
    assert lines[0] == "#version 330 core"
    assert lines[1:3] == ["#define FOO 1.5", "#define N 3"]
    # the include is expanded once (include-guard semantics) and every line knows its origin
    assert src.text.count("float f()") == 1
    i = lines.index("    return FOO;")
    assert src.where(i + 1) == (str(tmp_path / "inc.glsl"), 2)
    j = lines.index("void main() { c = vec4(f()); }")
    assert src.where(j + 1) == (str(tmp_path / "main.glsl"), 5)


def test_missing_include_and_missing_version(tmp_path):
    write(tmp_path, "a.glsl", '#version 330 core\n#include "nope.glsl"\n')
    with pytest.raises(ShaderError, match=r"nope\.glsl: shader file not found \(included from .*a\.glsl:2\)"):
        expand(tmp_path / "a.glsl")
    write(tmp_path, "b.glsl", "// comment first is fine\nin vec3 p;\n")
    with pytest.raises(ShaderError, match=r"b\.glsl:2: the first directive must be #version"):
        expand(tmp_path / "b.glsl")
    write(tmp_path, "c.glsl", '#version 330 core\n#include "d.glsl"\n')
    write(tmp_path, "d.glsl", '#include "c.glsl"\n')
    with pytest.raises(ShaderError, match=r"d\.glsl:1: circular #include of c\.glsl"):
        expand(tmp_path / "c.glsl")


@pytest.fixture(scope="module")
def ctx(gl_ctx):
    return gl_ctx


@pytest.mark.gl
def test_compile_error_names_the_included_file_and_line(ctx, tmp_path):
    from realtime.gl import build_program

    write(tmp_path, "vs.glsl", VS)
    write(tmp_path, "helpers.glsl", "vec3 helper() {\n    return vec3(1.0);\n}\nvec3 broken() {\n"
          "    return undefined_symbol;\n}\n")
    write(tmp_path, "fs.glsl", '#version 330 core\n#include "helpers.glsl"\nout vec4 c;\n'
          "void main() { c = vec4(broken(), 1.0); }\n")
    with pytest.raises(ShaderError) as ei:
        build_program(ctx, tmp_path / "vs.glsl", tmp_path / "fs.glsl", defines={"A": 1})
    first = str(ei.value).splitlines()[0]
    # the error is on line 5 of helpers.glsl, which is line 8 of the expanded text (after #define A)
    assert first.startswith(f"{tmp_path / 'helpers.glsl'}:5"), first
    assert "undefined_symbol" in first


@pytest.mark.gl
def test_error_in_the_top_file_and_link_errors(ctx, tmp_path):
    from realtime.gl import build_program

    write(tmp_path, "vs.glsl", VS)
    write(tmp_path, "fs.glsl", "#version 330 core\nout vec4 c;\n\nvoid main() {\n    c = vec4(1.0) +;\n}\n")
    with pytest.raises(ShaderError) as ei:
        build_program(ctx, tmp_path / "vs.glsl", tmp_path / "fs.glsl")
    assert str(ei.value).splitlines()[0].startswith(f"{tmp_path / 'fs.glsl'}:5")
    write(tmp_path, "fs2.glsl", "#version 330 core\nout vec4 c;\nvec3 nowhere();\n"
          "void main() { c = vec4(nowhere(), 1.0); }\n")
    with pytest.raises(ShaderError, match=r"link error: .*nowhere"):
        build_program(ctx, tmp_path / "vs.glsl", tmp_path / "fs2.glsl")


@pytest.mark.gl
def test_the_shipped_shaders_compile(ctx):
    from realtime.gl import Renderer

    r = Renderer(ctx)
    for name in ("sky", "water", "water_gp", "trivial"):
        assert r.program(name) is not None
    r.release()


@pytest.mark.gl
def test_every_fidelity_configuration_is_its_own_program(ctx):
    # the switches are compiled in (FRESNEL_MODEL ...): each of the 3 x 3 x 2 x 2 configurations links
    # for both water pairs, is cached, and a compiled-out model leaves its inputs inactive
    import itertools

    from realtime.gl import Renderer
    from realtime.gl.renderer import FOAM_MODES, FOG_MODES, FRESNEL_MODES, SPECULAR_MODES

    r = Renderer(ctx)
    seen = set()
    for fr, fo, fg, sp in itertools.product(FRESNEL_MODES, FOAM_MODES, FOG_MODES, SPECULAR_MODES):
        sw = {"fresnel": fr, "foam": fo, "fog": fg, "specular": sp}
        for name, waves in (("water", 0), ("water_gp", 8)):
            p = r.program(name, wave_count=waves, switches=sw)
            assert p is r.program(name, wave_count=waves, switches=dict(sw))
            seen.add(id(p))
            assert ("eta" in p) == (fr != "power")
            assert ("fogColour" in p) == (fg == "exp2")
            assert ("shininess" in p) == (sp == "phong")
        g = r.program("water", switches=sw)
        assert ("inJacobian" in g) == (fo == "folding") and ("inFoamHeuristic" in g) == (fo == "heuristic")
    assert len(seen) == 2 * 36
    assert r.program("water") is r.program("water", switches={"fresnel": "power"})  # scene defaults
    r.release()


def test_fidelity_defines_name_the_bad_switch():
    from realtime.gl.renderer import fidelity_defines

    assert fidelity_defines() == {"FRESNEL_MODEL": 0, "FOAM_MODEL": 0, "FOG_MODEL": 1, "SPECULAR_MODEL": 1}
    assert fidelity_defines({"fresnel": "exact", "foam": "off"})["FRESNEL_MODEL"] == 2
    with pytest.raises(ValueError, match="unknown fidelity switch 'fresnell'"):
        fidelity_defines({"fresnell": "exact"})
    with pytest.raises(ValueError, match=r"shading.fog = 'exp' is not one of off, exp2"):
        fidelity_defines({"fog": "exp"})


CLI = "import sys; from ocean_ref.cli import main; sys.argv[0] = 'ocean-ref'; main()"


def _no_egl_env():
    # libglvnd finds its EGL vendors through these JSON files: pointing it at none leaves EGL without a
    # driver, as on a machine where Mesa's EGL is not installed
    env = dict(os.environ)
    env["__EGL_VENDOR_LIBRARY_FILENAMES"] = os.devnull
    env.pop("__EGL_VENDOR_LIBRARY_DIRS", None)
    return env


def test_no_egl_is_a_one_line_gl_context_error():
    code = ("from realtime.gl import headless_context\n"
            "from realtime.errors import GLContextError\n"
            "try:\n    headless_context()\nexcept GLContextError as e:\n"
            "    print('MSG', str(e)); raise SystemExit(7)\n")
    p = subprocess.run([sys.executable, "-c", code], env=_no_egl_env(), capture_output=True, text=True,
                       timeout=60)
    assert p.returncode == 7, p.stderr
    msg = p.stdout.strip()
    assert msg.startswith("MSG cannot create a headless OpenGL context through EGL")
    assert "\n" not in msg and "install an EGL driver" in msg


def test_capture_without_egl_exits_4_with_one_line(repo_root, tmp_path):
    p = subprocess.run([sys.executable, "-c", CLI, "capture", str(repo_root / "scenes/sines.toml"),
                        "--out", str(tmp_path / "x.exr"), "--size", "32x18"],
                       env=_no_egl_env(), capture_output=True, text=True, timeout=120, cwd=repo_root)
    assert p.returncode == 4, (p.stdout, p.stderr)
    err = [s for s in p.stderr.splitlines() if s.startswith("ocean-ref: error:")]
    assert len(err) == 1 and "EGL" in err[0], p.stderr
    assert "Traceback" not in p.stderr
    assert not (tmp_path / "x.exr").exists()
