"""The physical twin of the spectrum's texture path: ``cascadenormal`` (ocean_ref/twin/cascade_bsdf.py).

A mirror inside it, sampled at the hits of every pixel's ray on a coarse mesh, must reflect about the
cascade maps' normal at the hit's rest point (``uv * foam_tile``), the normal GL's fragment shader
shades with; the ``cascadefoam`` weight equals the contract's foam factor there; the export writes
the atlas and the plugins so that a loaded scene renders.
"""

from __future__ import annotations

import numpy as np
import pytest

pytestmark = pytest.mark.mitsuba


def _hits_and_mirror(repo_root, foam="folding"):
    import mitsuba as mi

    from ocean_ref.twin import cascade_bsdf
    from ocean_ref.twin.scene import make_mesh
    from ocean_ref.variant import set_variant
    from realtime.ocean import build_frame
    from realtime.scene import load_scene

    set_variant("auto")
    cascade_bsdf.register(mi)
    fr = build_frame(load_scene(repo_root / "scenes" / "fft_storm.toml",
                                ["mesh.resolution=32", "shading.foam_threshold=0.9", f'shading.foam="{foam}"',
                                 'waves.steepness_mode="break"']), t=1.0, size=(64, 36))
    bsdf = mi.load_dict({**cascade_bsdf.properties(fr), "bsdf": {"type": "conductor", "material": "none"}})
    mesh = make_mesh(mi, "o", fr.positions, fr.indices, fr.normals, fr.uvs, {"bsdf": bsdf})
    scene = mi.load_dict({"type": "scene", "o": mesh})
    d = fr.camera.pixel_rays().reshape(-1, 3).astype(np.float32)
    E = np.broadcast_to(np.asarray(fr.camera.eye, np.float32), d.shape)
    si = scene.ray_intersect(mi.Ray3f(mi.Point3f(*E.T), mi.Vector3f(*d.T)))
    bs, w = si.bsdf().sample(mi.BSDFContext(), si, mi.Float(np.full(len(d), 0.5, np.float32)),
                             mi.Point2f(0.5, 0.5))
    wo = np.array(si.to_world(bs.wo)).reshape(3, -1).T
    uv = np.array(si.uv).reshape(2, -1).T
    ok = np.array(si.is_valid()) & (np.array(w).reshape(3, -1)[0] > 0)
    weight = np.array(mi.load_dict(cascade_bsdf.foam_weight(fr)).eval_1(si)).ravel()
    return fr, d.astype(np.float64), wo, uv, ok, weight


def test_a_mirror_inside_reflects_about_the_cascade_normal_at_the_rest_point(repo_root):
    fr, d, wo, uv, ok, _ = _hits_and_mirror(repo_root)
    assert ok.mean() > 0.5
    N = fr.cascade_maps.surface(*(uv * float(fr.shading.foam_tile)).T).normals.astype(np.float64)
    h = wo - d
    h /= np.linalg.norm(h, axis=1, keepdims=True)
    err = np.linalg.norm(h[ok] - N[ok], axis=1)
    assert np.percentile(err, 99) <= 1e-5 and err.max() <= 1e-4, (np.percentile(err, 99), err.max())
    # the per-pixel normal is not the mesh's: the interpolated vertex normals of a 32^2 grid differ
    assert np.median(np.linalg.norm(h[ok] - np.array([0.0, 1.0, 0.0]), axis=1)) > 10 * np.median(err)


@pytest.mark.parametrize("foam", ["folding", "heuristic"])
def test_the_foam_weight_is_the_contracts_foam_factor_at_the_rest_point(repo_root, foam):
    from ocean_ref.twin.shading import PointFoamInputs
    from realtime.shading_terms import FOAM

    fr, _, _, uv, ok, weight = _hits_and_mirror(repo_root, foam)
    x0 = uv[ok] * float(fr.shading.foam_tile)
    s = fr.cascade_maps.surface(x0[:, 0], x0[:, 1])
    rest = np.stack([x0[:, 0], np.zeros(len(x0)), x0[:, 1]], -1)
    N, J = np.asarray(s.normals, np.float64), np.asarray(s.jacobian, np.float64)
    want = np.clip(1.0 - FOAM.on(fr, PointFoamInputs(rest, N[:, 1], J)), 0.0, 1.0)
    assert np.abs(weight[ok] - want).max() <= 1e-5
    assert np.ptp(want) > 0.05  # the weight varies over the view (the comparison sees the formula)


def test_the_export_carries_the_atlas_and_renders(repo_root, tmp_path):
    import mitsuba as mi
    from typer.testing import CliRunner

    from ocean_ref.cli import app
    from ocean_ref.twin import cascade_bsdf, foam_bsdf
    from realtime.ocean import build_frame
    from realtime.scene import load_scene

    out = tmp_path / "exp"
    r = CliRunner().invoke(app, ["export", str(repo_root / "scenes" / "fft_8ms.toml"), "--out", str(out),
                                 "--size", "32x18", "--spp", "1", "--time", "2"])
    assert r.exit_code == 0, r.output
    xml = (out / "scene.xml").read_text()
    assert 'type="cascadenormal"' in xml and "cascade_bsdf.register(mi)" in (out / "README.md").read_text()
    fr = build_frame(load_scene(repo_root / "scenes" / "fft_8ms.toml"), t=2.0, size=(32, 18))
    files = [p for p in (out / "textures").glob("*.exr") if np.array(mi.Bitmap(str(p))).shape[-1:] == (4,)]
    assert len(files) == 2  # the atlas of the cascadenormal BSDF and of the cascadefoam weight
    for f in files:
        np.testing.assert_array_equal(np.array(mi.Bitmap(str(f)), np.float32), fr.cascade_maps.atlas)
    foam_bsdf.register(mi)
    cascade_bsdf.register(mi)
    img = np.array(mi.render(mi.load_file(str(out / "scene.xml")), seed=0, spp=2))
    assert img.shape == (18, 32, 3) and np.isfinite(img).all() and img.mean() > 0.05
