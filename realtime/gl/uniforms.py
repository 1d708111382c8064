"""Every value the shaders read, written from the Frame into a program's uniforms.

Nothing the scene or the Frame holds is a literal in GLSL: the camera, the grid's texture mapping, the
shading terms' parameters, the environment's mapping and the GerstnerPerlin waves reach the shaders
here. A uniform the compiler dropped (unused in this program's configuration) is skipped.
"""

from __future__ import annotations

import numpy as np

from ..scene import SCHEMA
from ..shading_terms import TERMS

MAX_WAVES = 64  # the scene's waves.wave_count upper bound; the shader's uniform arrays hold this many
MAX_CASCADES = int(SCHEMA["waves"]["cascades"].hi)  # the spectrum's cascades (compiled in as CASCADES)
# the texture units of the optional water textures, by Resources slot: the GerstnerPerlin normal map and
# the spectrum's cascade maps (units 0, 1 and 3 are the equirect sky, the foam and the cube sky)
TEXTURE_UNITS = {"normal": 2, "cascades": 4}
SKY_FRACTION = 0.5  # half the cube edge = this * far: the corners (0.87 far) stay inside the far plane


def f32(a) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=np.float32)


def write_mat(prog, name: str, M: np.ndarray) -> None:
    """Write a numpy (row-major) matrix into a GLSL (column-major) uniform, if the uniform is active."""
    u = prog.get(name, None)
    if u is not None:
        u.write(f32(np.asarray(M).T).tobytes())


def set_uniform(prog, name: str, value) -> None:
    """Set a uniform if the program uses it (the GLSL compiler drops unused ones)."""
    u = prog.get(name, None)
    if u is None:
        return
    if isinstance(value, np.ndarray):
        value = tuple(float(x) for x in value.ravel()) if value.size > 1 else float(value)
    u.value = value


def water_uniforms(prog, frame) -> None:
    """Every scene / Frame value the water shaders read (nothing is hard-coded in GLSL).

    The shading terms' parameters are the contract's (:mod:`realtime.shading_terms`: each term's
    ``params``, uniform name and value); the rest is the camera, the grid's texture mapping, the deep
    colour, the environment, the waves and the normal map.
    """
    cam = frame.camera
    sh = frame.shading
    write_mat(prog, "mvp", cam.view_projection)
    set_uniform(prog, "eyePositionW", tuple(np.asarray(cam.eye, np.float64)))
    set_uniform(prog, "texCoordMulti", tuple(map(float, frame.tex_coord_multi)))
    set_uniform(prog, "uvOffset", tuple(map(float, frame.uv_offset)))
    set_uniform(prog, "deepColour", tuple(map(float, frame.water.deep_colour)))
    for term in TERMS.values():
        for p in term.params:
            set_uniform(prog, p.uniform, p.value(frame))
    env_uniforms(prog, frame)
    set_uniform(prog, "foamTex", 1)
    if frame.waves is not None and "kapf" in prog:
        write_wave_uniforms(prog, frame.waves, float(frame.time))
    if "cascadeMaps" in prog:
        set_uniform(prog, "cascadeMaps", TEXTURE_UNITS["cascades"])
        u = prog.get("cascade", None)
        if u is not None:  # (L, 1/L, N/L, 0) per cascade: the numpy twin's very values
            u.write(frame.cascade_maps.uniforms()[: u.array_length].tobytes())
    if "normalMap" in prog:
        set_uniform(prog, "normalMap", TEXTURE_UNITS["normal"])
        set_uniform(prog, "normalMapScale", float(sh.foam_tile) / float(frame.scene.waves.normal_map_tile))
        set_uniform(prog, "bumpyness", float(sh.bumpyness))


def sky_uniforms(prog, frame) -> None:
    """The skybox's camera, size and environment (each face's ``faceModel`` is written per draw)."""
    cam = frame.camera
    write_mat(prog, "mvp", cam.view_projection)
    set_uniform(prog, "eyePositionW", tuple(map(float, cam.eye)))
    set_uniform(prog, "skyHalfSize", SKY_FRACTION * float(cam.far))
    env_uniforms(prog, frame)


def env_uniforms(prog, frame) -> None:
    """The environment's texture units, size and rotation (sky and water programs)."""
    env = frame.environment
    H, W = env.data.shape[:2]
    set_uniform(prog, "envEq", 0)
    set_uniform(prog, "envCube", 3)
    set_uniform(prog, "envSize", (float(W), float(H)))
    write_mat(prog, "envToLocal", env.to_world.T)  # local = to_world^T d


def wave_uniform_arrays(waves, t: float) -> dict[str, np.ndarray]:
    """The GerstnerPerlin uniform arrays, padded to ``MAX_WAVES``: kapf, dirspeed, wavePhase.

    ``wavePhase = (phase - omega t) mod 2pi`` is reduced in float64 (see ``gerstner.glsl``).
    """
    n = len(waves)
    kapf = np.zeros((MAX_WAVES, 4), np.float32)
    dirs = np.zeros((MAX_WAVES, 4), np.float32)
    ph = np.zeros(MAX_WAVES, np.float32)
    kapf[:n] = waves.kapf()
    dirs[:n] = waves.dirspeed()
    ph[:n] = np.mod(np.asarray(waves.phase, np.float64) - np.asarray(waves.omega, np.float64) * t,
                    2.0 * np.pi)
    return {"kapf": kapf, "dirspeed": dirs, "wavePhase": ph}


def write_wave_uniforms(prog, waves, t: float) -> None:
    """Write kapf, dirspeed and wavePhase into a GerstnerPerlin program (its active array prefix: the
    compiler trims the arrays to the WAVE_COUNT entries the unrolled loop reads)."""
    for k, a in wave_uniform_arrays(waves, t).items():
        u = prog.get(k, None)
        if u is not None:
            u.write(a[: u.array_length].tobytes())


def cascade_defines(maps) -> dict[str, int]:
    """The spectrum program's compile-time sizes: ``CASCADES`` (the unrolled loop over the cascades)
    and ``FFT_SIZE`` (N, the wrap mask N - 1) of the Frame's
    :class:`~realtime.waves.cascade_maps.CascadeMaps`."""
    return {"CASCADES": int(maps.cascades), "FFT_SIZE": int(maps.n)}
