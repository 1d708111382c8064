"""Camera and projector matrices against known values (OpenGL look-at / perspective conventions)."""

from __future__ import annotations

import numpy as np
import pytest

from realtime.camera import CameraState, look_at, perspective


def cam(**kw) -> CameraState:
    base = dict(eye=(0.0, 6.0, 30.0), target=(0.0, 0.0, 0.0), up=(0.0, 1.0, 0.0), fov=50.0, near=0.1,
                far=400.0, width=640, height=360)
    base.update(kw)
    return CameraState(**base)


def test_look_at_known_matrix():
    # Looking down -z from (0, 0, 5): the view matrix is a pure translation by -5 in z.
    V = look_at((0, 0, 5), (0, 0, 0), (0, 1, 0))
    np.testing.assert_allclose(V, [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, -5], [0, 0, 0, 1]], atol=1e-15)
    # Looking down +x from the origin: world +x is view -z, world +z is view +x (right).
    V = look_at((0, 0, 0), (1, 0, 0), (0, 1, 0))
    np.testing.assert_allclose(V[:3, :3] @ [1, 0, 0], [0, 0, -1], atol=1e-15)
    np.testing.assert_allclose(V[:3, :3] @ [0, 0, 1], [1, 0, 0], atol=1e-15)


def test_perspective_known_matrix_and_depth_range():
    P = perspective(90.0, 1.0, 1.0, 3.0)  # f = 1/tan(45 deg) = 1
    np.testing.assert_allclose(P, [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, -2, -3], [0, 0, -1, 0]], atol=1e-15)
    for z, ndc in ((-1.0, -1.0), (-3.0, 1.0)):  # near -> -1, far -> +1
        c = P @ [0.0, 0.0, z, 1.0]
        assert c[2] / c[3] == pytest.approx(ndc, abs=1e-15)
    # aspect divides x only
    P2 = perspective(60.0, 2.0, 0.1, 100.0)
    assert P2[0, 0] * 2.0 == pytest.approx(P2[1, 1], rel=1e-15)
    assert P2[1, 1] == pytest.approx(1.0 / np.tan(np.radians(30.0)), rel=1e-15)


def test_basis_is_orthonormal_and_right_handed():
    c = cam(eye=(3.0, 11.0, -4.0), target=(-20.0, 0.5, 17.0))
    r, u, f = c.basis
    B = np.stack([r, u, f])
    np.testing.assert_allclose(B @ B.T, np.eye(3), atol=1e-14)
    np.testing.assert_allclose(np.cross(r, u), -f, atol=1e-14)  # GL: x right, y up, looking down -z
    d = np.subtract(c.target, c.eye)
    np.testing.assert_allclose(f, d / np.linalg.norm(d), atol=1e-15)
    assert u[1] > 0  # up stays up for a camera looking down at the sea


def test_target_projects_to_image_centre_and_right_lands_right():
    c = cam()
    np.testing.assert_allclose(c.project(np.array(c.target, float)), [320.0, 180.0], atol=1e-9)
    r, u, f = c.basis
    t = np.array(c.target, float)
    px_r = c.project(t + r)
    px_u = c.project(t + u)
    assert px_r[0] > 320.0 + 1 and px_r[1] == pytest.approx(180.0, abs=1e-9)  # right is right
    assert px_u[1] < 180.0 - 1 and px_u[0] == pytest.approx(320.0, abs=1e-9)  # up is up (row 0 = top)
    # the camera at +z looking to the origin has world +x on its right
    assert c.project(np.array([5.0, 0.0, 0.0]))[0] > 320.0


def test_frustum_corners_distance_and_image_corners():
    c = cam(eye=(1.0, 8.0, 2.0), target=(10.0, 0.0, -30.0), fov=60.0, near=0.5, far=250.0)
    K = c.frustum_corners()
    e = np.array(c.eye)
    r, u, f = c.basis
    ty = np.tan(np.radians(30.0))
    tx = ty * c.aspect
    for k, d in ((slice(0, 4), 0.5), (slice(4, 8), 250.0)):
        np.testing.assert_allclose((K[k] - e) @ f, d, rtol=1e-12)  # on the near / far plane
        np.testing.assert_allclose(np.linalg.norm(K[k] - e, axis=1), d * np.sqrt(1 + tx**2 + ty**2),
                                   rtol=1e-12)
    # bl, br, tr, tl land on the image corners (row 0 = top); depth in NDC is -1 / +1
    px = c.project(K)
    expect = np.array([[0, 360], [640, 360], [640, 0], [0, 0]], float)
    np.testing.assert_allclose(px[:4], expect, atol=1e-6)
    np.testing.assert_allclose(px[4:], expect, atol=1e-6)


def test_pixel_rays_pass_through_pixel_centres():
    c = cam(width=33, height=21, eye=(2.0, 5.0, 9.0), target=(-4.0, 0.0, -3.0))
    R = c.pixel_rays()
    assert R.shape == (21, 33, 3)
    np.testing.assert_allclose(np.linalg.norm(R, axis=-1), 1.0, atol=1e-14)
    px = c.project(np.array(c.eye) + 7.0 * R)
    jj, ii = np.meshgrid(np.arange(33) + 0.5, np.arange(21) + 0.5)
    np.testing.assert_allclose(px[..., 0], jj, atol=1e-8)
    np.testing.assert_allclose(px[..., 1], ii, atol=1e-8)
    np.testing.assert_allclose(R[10, 16], c.basis[2], atol=1e-14)  # odd size: the centre ray is forward
    # a coarse grid of the same aspect covers the same field of view, at the scaled pixel centres
    c = c.with_(width=64, height=36)
    Rc = c.pixel_rays(16, 9)
    assert Rc.shape == (9, 16, 3)
    px = c.project(np.array(c.eye) + Rc)
    np.testing.assert_allclose(px[0, 0], [2.0, 2.0], atol=1e-8)
    np.testing.assert_allclose(px[8, 15], [62.0, 34.0], atol=1e-8)


def test_capped_keeps_the_view_direction():
    c = cam(eye=(0.0, 150.0, 40.0), target=(0.0, 0.0, 0.0))
    k = c.capped(100.0)
    assert k.eye == (0.0, 100.0, 40.0)
    np.testing.assert_allclose(k.basis[2], c.basis[2], atol=1e-14)
    assert c.capped(200.0) is c  # below the cap: unchanged


def test_from_scene_size_and_far_override():
    from realtime.scene import scene_from_dict

    sc = scene_from_dict({"camera": {"eye": [1.0, 4.0, 9.0], "fov": 40.0, "resolution": [320, 200]}})
    c = CameraState.from_scene(sc.camera)
    assert (c.width, c.height, c.fov, c.eye) == (320, 200, 40.0, (1.0, 4.0, 9.0))
    c2 = CameraState.from_scene(sc.camera, far=123.0, size=(64, 48))
    assert (c2.width, c2.height, c2.far) == (64, 48, 123.0)
    assert c2.aspect == pytest.approx(64 / 48)
