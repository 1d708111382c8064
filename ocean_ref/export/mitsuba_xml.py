"""A twin scene description (:mod:`ocean_ref.twin.description`) written as a Mitsuba 3 XML file.

The in-memory parts go to files beside ``scene.xml``, named by relative paths only: each
:class:`~ocean_ref.twin.description.MeshData` becomes a binary PLY written by Mitsuba's own
``Mesh.write_ply`` (positions, normals, UVs and every ``vertex_<name>`` attribute, which Mitsuba's PLY
loader gives back under the same name), each ``mi.Bitmap`` a float32 EXR written by ``Bitmap.write``.
The dictionary is then parsed and written by Mitsuba's own ``mi.parser.parse_dict`` and
``mi.parser.write_file`` (3.9.1). Measured on that version: ``parse_dict`` refuses in-memory objects
(``mi.Bitmap``, ``mi.Mesh``: 'unsupported type "object"'), hence the files; nested media are written
inline, a medium named by ``{"type": "ref"}`` once at the top level with its ``id`` and ``<ref>``
elsewhere; transforms become ``lookat``/``rotate``/``translate``/``scale`` (identity omitted), which
Mitsuba reads back to within float32 rounding (sensor: 6e-8). Two repairs:

* a plugin registered from Python (``foamblend``) is an *unknown* object type to the parser, whose
  writer then cannot choose the XML tag; the node is given its type (:data:`PYTHON_PLUGINS`);
* the writer gives an ``id`` only to referenced objects, so the top-level shapes, sensor and emitters
  lose their names (``mi.traverse`` keys become ``object_<address>``); the ids are added back.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

from ..errors import ExportError
from ..twin import cascade_bsdf, foam_bsdf
from ..twin.description import MeshData, mesh_of

# plugins ocean-ref registers from Python, by name: the object type the XML writer needs for each
PYTHON_PLUGINS = {foam_bsdf.PLUGIN_NAME: "BSDF", cascade_bsdf.PLUGIN_NAME: "BSDF",
                  cascade_bsdf.FOAM_PLUGIN_NAME: "Texture"}

MESH_DIR, TEXTURE_DIR = "meshes", "textures"


def python_plugins_in(description: dict) -> list[str]:
    """The Python-registered plugins a description uses (``mi.load_file`` needs them registered)."""
    found: set[str] = set()

    def walk(v):
        if isinstance(v, dict):
            if v.get("type") in PYTHON_PLUGINS:
                found.add(v["type"])
            for x in v.values():
                walk(x)
        elif isinstance(v, MeshData):
            walk(v.props)

    walk(description)
    return sorted(found)


def externalise(mi, description: dict, folder: Path) -> tuple[dict, dict[str, MeshData]]:
    """The description with meshes and bitmaps written under ``folder`` and named by relative paths.

    Returns the plain dictionary (only types ``parse_dict`` takes) and the meshes written, by file.
    A file is named after the key that holds it (``textures/sky.exr``, ``textures/foam_texture.exr``,
    ``meshes/ocean.ply``), numbered where two keys are the same.
    """
    meshes: dict[str, MeshData] = {}
    used: set[str] = set()

    def unique(stem: str, suffix: str, sub: str) -> str:
        rel, n = f"{sub}/{stem}{suffix}", 1
        while rel in used:
            n += 1
            rel = f"{sub}/{stem}-{n}{suffix}"
        used.add(rel)
        (folder / sub).mkdir(exist_ok=True)
        return rel

    def walk(v, key: str):
        if isinstance(v, dict):
            out = {}
            for k, x in v.items():
                if isinstance(x, mi.Bitmap):  # bitmap and envmap take 'bitmap' or 'filename'
                    out["filename"] = rel = unique(key, ".exr", TEXTURE_DIR)
                    x.write(str(folder / rel))
                else:
                    out[k] = walk(x, k)
            return out
        if isinstance(v, MeshData):
            rel = unique(key, ".ply", MESH_DIR)
            mesh_of(mi, key, v).write_ply(str(folder / rel))
            meshes[rel] = v
            d = {"type": "ply", "filename": rel, **{k: walk(x, k) for k, x in v.props.items()}}
            if v.normals is None:
                d["face_normals"] = True  # as the in-memory mesh; the PLY loader would compute normals
            return d
        return v

    return walk(description, ""), meshes


def write_scene_xml(mi, scene_dict: dict, path: Path, header: str) -> None:
    """Write a plain scene dictionary as Mitsuba XML with Mitsuba's writer (repairs: module doc)."""
    cfg = mi.parser.ParserConfig(mi.variant())
    state = mi.parser.parse_dict(cfg, scene_dict)
    for node in state.nodes:
        if node.type == mi.ObjectType.Unknown:
            name = node.props.plugin_name()
            if name not in PYTHON_PLUGINS:
                raise ExportError(f"{path}: plugin {name!r} has no XML object type; known Python "
                                  f"plugins: {', '.join(PYTHON_PLUGINS)}")
            node.type = getattr(mi.ObjectType, PYTHON_PLUGINS[name])
    tmp = path.with_name(path.name + ".mitsuba")
    try:
        mi.parser.write_file(state, str(tmp))
    except RuntimeError as e:  # e.g. an in-memory object left in the description
        raise ExportError(f"{path}: Mitsuba's XML writer cannot write this scene: {e}") from None
    tree = ET.parse(tmp)
    tmp.unlink()
    root = tree.getroot()
    for child in root:
        if child.get("name") and not child.get("id") and child.tag not in ("default", "ref"):
            child.set("id", child.get("name"))
    root.insert(0, ET.Comment(header))
    ET.indent(tree, space="    ")
    tree.write(path, encoding="utf-8", xml_declaration=True)

