"""The fidelity switches as compile-time ``#define``s, and the cache of compiled programs.

The switches are compiled into the water programs: one program per configuration, built the first time
it is drawn. As uniform-int branches the unused models cost ~4 % of the GerstnerPerlin draw on llvmpipe;
compiled out they cost nothing, and a model compiled out leaves its uniforms and vertex inputs inactive.
"""

from __future__ import annotations

import math
from pathlib import Path

from ..errors import SceneError
from ..shading_terms import TERMS
from .program import build_program
from .uniforms import MAX_WAVES

# The context-wide defines: the modes' integers of every shading term (FRESNEL_POWER, ... from the
# contract, realtime.shading_terms), compared against in the GLSL, never written there as literals.
DEFINES = {
    "PI": math.pi,
    "MAX_WAVES": MAX_WAVES,
    **{k: v for term in TERMS.values() for k, v in term.mode_defines.items()},
}


def fidelity_defines(switches: dict[str, str] | None = None) -> dict[str, int]:
    """``{"FRESNEL_MODEL": 0, ...}`` for the given switches; missing ones take the scene defaults.

    Raises
    ------
    SceneError
        A switch that is not a shading term, or a mode the term does not have.
    """
    sw = dict(switches or {})
    unknown = sorted(set(sw) - set(TERMS))
    if unknown:
        raise SceneError("unknown fidelity switch", key=f"shading.{unknown[0]}", allowed=", ".join(TERMS))
    return {t.define: t.mode(sw.get(k, t.default)).value for k, t in TERMS.items()}


def frame_switches(frame) -> dict[str, str]:
    """The Frame's fidelity switches, ``{"fresnel": "power", ...}``."""
    return {k: getattr(frame.shading, k) for k in TERMS}


class Programs:
    """The compiled programs of one context, by (name, varyings, wave count, fidelity configuration).

    ``defines`` are the context-wide ones (:data:`DEFINES` and the renderer's ``ENV_CUBE``); each
    program adds its ``WAVE_COUNT`` and the switches' defines.
    """

    def __init__(self, ctx, defines: dict, shader_dir: Path | None = None):
        self.ctx = ctx
        self.defines = dict(defines)
        self.shader_dir = shader_dir
        self.cache: dict[tuple, object] = {}

    def get(self, name: str, varyings: tuple[str, ...] = (), wave_count: int = 0,
            switches: dict[str, str] | None = None, defines: dict[str, int] | None = None):
        """``<name>_vs.glsl`` + ``<name>_fs.glsl`` (vertex only with ``varyings``), compiled once per
        configuration; ``defines`` are the program's own (the spectrum's ``CASCADES``, ``FFT_SIZE``)."""
        sw = fidelity_defines(switches)
        own = {k: int(v) for k, v in (defines or {}).items()}
        key = (name, tuple(varyings), int(wave_count), tuple(sorted(sw.items())), tuple(sorted(own.items())))
        if key not in self.cache:
            fs = None if varyings else f"{name}_fs.glsl"
            defines = {**self.defines, "WAVE_COUNT": int(wave_count), **own, **sw}
            self.cache[key] = build_program(self.ctx, f"{name}_vs.glsl", fs, defines=defines,
                                            varyings=varyings, search=self.shader_dir)
        return self.cache[key]

    def release(self) -> None:
        for p in self.cache.values():
            p.release()
        self.cache.clear()
