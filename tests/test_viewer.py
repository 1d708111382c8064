"""The interactive viewer: key map and parameter steps, fly navigation, HUD, display passes (EGL), the
window under Xvfb driven by real key presses (xdotool), and the no-display message."""

from __future__ import annotations

import io
import math
import os
import queue
import re
import shutil
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from realtime.camera import CameraState
from realtime.errors import SceneError
from realtime.exr import tonemap_srgb
from realtime.scene import SCHEMA, STRATEGIES, load_scene
from realtime.viewer import keys as K
from realtime.viewer.control import EXPOSURE_STEP, MAX_DT, MOUSE_DEG_PER_PX, MOVE_SPEED, ViewerControl
from realtime.viewer.hud import HUD_BACKGROUND, HudRaster, hud_lines
from realtime.viewer.nav import CLEARANCE, FlyCamera, forward_of, height_band, right_of

ROOT = Path(__file__).resolve().parents[1]
SCENE = ROOT / "scenes" / "gerstner_perlin.toml"


@pytest.fixture
def scene():
    return load_scene(SCENE)


def control(scene, out=None):
    return ViewerControl(scene, list(STRATEGIES), out=out or io.StringIO())


# ----------------------------------------------------------------------------------------------------
# key names and key scripts
def test_key_script_expands_repeats_and_aliases():
    assert K.parse_key_script("1, P,w*3,wait*2,Esc,comma,[,bracketright") == \
        ["1", "p", "w", "w", "w", "wait", "wait", "escape", ",", "[", "]"]
    assert K.parse_key_script("") == []


@pytest.mark.parametrize("bad", ["foo", "w*0", "w*x", "p*1000001"])
def test_key_script_rejects_unknown_keys_and_counts(bad):
    with pytest.raises(SceneError, match="--keys"):
        K.parse_key_script(bad)


def test_every_key_is_bound_once_and_listed_in_help():
    K.check_bindings(STRATEGIES)
    text = K.key_map_text(STRATEGIES)
    for i, name in enumerate(STRATEGIES, 1):
        assert re.search(rf"^\s+{i}\s+strategy {name}$", text, re.M)
    for dn, up, label, _, _ in K.PARAM_KEYS:
        assert f"{dn} {up}" in text and label in text
    for k, (_, label) in K.ACTION_KEYS.items():
        assert re.search(rf"^\s+{re.escape(k)}\s+{re.escape(label)}$", text, re.M)
    # digits follow the registry, at most nine of them
    many = [f"s{i}" for i in range(12)]
    assert K.strategy_keys(many) == {str(i + 1): f"s{i}" for i in range(9)}


# ----------------------------------------------------------------------------------------------------
# parameter steps through the scene model
def test_steps_change_values_exactly(scene):
    s1, note = K.apply_step(scene, K.STEP_OF_KEY["t"])
    assert note is None and s1.waves.amplitude == pytest.approx(scene.waves.amplitude * 1.25, rel=1e-15)
    s2, _ = K.apply_step(s1, K.STEP_OF_KEY["r"])
    assert s2.waves.amplitude == pytest.approx(scene.waves.amplitude, rel=1e-12)
    s3, _ = K.apply_step(scene, K.STEP_OF_KEY["m"])
    assert s3.shading.fresnel_power == scene.shading.fresnel_power + 0.5
    # the other sections are untouched
    assert s3.waves == scene.waves and s3.camera == scene.camera


def test_steps_clamp_to_the_schema_range(scene):
    hi = SCHEMA["shading"]["fresnel_power"].hi
    sc = scene.with_values(shading__fresnel_power=hi - 0.2)
    s1, note = K.apply_step(sc, K.STEP_OF_KEY["m"])
    assert s1.shading.fresnel_power == hi and "largest allowed" in note
    s2, note = K.apply_step(s1, K.STEP_OF_KEY["m"])
    assert s2 is s1 and "largest allowed" in note
    lo = SCHEMA["waves"]["wind_speed"].lo
    sc = scene.with_values(waves__wind_speed=0.4)
    s3, note = K.apply_step(sc, K.STEP_OF_KEY["c"])
    assert s3.waves.wind_speed == lo and "smallest allowed" in note


def test_wind_direction_wraps_and_zero_grows_from_the_floor(scene):
    sc = scene.with_values(waves__wind_direction=175.0)
    s1, note = K.apply_step(sc, K.STEP_OF_KEY["x"])
    assert note is None and s1.waves.wind_direction == pytest.approx(-170.0)
    sc = scene.with_values(shading__fog_density=0.0)
    s2, _ = K.apply_step(sc, K.STEP_OF_KEY["."])
    assert s2.shading.fog_density == K.STEP_OF_KEY["."].floor
    s3, _ = K.apply_step(sc, K.STEP_OF_KEY[","])  # 0 / 1.5 stays 0: no change, same scene
    assert s3 is sc


def test_a_step_the_scene_model_refuses_leaves_the_scene(scene):
    # camera.near x 1e5 is clamped to its upper bound 1e3, which the cross-check refuses (projector.far 400)
    s1, note = K.apply_step(scene, K.Step("camera", "near", "mul", 1e5))
    assert s1 is scene
    assert note.startswith("refused") and "projector.far" in note


# ----------------------------------------------------------------------------------------------------
# the control: keys -> scene, strategy, clock
def test_digit_keys_switch_strategies_in_registry_order(scene):
    c = control(scene)
    for i, name in enumerate(STRATEGIES, 1):
        c.press(str(i))
        assert c.strategy == name and c.scene.waves.strategy == name
    assert c.strategy_changed
    assert "strategy gerstner_perlin" in c.out.getvalue()


def test_a_refused_strategy_key_keeps_the_state(scene):
    # a registry name the scene schema does not know: the key is refused with a note, nothing changes
    c = ViewerControl(scene, list(STRATEGIES) + ["bogus"], out=io.StringIO())
    before = (c.strategy, c.scene)
    c.press(str(len(STRATEGIES) + 1))
    assert (c.strategy, c.scene) == before and not c.strategy_changed
    assert c.note.startswith("refused") and "waves.strategy" in c.note


def test_fresnel_cycle_fog_toggle_exposure_pause(scene):
    c = control(scene)
    seen = [c.scene.shading.fresnel]
    for _ in range(3):
        c.press("b")
        seen.append(c.scene.shading.fresnel)
    assert seen == ["power", "schlick", "exact", "power"]
    c.press("f")
    assert c.scene.shading.fog == "off"
    c.press("f")
    assert c.scene.shading.fog == "exp2"
    c.press("=")
    c.press("=")
    c.press("-")
    assert c.exposure == EXPOSURE_STEP
    t0 = c.t
    c.update(0.1, 0.0)
    assert c.t == pytest.approx(t0 + 0.1 * scene.time.scale)
    c.press("space")
    c.update(0.1, 0.0)
    assert c.t == pytest.approx(t0 + 0.1 * scene.time.scale) and c.paused
    c.press("space")
    c.press("]")  # time scale x 2
    t1 = c.t
    c.update(10.0, 0.0)  # a stall advances the clock by MAX_DT only
    assert c.t == pytest.approx(t1 + MAX_DT * 2.0 * scene.time.scale)
    c.press("p")
    c.press("escape")
    assert c.screenshot and c.quit


def test_waves_keys_flag_a_strategy_rebuild_and_shading_keys_do_not(scene):
    c = control(scene)
    c.press("k")
    assert not c.waves_changed and c.scene.shading.bumpyness == pytest.approx(scene.shading.bumpyness - 0.1)
    c.press("u")
    assert c.waves_changed and c.scene.waves.wavelength == pytest.approx(scene.waves.wavelength * 1.25)


def test_help_prints_the_key_map(scene):
    c = control(scene)
    c.press("h")
    assert c.out.getvalue().strip() == K.key_map_text(STRATEGIES)


# ----------------------------------------------------------------------------------------------------
# navigation
def test_fly_camera_round_trips_the_scene_camera(scene):
    f = FlyCamera.from_scene(scene.camera)
    assert np.allclose(f.target, scene.camera.target, atol=1e-9)
    assert f.distance == pytest.approx(math.dist(scene.camera.eye, scene.camera.target))


@pytest.mark.parametrize("yaw,pitch", [(0.0, 0.0), (37.0, -20.0), (-120.0, 45.0), (179.0, -80.0)])
def test_fly_basis_matches_look_at(yaw, pitch):
    # independent implementation: realtime.camera.look_at's (right, up, forward)
    f = FlyCamera((1.0, 5.0, -2.0), yaw, pitch, 10.0)
    cam = CameraState(f.eye, f.target, (0.0, 1.0, 0.0), 50.0, 0.1, 100.0, 64, 36)
    r, _, fw = cam.basis
    assert np.allclose(fw, forward_of(yaw, pitch), atol=1e-12)
    rh = right_of(yaw)
    assert np.allclose(r, rh, atol=1e-12)


def test_wasd_moves_by_speed_times_dt(scene):
    c = control(scene)
    e0, fw = np.array(c.fly.eye), c.fly.forward
    c.press("w")
    c.update(0.05, 0.0)
    # w flies along the view; the height changes with it (within the band)
    assert np.allclose(np.array(c.fly.eye) - e0, fw * MOVE_SPEED * 0.05, atol=1e-12)
    c.release("w")
    e1 = np.array(c.fly.eye)
    c.press("d")
    c.update(0.05, 0.0)
    assert np.allclose(np.array(c.fly.eye) - e1, right_of(c.fly.yaw) * MOVE_SPEED * 0.05, atol=1e-12)
    c.release("d")
    c.update(0.05, 0.0)
    assert np.array(c.fly.eye) == pytest.approx(e1 + right_of(c.fly.yaw) * MOVE_SPEED * 0.05)


def test_height_stays_between_the_wave_band_and_the_cap(scene):
    sc = scene.with_values(camera__max_height=12.0)
    c = control(sc)
    c.press("e")
    for _ in range(20):
        c.update(0.2, 0.35)
    assert c.fly.eye[1] == 12.0
    c.release("e")
    c.press("q")
    for _ in range(40):
        c.update(0.2, 0.35)
    assert c.fly.eye[1] == pytest.approx(0.35 + CLEARANCE + sc.camera.near)
    # looking down and flying forward cannot dive into the water either
    c.release("q")
    c.look(0.0, -90.0)
    assert c.fly.pitch == -89.0
    c.press("w")
    c.update(0.2, 0.35)
    assert c.fly.eye[1] == pytest.approx(0.35 + CLEARANCE + sc.camera.near)
    assert height_band(50.0, 12.0) == (12.0, 12.0)  # a band above the cap: the cap wins


def test_mouse_look_and_reset(scene):
    c = control(scene)
    home = c.fly
    c.look(30.0, 10.0)
    assert c.fly.yaw == pytest.approx((home.yaw + 30.0 + 180) % 360 - 180) and \
        c.fly.pitch == pytest.approx(home.pitch + 10.0)
    c.press("backspace")
    assert c.fly == home
    cam = c.camera((320, 180))
    assert (cam.width, cam.height) == (320, 180) and np.allclose(cam.target, scene.camera.target)


def test_mouse_drag_turns_by_its_pixels(scene):
    # screen y grows downwards: a drag of (+50, -20) px turns right by 50 and up by 20 px' worth
    c = control(scene)
    home = c.fly
    c.drag(50.0, -20.0)
    assert c.fly.yaw == pytest.approx((home.yaw + 50 * MOUSE_DEG_PER_PX + 180) % 360 - 180, abs=1e-12)
    assert c.fly.pitch == pytest.approx(home.pitch + 20 * MOUSE_DEG_PER_PX, abs=1e-12)
    c.drag(-50.0, 20.0)  # and back
    assert c.fly.yaw == pytest.approx(home.yaw, abs=1e-12) and c.fly.pitch == pytest.approx(home.pitch)


# ----------------------------------------------------------------------------------------------------
# HUD
def test_hud_rasterises_only_on_change(scene):
    h = HudRaster()
    kw = dict(strategy="gerstner", scene=scene, eye=(0, 7, 0), exposure=0.0, paused=False, t=1.0)
    a = h.update(hud_lines(fps=30.0, **kw))
    assert a is not None and a.dtype == np.uint8 and a.shape[2] == 4
    assert h.update(hud_lines(fps=30.0, **kw)) is None and h.renders == 1
    b = h.update(hud_lines(fps=31.0, **kw))
    assert b is not None and h.renders == 2
    # background box colour in the corners, white text pixels inside
    assert tuple(a[0, 0]) == HUD_BACKGROUND and tuple(a[-1, -1]) == HUD_BACKGROUND
    assert (a[..., :3] == 255).all(-1).sum() > 50
    text = "\n".join(hud_lines(fps=30.0, **kw))
    assert "gerstner" in text and "30.0 fps" in text and "fresnel power p=5" in text


def test_hud_text_follows_the_control(scene):
    # the control's HUD is hud_lines of its own state: a key press shows up in the text
    c = control(scene)
    c.press("=")  # exposure 0 -> +0.5 stop
    c.press("space")  # pause
    lines = c.hud(12.5)
    assert lines == hud_lines(fps=12.5, strategy=c.strategy, scene=c.scene, eye=c.fly.eye,
                              exposure=c.exposure, paused=True, t=c.t, note="paused")
    assert lines[0].startswith(" 12.5 fps  strategy gerstner_perlin") and lines[0].endswith("PAUSED")
    assert f"exposure {EXPOSURE_STEP:+.1f}" in lines[2] and lines[-1] == "paused"


# ----------------------------------------------------------------------------------------------------
# display passes on a headless context
@pytest.fixture(scope="module")
def egl():
    from realtime.gl.context import headless_context

    ctx = headless_context()
    yield ctx
    ctx.release()


@pytest.mark.gl
@pytest.mark.parametrize("exposure", [0.0, -1.5, 0.75])
def test_tonemap_pass_equals_numpy_tonemap(egl, exposure):
    from realtime.viewer.display import DisplayPasses

    W, H = 256, 5
    rng = np.random.default_rng(7)
    img = np.zeros((H, W, 3), np.float32)
    img[0] = np.linspace(0.0, 1.2, W)[:, None]  # the whole curve, through the linear toe
    img[1] = rng.uniform(0.0, 0.01, (W, 3))  # around the OETF's break point 0.0031308
    img[2] = rng.uniform(-1.0, 3.0, (W, 3))  # negative and over-range values are clipped
    img[3, :10], img[3, 10:20] = np.nan, np.inf
    img[4] = rng.uniform(0.0, 1.0, (W, 3))
    fbo = egl.framebuffer(color_attachments=[egl.texture((W, H), 4)])
    fbo.use()
    dp = DisplayPasses(egl)
    try:
        dp.tonemap(dp.upload_hdr(img), exposure, flip_y=True)
        out = np.frombuffer(fbo.read(components=3), np.uint8).reshape(H, W, 3)[::-1]
        ref = tonemap_srgb(img, exposure)
        assert np.abs(out.astype(int) - ref.astype(int)).max() <= 1
        assert (out == ref).mean() > 0.99
    finally:
        dp.release()
        fbo.release()


@pytest.mark.gl
def test_hud_overlay_blends_at_the_top_left(egl):
    from realtime.viewer.display import HUD_MARGIN, DisplayPasses

    W, H = 200, 120
    fbo = egl.framebuffer(color_attachments=[egl.texture((W, H), 4)])
    fbo.use()
    egl.clear(0.0, 0.4, 1.0, 1.0)
    hud = np.zeros((20, 50, 4), np.uint8)
    hud[...] = HUD_BACKGROUND
    hud[5:8, 10:30] = 255  # an opaque white bar, 5 rows below the box's top
    dp = DisplayPasses(egl)
    try:
        dp.set_hud(hud)
        dp.draw_hud((W, H))
        out = np.frombuffer(fbo.read(components=3), np.uint8).reshape(H, W, 3)[::-1].astype(float)
    finally:
        dp.release()
        fbo.release()
    a = HUD_BACKGROUND[3] / 255.0
    clear = np.array([0.0, 0.4, 1.0]) * 255
    box = out[HUD_MARGIN:HUD_MARGIN + 20, HUD_MARGIN:HUD_MARGIN + 50]
    assert np.abs(box[0, 0] - clear * (1 - a)).max() <= 1.5
    assert (box[5:8, 10:30] == 255).all() and (box[4, 10:30] < 255).all()
    assert np.abs(out[HUD_MARGIN + 25:, :] - np.round(clear)).max() <= 1  # below the box: untouched
    assert np.abs(out[:, HUD_MARGIN + 55:] - np.round(clear)).max() <= 1


# ----------------------------------------------------------------------------------------------------
# the command without a display
def _viewer_cmd(*args):
    return [sys.executable, "-c", "from ocean_ref.cli import main; main()", "view", *args]


@pytest.mark.parametrize("display", [None, ":987"])  # no $DISPLAY; a display no server answers on
def test_no_display_says_so_and_exits_4(tmp_path, display):
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    if display:
        env["DISPLAY"] = display
    p = subprocess.run(_viewer_cmd(str(SCENE), "--screenshot-dir", str(tmp_path)), env=env, cwd=tmp_path,
                       capture_output=True, text=True, timeout=60)
    assert p.returncode == 4
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and "display" in lines[0] and "ocean-ref capture" in lines[0]
    assert "Traceback" not in p.stderr + p.stdout
    assert not any(tmp_path.iterdir())  # nothing written


# ----------------------------------------------------------------------------------------------------
# the window under Xvfb, driven by real key presses
class Xvfb:
    """An Xvfb server on a display number it picks itself (``-displayfd``)."""

    def __init__(self):
        if shutil.which("Xvfb") is None:
            pytest.skip("Xvfb is not installed")
        r, w = os.pipe()
        self.proc = subprocess.Popen(["Xvfb", "-displayfd", str(w), "-screen", "0", "1280x800x24",
                                      "-nolisten", "tcp"], pass_fds=(w,), stdout=subprocess.DEVNULL,
                                     stderr=subprocess.DEVNULL)
        os.close(w)
        with os.fdopen(r) as f:
            num = f.readline().strip()
        if not num.isdigit():
            self.close()
            pytest.fail("Xvfb did not report a display number")
        self.display = f":{num}"

    def close(self):
        self.proc.terminate()
        try:
            self.proc.wait(10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait(10)


@pytest.fixture
def xvfb():
    x = Xvfb()
    yield x
    x.close()


class Lines:
    """A subprocess's stdout lines, read in a thread, waited for by pattern."""

    def __init__(self, stream):
        self.q: queue.Queue = queue.Queue()
        self.seen: list[str] = []
        threading.Thread(target=self._pump, args=(stream,), daemon=True).start()

    def _pump(self, stream):
        for line in stream:
            self.q.put(line.rstrip("\n"))
        self.q.put(None)

    def wait(self, pattern: str, timeout: float = 30.0) -> re.Match:
        end = time.monotonic() + timeout
        while True:
            left = end - time.monotonic()
            if left <= 0:
                raise AssertionError(f"no line matching {pattern!r} in {timeout} s; seen: {self.seen[-8:]}")
            try:
                line = self.q.get(timeout=left)
            except queue.Empty:
                continue
            if line is None:
                raise AssertionError(f"viewer ended before {pattern!r}; seen: {self.seen[-8:]}")
            self.seen.append(line)
            m = re.search(pattern, line)
            if m:
                return m


def _xdo(display, *args, timeout=15):
    return subprocess.run(["xdotool", *args], env={**os.environ, "DISPLAY": display}, capture_output=True,
                          text=True, timeout=timeout, check=True).stdout


def _sky_and_water(png: Path, exr: Path):
    from PIL import Image

    from realtime.exr import read_exr

    img = np.asarray(Image.open(png).convert("RGB"), np.float64)
    mask = read_exr(exr).layers["mask"]
    return img, mask


@pytest.mark.window
def test_viewer_under_xvfb_switches_every_strategy_and_screenshots(xvfb, tmp_path):
    from realtime.waves import STRATEGIES as REGISTRY

    names = list(REGISTRY)
    shots = tmp_path / "shots"
    use_xdotool = shutil.which("xdotool") is not None
    # no --frames: the test ends the viewer with Escape (and kills it if anything goes wrong)
    args = [str(SCENE), "--size", "320x180", "--screenshot-dir", str(shots), "--set", "mesh.resolution=64"]
    if not use_xdotool:  # fall back to the key script, through the same key handler
        args += ["--keys", ",".join(f"{i},wait*2,p,wait*2" for i in range(1, len(names) + 1)) + ",esc"]
    env = {**os.environ, "DISPLAY": xvfb.display}
    err = open(tmp_path / "stderr.txt", "w+")  # a file: an unread pipe could fill and block the viewer
    proc = subprocess.Popen(_viewer_cmd(*args), env=env, cwd=tmp_path, stdout=subprocess.PIPE,
                            stderr=err, text=True)
    out = Lines(proc.stdout)
    pngs = {}
    try:
        out.wait(r"^ocean-ref view: ", 40)
        if use_xdotool:
            win = _xdo(xvfb.display, "search", "--sync", "--name", "ocean-ref view").split()[0]
            _xdo(xvfb.display, "windowfocus", "--sync", win)
        for i, name in enumerate(names, 1):
            if use_xdotool:
                _xdo(xvfb.display, "key", str(i))
            out.wait(rf"^strategy {name}$")
            if use_xdotool:
                _xdo(xvfb.display, "key", "p")
            m = out.wait(r"^screenshot (\S+\.exr) (\S+\.png)$")
            assert m.group(1).endswith(f"-{name}.exr")
            pngs[name] = (Path(m.group(2)), Path(m.group(1)))
        if use_xdotool:
            _xdo(xvfb.display, "key", "h")
            out.wait(r"^\s+p\s+screenshot")
            # mouse look: drag 50 px right and 20 px up, then a screenshot records the new view
            _xdo(xvfb.display, "mousemove", "--window", win, "100", "100", "mousedown", "1",
                 "mousemove", "--window", win, "150", "80", "mouseup", "1", "key", "p")
            m = out.wait(r"^screenshot (\S+\.exr) (\S+\.png)$")
            dragged = Path(m.group(1))
            # a resized window renders at its new size
            _xdo(xvfb.display, "windowsize", "--sync", win, "200", "120")
            _xdo(xvfb.display, "key", "p")
            m = out.wait(r"^screenshot (\S+\.exr) (\S+\.png)$")
            from PIL import Image

            assert Image.open(m.group(2)).size == (200, 120)
            _xdo(xvfb.display, "key", "Escape")
        assert proc.wait(30) == 0, (tmp_path / "stderr.txt").read_text()
        out.wait(r"^ocean-ref view: \d+ frames in ")
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(10)
        err.close()
    if use_xdotool:
        from realtime.exr import read_exr

        def yaw_pitch(exr):
            cam = read_exr(exr).metadata["camera"]
            f = np.subtract(cam["target"], cam["eye"])
            f /= np.linalg.norm(f)
            return math.degrees(math.atan2(f[2], f[0])), math.degrees(math.asin(f[1]))

        y0, p0 = yaw_pitch(pngs[names[-1]][1])
        y1, p1 = yaw_pitch(dragged)
        assert y1 - y0 == pytest.approx(50 * MOUSE_DEG_PER_PX, abs=1e-6)  # drag right looks right
        assert p1 - p0 == pytest.approx(20 * MOUSE_DEG_PER_PX, abs=1e-6)  # drag up looks up
    imgs = {}
    for name, (png, exr) in pngs.items():
        assert png.is_file() and exr.is_file()
        img, mask = _sky_and_water(png, exr)
        assert img.shape == (180, 320, 3) and mask.shape == (180, 320)
        sky, water = img[mask < 0.5], img[mask > 0.5]
        # both are on screen: sky above (the top rows), water below (the bottom rows)
        assert (mask[:5] < 0.5).all() and (mask[-5:] > 0.5).all(), name
        assert sky.shape[0] > 0.05 * mask.size and water.shape[0] > 0.3 * mask.size, name
        # a bright, bluish sky; the water darker than the sky on average
        top = img[:5].reshape(-1, 3).mean(0)
        assert top.mean() > 120 and top[2] > top[0], (name, top)
        assert water.mean() < sky.mean() - 10, name
        imgs[name] = img
    # every strategy looks different from every other (mean absolute difference of the water region)
    for a in names:
        for b in names:
            if a < b:
                d = np.abs(imgs[a] - imgs[b]).mean()
                assert d > 1.0, (a, b, d)


@pytest.mark.window
def test_key_script_and_frame_limit(xvfb, tmp_path):
    # the key script goes through the same handler: a wind step, a screenshot, then --frames ends the run
    shots = tmp_path / "shots"
    p = subprocess.run(_viewer_cmd(str(SCENE), "--size", "96x54", "--frames", "6", "--keys", "x,wait,p",
                                   "--screenshot-dir", str(shots), "--set", "mesh.resolution=16"),
                       env={**os.environ, "DISPLAY": xvfb.display}, cwd=tmp_path, capture_output=True,
                       text=True, timeout=60)
    assert p.returncode == 0, p.stderr
    wind = load_scene(SCENE).waves.wind_direction + 15.0
    assert f"waves.wind_direction = {wind:g}" in p.stdout
    assert re.search(r"^ocean-ref view: 6 frames in ", p.stdout, re.M)
    from realtime.exr import read_exr

    (exr,) = shots.glob("view-000-*.exr")
    img = read_exr(exr)
    assert img.rgb.shape == (54, 96, 3) and np.isfinite(img.rgb).all()
    assert {"RGB", "P", "N", "foam", "fresnel", "fog", "distance", "mask"} <= set(img.layers)
    assert img.metadata["scene"]["waves"]["wind_direction"] == wind
    assert img.metadata["scene"]["camera"]["eye"] == pytest.approx(list(load_scene(SCENE).camera.eye))
    assert (shots / exr.name.replace(".exr", ".png")).is_file()


@pytest.mark.window
def test_an_unwritable_screenshot_folder_is_a_note_not_a_crash(xvfb, tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("a file where the screenshot folder should be")
    p = subprocess.run(_viewer_cmd(str(SCENE), "--size", "64x36", "--keys", "p,wait,esc", "--screenshot-dir",
                                   str(blocker / "shots"), "--set", "mesh.resolution=16"),
                       env={**os.environ, "DISPLAY": xvfb.display}, cwd=tmp_path, capture_output=True,
                       text=True, timeout=60)
    assert p.returncode == 0, p.stderr
    assert re.search(r"^screenshot failed: .*shots", p.stdout, re.M)
    assert "Traceback" not in p.stderr


@pytest.mark.window
def test_fixed_clock_screenshot_equals_the_headless_capture(xvfb, tmp_path):
    # with --dt = scene.time.dt, frame k shows t = k dt after the life-cycle steps build_frame takes, so
    # the window's HDR image must be the headless renderer's image of build_frame at that time
    from realtime.exr import read_exr
    from realtime.gl import Renderer, headless_context
    from realtime.ocean import build_frame
    from realtime.scene import scene_from_dict

    shots = tmp_path / "shots"
    sets = ["--set", "time.dt=0.05", "--set", "mesh.resolution=32"]
    p = subprocess.run(_viewer_cmd(str(SCENE), "--size", "96x54", "--dt", "0.05", "--keys", "wait*6,p,esc",
                                   "--screenshot-dir", str(shots), *sets),
                       env={**os.environ, "DISPLAY": xvfb.display}, cwd=tmp_path, capture_output=True,
                       text=True, timeout=60)
    assert p.returncode == 0, p.stderr
    (exr,) = shots.glob("*.exr")
    shot = read_exr(exr)
    assert shot.metadata["time"] == pytest.approx(6 * 0.05, abs=1e-12)
    scene = scene_from_dict(shot.metadata["scene"], source=str(SCENE), base_dir=SCENE.parent)
    ctx = headless_context()
    r = Renderer(ctx)
    try:
        ref = r.render(build_frame(scene, t=shot.metadata["time"]))
    finally:
        r.release()
        ctx.release()
    assert ref.rgb.shape == shot.rgb.shape == (54, 96, 3)
    # measured: bit-identical on llvmpipe (GLX window vs EGL); the bound allows the life cycle's
    # accumulated t (k additions of dt) to differ from build_frame's k * dt in the last ulp
    assert np.abs(shot.rgb - ref.rgb).max() <= 1e-5 * max(1.0, float(ref.rgb.max()))
    assert np.array_equal(shot.layers["mask"], ref.layers["mask"])


@pytest.mark.parametrize("args,what", [
    (["--size", "12"], "--size"), (["--size", "4x4"], "--size"), (["--keys", "1,foo"], "--keys"),
    (["--dt", "5"], "--dt"), (["--set", "waves.amplitude=-1"], "waves.amplitude"),
])
def test_bad_options_are_usage_errors_before_any_window(args, what, monkeypatch):
    from typer.testing import CliRunner

    from ocean_ref.cli import app

    monkeypatch.delenv("DISPLAY", raising=False)  # a usage error is reported even without a display
    r = CliRunner().invoke(app, ["view", str(SCENE), *args])
    assert r.exit_code == 2, r.output
    assert "Traceback" not in r.output and what in r.output
