"""Start-up: the commands a user runs first load none of the heavy libraries.

Not a timing test (speed is measured by ``ocean-ref bench startup`` as a ratio to ``python -c pass``):
each command runs in a child process, and the names in its ``sys.modules`` at exit are checked.
"""

from __future__ import annotations

import importlib.util

import pytest

from ocean_ref.bench.startup import HEAVY_MODULES, SCENE, _top_level_imports, commands, heavy_loaded, probe

# the libraries the start-up must not load, by their real (top-level) module names
NAMED_HEAVY = {"colour", "matplotlib", "mitsuba", "drjit", "moderngl", "OpenEXR", "scipy"}


def test_the_heavy_list_names_real_installed_modules():
    # a misspelt name would make every check below pass vacuously
    assert NAMED_HEAVY <= set(HEAVY_MODULES)
    for name in HEAVY_MODULES:
        assert importlib.util.find_spec(name) is not None, name


def test_every_subcommand_help_is_probed():
    labels = set(commands())
    for cmd in ("scene", "scene-format", "capture", "view", "render", "compare", "bench"):
        assert f"ocean-ref {cmd} --help" in labels
    assert "ocean-ref --help" in labels and f"ocean-ref scene scenes/{SCENE.name}" in labels


@pytest.mark.parametrize("label", list(commands()))
def test_startup_commands_load_no_heavy_module(label):
    rec = probe(commands()[label])
    assert rec["code"] == 0, label
    assert "ocean_ref.cli" in rec["modules"]  # the probe really ran the command
    assert heavy_loaded(rec["modules"]) == [], label


def test_the_probe_sees_a_heavy_import(tmp_path):
    # a command that needs the heavy libraries loads them, and the probe reports it: a capture renders
    # with ModernGL and writes OpenEXR
    out = tmp_path / "frame.exr"
    rec = probe(["capture", str(SCENE), "--out", str(out), "--size", "32x18"])
    assert rec["code"] == 0 and out.is_file()
    assert {"moderngl", "OpenEXR"} <= set(heavy_loaded(rec["modules"]))


def test_importtime_lines_are_read_at_the_top_level_only():
    # python -X importtime: "self | cumulative | name", nested imports indented by two spaces a level
    err = """import time: self [us] | cumulative | imported package
import time:       827 |       8470 |     pathlib
import time:      1103 |      16102 | site
import time:       643 |       5039 |   subprocess
import time:      5571 |    1149322 | ocean_ref.cli
ocean-ref: error: not an importtime line
"""
    assert _top_level_imports(err) == {"site": 16102, "ocean_ref.cli": 1149322}
    assert heavy_loaded(["colour.plotting", "numpy", "scipy.sparse", "scipyx"]) == ["colour", "scipy"]
