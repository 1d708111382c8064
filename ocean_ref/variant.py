"""Choosing the Mitsuba variant: ``cuda_ad_rgb`` > ``llvm_ad_rgb`` > ``scalar_rgb``, never a crash.

Dr.Jit binds its LLVM backend when ``drjit`` is first imported (docs/renderer-notes.md §8, drjit-core
``llvm_api.cpp``): ``$DRJIT_LIBLLVM_PATH`` if set, else ``libLLVM.so`` on the loader path, else the
newest ``/usr/lib/<triple>/libLLVM*.so.*``. LLVM 15 is accepted by that check but aborts the whole
process (SIGABRT, "Cannot select ... fminimum") on the first kernel using ``dr.minimum``; the abort
cannot be caught. Hence:

1. :func:`prefer_new_libllvm` (run when this module is imported, before anything here imports drjit)
   points ``DRJIT_LIBLLVM_PATH`` at the newest libLLVM >= 16, unless the user set it;
2. :func:`probe` runs a tiny ``dr.minimum``/``dr.maximum`` kernel (and a CUDA kernel) in a *child*
   process, so an abort only kills the child; the result is cached per process;
3. :func:`choose_variant` picks the fastest usable variant, or raises :class:`VariantError` for a
   requested variant that is not usable, naming those that are.
"""

from __future__ import annotations

import glob
import os
import re
import subprocess
import sys
import threading
from dataclasses import dataclass

from realtime.query_jit import MIN_LLVM_MAJOR  # the one bound, libLLVM >= 16 (declared there)

from .errors import VariantError

VARIANTS = ("cuda_ad_rgb", "llvm_ad_rgb", "scalar_rgb")
LIB_DIRS = ("/usr/lib/x86_64-linux-gnu", "/usr/lib/aarch64-linux-gnu", "/usr/lib/wsl/lib", "/usr/lib64",
            "/usr/lib")
_SCALAR_WARNING = ("scalar_rgb is the slow fallback (about 3.5x slower than llvm_ad_rgb for path tracing); "
                   "install libLLVM >= 16 (Debian: libllvm19) for the vectorised llvm_ad_rgb variant")

# The child-process probe: CUDA first (printed and flushed before the LLVM kernel, which may abort).
_PROBE = r"""
import sys
import drjit as dr
try:
    ok = dr.has_backend(dr.JitBackend.CUDA)
    if ok:
        x = dr.cuda.Float([1.0, 2.0, 3.0]); y = dr.minimum(x, 2.0) + dr.maximum(x, 1.5); dr.eval(y)
        ok = abs(sum(float(v) for v in y) - 11.5) < 1e-5
    print("CUDA", "OK" if ok else "NO", flush=True)
except Exception as e:
    print("CUDA", "NO", type(e).__name__, flush=True)
maj = dr.detail.llvm_version()[0]
print("LLVMVERSION", maj, flush=True)
if not dr.has_backend(dr.JitBackend.LLVM):
    print("LLVM NO backend inactive", flush=True); sys.exit(3)
x = dr.llvm.Float([1.0, 2.0, 3.0])
y = dr.minimum(x, 2.0) + dr.maximum(x, 1.5)   # lowers to llvm.minimum/maximum: aborts with LLVM 15
dr.eval(y)
print("LLVM OK", maj, flush=True)
"""


@dataclass(frozen=True)
class ProbeResult:
    """Outcome of the child-process probe."""

    cuda: bool
    llvm: bool
    llvm_major: int  # -1 if no libLLVM was found
    libllvm: str  # the DRJIT_LIBLLVM_PATH the child ran with ('' = Dr.Jit's own search)
    detail: str  # last lines of the child's output (the reason when unusable)

    @property
    def available(self) -> tuple[str, ...]:
        return tuple(v for v, ok in zip(VARIANTS, (self.cuda, self.llvm, True), strict=True) if ok)


def libllvm_candidates(dirs=LIB_DIRS) -> list[tuple[int, str]]:
    """(major, path) of every ``libLLVM*.so*`` in ``dirs`` and ``/usr/lib/llvm-*/lib``, newest first."""
    found = {}
    pats = [os.path.join(d, "libLLVM*.so*") for d in dirs] + ["/usr/lib/llvm-*/lib/libLLVM*.so*"]
    for pat in pats:
        for p in glob.glob(pat):
            m = re.match(r"libLLVM(?:-|\.so\.)(\d+)", os.path.basename(p))
            if m and os.path.isfile(p):
                real = os.path.realpath(p)
                found.setdefault(real, (int(m.group(1)), p))
    return sorted(found.values(), key=lambda t: (-t[0], t[1]))


def pick_libllvm(min_major: int = MIN_LLVM_MAJOR, dirs=LIB_DIRS) -> str | None:
    """Path of the newest libLLVM with major version >= ``min_major``, or None."""
    for major, path in libllvm_candidates(dirs):
        if major >= min_major:
            return path
    return None


def prefer_new_libllvm() -> str:
    """Point ``DRJIT_LIBLLVM_PATH`` at the newest libLLVM >= 16 unless it is set or drjit is loaded.

    Returns the value in force ('' = Dr.Jit's own search). Setting it after ``import drjit`` has no
    effect (docs/renderer-notes.md §8), so this runs at import of this module.
    """
    if "DRJIT_LIBLLVM_PATH" not in os.environ and "drjit" not in sys.modules:
        path = pick_libllvm()
        if path:
            os.environ["DRJIT_LIBLLVM_PATH"] = path
    return os.environ.get("DRJIT_LIBLLVM_PATH", "")


prefer_new_libllvm()

_lock = threading.Lock()
_cache: dict[str, ProbeResult] = {}


def probe(env: dict | None = None, timeout: float = 120.0, use_cache: bool = True) -> ProbeResult:
    """Run the CUDA/LLVM probe kernels in a child process (cached per process and environment).

    Parameters
    ----------
    env : dict, optional
        Environment of the child (default: this process's); ``DRJIT_LIBLLVM_PATH`` there decides which
        libLLVM it loads.
    timeout : float
        Seconds before the child is abandoned (then both JIT backends count as unusable).
    """
    env = dict(os.environ if env is None else env)
    key = env.get("DRJIT_LIBLLVM_PATH", "") + "|" + env.get("CUDA_VISIBLE_DEVICES", "*")
    with _lock:
        if use_cache and key in _cache:
            return _cache[key]
        try:
            r = subprocess.run([sys.executable, "-c", _PROBE], capture_output=True, text=True,
                               timeout=timeout, env=env)
            out, rc = r.stdout + r.stderr, r.returncode
        except subprocess.TimeoutExpired:
            out, rc = f"probe timed out after {timeout:g} s", -1
        except OSError as e:
            out, rc = f"cannot start the probe: {e}", -1
        lines = out.strip().splitlines()
        cuda = any(ln.startswith("CUDA OK") for ln in lines)
        llvm = rc == 0 and any(ln.startswith("LLVM OK") for ln in lines)
        major = -1
        for ln in lines:
            if ln.startswith("LLVMVERSION"):
                major = int(ln.split()[1])
        if not llvm and major >= 0:
            sig = f" (killed by signal {-rc})" if rc < 0 else f" (exit {rc})"
            why = next((ln for ln in lines if "LLVM ERROR" in ln or "too old" in ln),
                       lines[-1] if lines else "")
            detail = f"libLLVM {major} is not usable{sig}: {why.strip()[:200]}"
        elif not llvm:
            detail = "no usable libLLVM: " + (lines[-1].strip()[:200] if lines else f"exit {rc}")
        else:
            detail = f"libLLVM {major} OK"
        res = ProbeResult(cuda, llvm, major, env.get("DRJIT_LIBLLVM_PATH", ""), detail)
        _cache[key] = res
        return res


def _in_process_llvm_ok() -> bool:
    """If drjit is already loaded here, the library it bound must itself be >= 16 (it cannot change)."""
    if "drjit" not in sys.modules:
        return True
    import drjit as dr

    return dr.detail.llvm_version()[0] >= MIN_LLVM_MAJOR and dr.has_backend(dr.JitBackend.LLVM)


def choose_variant(requested: str = "auto") -> tuple[str, str]:
    """The Mitsuba variant to use, and a one-line message saying why.

    Parameters
    ----------
    requested : {'auto', 'cuda_ad_rgb', 'llvm_ad_rgb', 'scalar_rgb'}
        'auto' picks the fastest usable one.

    Returns
    -------
    (variant, message)
        The message of a ``scalar_rgb`` choice under 'auto' warns about speed.

    Raises
    ------
    VariantError
        ``requested`` is unknown, or not usable here (the message lists what is).
    """
    if requested not in ("auto",) + VARIANTS:
        raise VariantError(f"unknown Mitsuba variant {requested!r}; allowed: auto, " + ", ".join(VARIANTS))
    if requested == "scalar_rgb":
        return "scalar_rgb", "scalar_rgb (requested)"
    res = probe()
    llvm_ok = res.llvm and _in_process_llvm_ok()
    avail = [v for v, ok in (("cuda_ad_rgb", res.cuda), ("llvm_ad_rgb", llvm_ok), ("scalar_rgb", True)) if ok]
    if requested == "auto":
        v = avail[0]
        if v == "cuda_ad_rgb":
            return v, "cuda_ad_rgb (CUDA works)"
        if v == "llvm_ad_rgb":
            return v, f"llvm_ad_rgb ({res.detail})"
        why = res.detail if not res.llvm else "drjit was imported with an unusable libLLVM in this process"
        return v, f"warning: using scalar_rgb: {why}; {_SCALAR_WARNING}"
    if requested not in avail:
        why = "no working CUDA device" if requested == "cuda_ad_rgb" else res.detail
        raise VariantError(f"Mitsuba variant {requested} is not usable here ({why}); available: "
                           + ", ".join(avail))
    return requested, f"{requested} (requested)"


def set_variant(requested: str = "auto"):
    """Choose (:func:`choose_variant`) and activate a variant; returns ``(mitsuba module, variant, msg)``."""
    variant, msg = choose_variant(requested)
    import mitsuba as mi

    try:
        if mi.variant() != variant:
            mi.set_variant(variant)
    except (ImportError, AttributeError, ValueError) as e:
        raise VariantError(f"cannot activate Mitsuba variant {variant}: {e}") from None
    return mi, variant, msg
