"""The export folder of one frame: the twin's scene as Mitsuba XML, its meshes, textures and metadata.

Layout (relative paths only, so the folder can be moved)::

    scene.xml               Mitsuba 3 scene (sensor, film, sampler, integrator, shapes, emitters, media)
    meshes/ocean.ply        the water mesh: binary PLY, positions, normals, UVs (+ vertex_foam)
    meshes/ocean.glb        the same mesh as glTF 2.0 binary (normals, TEXCOORD_0, _FOAM)
    meshes/floor.ply        physical mode: the deep-water emitter / water-body floor under the mesh
    textures/*.exr          the sky (with the sun disk where the scene adds one), foam and normal maps
    metadata.json           scene digest, time, strategy, mode, spp, files with their SHA-256, versions
    README.md               how to render it

``physical`` exports the description :class:`ocean_ref.twin.physical.PhysicalScene` renders (one
source); ``matched-geometry`` the mesh, camera and sky only, for users who bring their own shading.
"""

from __future__ import annotations

import datetime
import hashlib
import json
from dataclasses import dataclass
from pathlib import Path

from ..errors import UsageError
from ..provenance import package_versions
from ..twin.description import MeshData
from ..twin.scene import envmap_dict, sensor_dict
from . import gltf, mitsuba_xml
from .folder import write_folder_atomically

MODES = ("physical", "matched-geometry")
KIND = "ocean-ref-export"
SCENE_FILE, METADATA_FILE, README_FILE = "scene.xml", "metadata.json", "README.md"
WATER = "ocean"  # the water mesh's name in the description (and its files' stem)


@dataclass(frozen=True)
class Export:
    """What :func:`export_frame` wrote: the folder, its files (relative) and its metadata."""

    folder: Path
    files: tuple[str, ...]
    metadata: dict


def geometry_description(mi, frame, max_depth: int) -> dict:
    """The mesh (positions, normals, UVs; no BSDF), the camera and the sky of ``frame``."""
    d = {"type": "scene"}
    if frame.visible and len(frame.indices):
        d[WATER] = MeshData(frame.positions, frame.indices, frame.normals, frame.uvs)
    d["sky"] = envmap_dict(mi, frame.environment)
    d["sensor"] = sensor_dict(mi, frame.camera, sampler={"type": "independent", "sample_count": 1})
    d["integrator"] = {"type": "path", "max_depth": int(max_depth)}
    return d


def describe(mi, frame, mode: str, spp: int, seed: int) -> dict:
    """The description to export: the twin's own (physical) or the geometry only, sampling ``spp``."""
    if mode not in MODES:
        raise UsageError(f"export mode {mode!r} is unknown; allowed: {' | '.join(MODES)}")
    if spp < 1:
        raise UsageError(f"spp must be >= 1 (got {spp})")
    if mode == "physical":
        from ..twin.physical import PhysicalScene

        d = PhysicalScene(mi, frame, build=False).description
    else:
        d = geometry_description(mi, frame, frame.scene.reference.max_depth)
    # the twin renders one pass per mi.render(seed=..., spp=...) call; a file carries its own count
    d["sensor"]["sampler"] = {"type": "independent", "sample_count": int(spp), "seed": int(seed)}
    return d


def is_export(folder: Path) -> bool:
    """Whether ``folder`` holds an earlier export (its metadata says so)."""
    try:
        return json.loads((Path(folder) / METADATA_FILE).read_text()).get("kind") == KIND
    except (OSError, ValueError, AttributeError):
        return False


def _sha256(p: Path) -> str:
    return hashlib.sha256(p.read_bytes()).hexdigest()


def export_frame(mi, frame, out: Path, *, mode: str = "physical", spp: int | None = None,
                 seed: int | None = None, command: str = "") -> Export:
    """Write the export folder of ``frame`` at ``out`` atomically (see the module doc).

    Parameters
    ----------
    mi : module
        ``mitsuba`` with a variant set (it writes the PLY and EXR files and parses the dictionary; the
        XML itself does not depend on the variant).
    frame : realtime.frame.Frame
    out : Path
        The folder to create; an earlier export there is replaced, anything else is refused.
    mode : {'physical', 'matched-geometry'}
    spp, seed : int, optional
        The sampler's sample count and seed in the file; default the scene's ``reference.spp`` and
        ``reference.seed``.
    command : str
        The command line, recorded in the metadata.

    Raises
    ------
    UsageError, ExportError, RenderError
    """
    ref = frame.scene.reference
    spp = int(ref.spp if spp is None else spp)
    seed = int(ref.seed if seed is None else seed)
    description = describe(mi, frame, mode, spp, seed)
    plugins = mitsuba_xml.python_plugins_in(description)
    meta = {"kind": KIND, "mode": mode, "scene": frame.scene.name, "scene_file": frame.scene.source,
            "scene_digest": frame.scene.digest(), "time": frame.time, "strategy": frame.strategy,
            "size": [int(frame.camera.width), int(frame.camera.height)], "spp": spp, "seed": seed,
            "integrator": description["integrator"]["type"], "max_depth": int(ref.max_depth),
            "sun_direction": [float(x) for x in frame.sun_direction], "python_plugins": plugins,
            "variant_written_with": mi.variant(), "versions": package_versions(("mitsuba", "drjit", "numpy")),
            "date": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"), "command": command,
            "scene_values": frame.scene.to_dict()}
    if mode == "physical":
        meta["deep_model"] = ref.deep_model
    written: list[str] = []

    def fill(tmp: Path) -> None:
        plain, meshes = mitsuba_xml.externalise(mi, description, tmp)
        water = meshes.get(f"{mitsuba_xml.MESH_DIR}/{WATER}.ply")
        if water is not None:
            glb = tmp / mitsuba_xml.MESH_DIR / f"{WATER}.glb"
            glb.write_bytes(gltf.glb_bytes(water.positions, water.indices, water.normals, water.uvs,
                                           water.attributes, name=WATER, generator="ocean-ref export"))
            meta["mesh"] = {"vertices": int(len(water.positions)), "triangles": int(len(water.indices)),
                            "attributes": sorted(water.attributes)}
        mitsuba_xml.write_scene_xml(mi, plain, tmp / SCENE_FILE, _xml_header(meta))
        (tmp / README_FILE).write_text(readme_text(meta))
        files = sorted(str(p.relative_to(tmp)) for p in tmp.rglob("*") if p.is_file())
        meta["files"] = {f: {"bytes": (tmp / f).stat().st_size, "sha256": _sha256(tmp / f)} for f in files}
        (tmp / METADATA_FILE).write_text(json.dumps(meta, indent=2) + "\n")
        written[:] = sorted([*files, METADATA_FILE])

    write_folder_atomically(Path(out), fill, is_export)
    return Export(Path(out), tuple(written), meta)


def _xml_header(meta: dict) -> str:
    need = (f" It uses the Python plugin(s) {', '.join(meta['python_plugins'])}: register them before "
            "mi.load_file (README.md); the mitsuba executable cannot load this file."
            if meta["python_plugins"] else "")
    return (f" ocean-ref export: scene '{meta['scene']}' (digest {meta['scene_digest']}), "
            f"t = {meta['time']:g} s, strategy {meta['strategy']}, mode {meta['mode']}. Written by "
            f"Mitsuba's parser, ids added.{need} ")


_PYTHON_ONLY = """\
This scene uses the BSDF plugin(s) {plugins} of ocean-ref: `foamblend` is the unbiased mix of water
and foam (`ocean_ref/twin/foam_bsdf.py`; Mitsuba's built-in `blendbsdf` is not equivalent: its sampled
and evaluated pdfs differ, which biases MIS, and its weight cannot be the product of the foam texture
and the per-vertex `vertex_foam`); `cascadenormal` shades the water with the spectral ocean's
per-pixel normal from its cascade maps (`ocean_ref/twin/cascade_bsdf.py`, the atlas in `textures/`).
The plugins are registered by Python code, so load the scene from Python with ocean-ref installed
(the `mitsuba` executable cannot load it):

```python
import mitsuba as mi
mi.set_variant('llvm_ad_rgb')  # or cuda_ad_rgb, scalar_rgb
from ocean_ref.twin import cascade_bsdf, foam_bsdf
foam_bsdf.register(mi)  # once per variant, before load_file
cascade_bsdf.register(mi)
scene = mi.load_file('scene.xml')
image = mi.render(scene, seed=0)
mi.Bitmap(image).write('render.exr')
```

For a file of built-in plugins only, export with `--set shading.foam="off"` (and, for the spectral
ocean, `--set waves.spectrum_path="mesh"`: normals per vertex).
"""

_BUILTIN_ONLY = """\
Only built-in Mitsuba 3 plugins are used:

```
mitsuba -m llvm_ad_rgb -o render.exr scene.xml
```

or from Python:

```python
import mitsuba as mi
mi.set_variant('llvm_ad_rgb')
scene = mi.load_file('scene.xml')
image = mi.render(scene, seed=0)
mi.Bitmap(image).write('render.exr')
```

(Dr.Jit's LLVM backend needs libLLVM >= 16: point `DRJIT_LIBLLVM_PATH` at one if it finds an older one.)
"""


def readme_text(meta: dict) -> str:
    """The README of an export folder: what is in it and how to render it."""
    W, H = meta["size"]
    if "mesh" in meta:
        attrs = "".join(f", `{a}`" for a in meta["mesh"]["attributes"])
        meshes = (f"- `meshes/ocean.ply`: the water mesh, binary PLY (positions, normals, UVs{attrs}).\n"
                  "- `meshes/ocean.glb`: the same mesh as glTF 2.0 binary (Blender, web viewers); Y up, "
                  "metres.\n")
    else:
        meshes = "- no mesh: the camera sees no water in this frame (sky only).\n"
    source = Path(meta["scene_file"]).name or meta["scene"]
    text = f"""\
# {meta['scene']} at t = {meta['time']:g} s ({meta['mode']})

Exported by `ocean-ref export` from `{source}` (scene digest `{meta['scene_digest']}`, strategy
`{meta['strategy']}`): {W}x{H}, {meta['spp']} spp, `{meta['integrator']}` integrator. Every path in
`scene.xml` is relative to this folder, so the folder can be moved or copied as a whole.

## Files

- `scene.xml`: the Mitsuba 3 scene, written by Mitsuba's own parser; `spp`, `resx` and `resy` are
  XML defaults (`mitsuba -Dspp=256 ...`).
{meshes}- `textures/*.exr`: linear float32 images (the sky is `textures/sky.exr`; open it in tev).
- `metadata.json`: the scene digest, time, strategy, versions and the SHA-256 of every file.

## Render it

"""
    if meta["python_plugins"]:
        text += _PYTHON_ONLY.format(plugins=", ".join(f"`{p}`" for p in meta["python_plugins"]))
    else:
        text += _BUILTIN_ONLY
    if meta["mode"] == "matched-geometry":
        text += ("\nThe water has no BSDF here (Mitsuba's default diffuse): give the shape `ocean` your "
                 "own.\nThe sun direction is in `metadata.json` (`sun_direction`).\n")
    v = meta["versions"]
    return text + f"\nWritten with Mitsuba {v.get('mitsuba')} and ocean-ref {v.get('ocean-ref')}.\n"
