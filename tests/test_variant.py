"""Variant choice: a usable libLLVM 19, the aborting libLLVM 15 caught in a child, and the scalar fallback."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from ocean_ref.errors import VariantError
from ocean_ref.variant import choose_variant, libllvm_candidates, pick_libllvm, probe

LLVM15 = "/usr/lib/x86_64-linux-gnu/libLLVM-15.so.1"
ROOT = Path(__file__).resolve().parents[1]
NEW = pick_libllvm()

pytestmark = pytest.mark.mitsuba


def _env(path: str | None) -> dict:
    env = dict(os.environ)
    env.pop("DRJIT_LIBLLVM_PATH", None)
    if path is not None:
        env["DRJIT_LIBLLVM_PATH"] = path
    return env


def test_candidates_are_newest_first_and_pick_is_at_least_16():
    c = libllvm_candidates()
    assert [m for m, _ in c] == sorted((m for m, _ in c), reverse=True)
    if NEW is not None:
        assert any(p == NEW and m >= 16 for m, p in c)
    assert pick_libllvm(min_major=1000) is None


@pytest.mark.skipif(NEW is None, reason="no libLLVM >= 16 on this machine")
def test_probe_with_a_usable_libllvm():
    r = probe(env=_env(NEW), use_cache=False)
    assert r.llvm and r.llvm_major >= 16
    assert "llvm_ad_rgb" in r.available and r.available[-1] == "scalar_rgb"


@pytest.mark.skipif(not Path(LLVM15).exists(), reason="libLLVM 15 not installed")
def test_probe_survives_the_llvm15_abort():
    r = probe(env=_env(LLVM15), use_cache=False)
    assert not r.llvm and r.llvm_major == 15
    assert "signal 6" in r.detail and "LLVM ERROR" in r.detail
    assert r.available == ("scalar_rgb",)


_CHILD = r"""
import json, sys
from ocean_ref.variant import choose_variant
from ocean_ref.errors import VariantError
v, msg = choose_variant("auto")
try:
    choose_variant("llvm_ad_rgb"); err = ""
except VariantError as e:
    err = str(e)
import mitsuba as mi
mi.set_variant(v)
print(json.dumps({"variant": v, "msg": msg, "err": err}))
"""


def _child(path: str | None) -> dict:
    r = subprocess.run([sys.executable, "-c", _CHILD], capture_output=True, text=True, env=_env(path),
                       cwd=ROOT, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    return json.loads(r.stdout.strip().splitlines()[-1])


@pytest.mark.skipif(not Path(LLVM15).exists(), reason="libLLVM 15 not installed")
def test_choose_variant_falls_back_to_scalar_with_a_warning_under_llvm15():
    out = _child(LLVM15)  # the user forced the bad library: respected, probed, not crashed
    assert out["variant"] == "scalar_rgb"
    assert out["msg"].startswith("warning:") and "slow" in out["msg"] and "libLLVM 15" in out["msg"]
    assert "llvm_ad_rgb is not usable" in out["err"] and "available: scalar_rgb" in out["err"]


@pytest.mark.skipif(NEW is None, reason="no libLLVM >= 16 on this machine")
def test_unset_path_prefers_the_newest_libllvm():
    out = _child(None)  # ocean_ref.variant sets DRJIT_LIBLLVM_PATH before drjit is imported
    assert out["variant"] in ("llvm_ad_rgb", "cuda_ad_rgb") and out["err"] == ""


def test_requested_variants():
    assert choose_variant("scalar_rgb")[0] == "scalar_rgb"
    with pytest.raises(VariantError, match="unknown Mitsuba variant 'llvm_rgb'; allowed: auto"):
        choose_variant("llvm_rgb")
    if not probe().cuda:
        with pytest.raises(VariantError, match="cuda_ad_rgb is not usable here.*available: "):
            choose_variant("cuda_ad_rgb")


def test_probe_is_cached_per_process():
    a = probe()
    b = probe()
    assert a is b
