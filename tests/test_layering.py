"""Layering: ``realtime`` never imports ``ocean_ref``; the viewer's control never imports its window.

Each import check runs in a child process (this test process has imported both packages already):
the child imports the modules and reports its ``sys.modules``. A static pass over the sources catches
imports inside functions, which an import-time check cannot see.
"""

from __future__ import annotations

import ast
import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

# Import the given modules (or, with "--walk", every module of the realtime package found by
# pkgutil) and print the imported names and the final sys.modules as JSON.
_CHILD = r"""
import importlib, json, pkgutil, sys
names = sys.argv[1:]
if names == ["--walk"]:
    import realtime
    names = sorted(m.name for m in pkgutil.walk_packages(realtime.__path__, "realtime."))
for n in names:
    importlib.import_module(n)
print(json.dumps({"imported": names, "modules": sorted(sys.modules)}))
"""


def _child(*names: str) -> dict:
    p = subprocess.run([sys.executable, "-c", _CHILD, *names], cwd=ROOT, capture_output=True, text=True,
                       timeout=300)
    assert p.returncode == 0, p.stderr[-2000:]
    return json.loads(p.stdout.strip().splitlines()[-1])


def _of(package: str, modules) -> list[str]:
    return [m for m in modules if m == package or m.startswith(package + ".")]


def test_importing_every_realtime_module_loads_no_ocean_ref_module():
    rec = _child("--walk")
    imported = set(rec["imported"])
    # the walk found the real modules, subpackages included (a broken walk would pass vacuously)
    for name in ("realtime.scene", "realtime.ocean", "realtime.gl.renderer", "realtime.waves.base",
                 "realtime.waves.lifecycle", "realtime.waves.lifecycle_strategy", "realtime.viewer.control",
                 "realtime.viewer.window"):
        assert name in imported, name
    assert set(_of("realtime", rec["modules"])) >= imported
    assert _of("ocean_ref", rec["modules"]) == []


def _ocean_ref_imports(source: str, filename: str) -> list[str]:
    """``file:line name`` of every absolute import of ``ocean_ref`` in ``source``, at any depth."""
    found = []
    for node in ast.walk(ast.parse(source, filename)):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0:
            names = [node.module or ""]
        else:
            continue
        found += [f"{filename}:{node.lineno} {n}" for n in names
                  if n == "ocean_ref" or n.startswith("ocean_ref.")]
    return found


def test_no_realtime_source_imports_ocean_ref_even_inside_a_function():
    files = sorted((ROOT / "realtime").rglob("*.py"))
    assert len(files) > 30
    offenders = [hit for path in files
                 for hit in _ocean_ref_imports(path.read_text(), str(path.relative_to(ROOT)))]
    assert offenders == []


def test_the_static_check_sees_an_ocean_ref_import():
    src = "import os\ndef f():\n    from ocean_ref.metrics import compute\n    import ocean_ref, numpy\n"
    assert _ocean_ref_imports(src, "x.py") == ["x.py:3 ocean_ref.metrics", "x.py:4 ocean_ref"]


def test_the_viewer_control_loads_no_window_and_no_gl():
    # keys, navigation, parameter steps and the HUD text work without a display: importing them
    # (and building the strategy registry the control reads) loads neither glfw nor ModernGL
    rec = _child("realtime.viewer.keys", "realtime.viewer.nav", "realtime.viewer.hud",
                 "realtime.viewer.control", "realtime.waves")
    mods = rec["modules"]
    assert "realtime.viewer.control" in mods
    for forbidden in ("glfw", "moderngl", "realtime.gl", "realtime.viewer.window", "realtime.viewer.display"):
        assert _of(forbidden, mods) == [], forbidden
