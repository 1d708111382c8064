"""``ocean-ref view``: OceanApp's interactive window (spec §5), on glfw + ModernGL.

Per frame (the thesis' ``display``): read the clock; apply the keys; move the camera; the
:class:`~realtime.ocean.Ocean` advances the strategy and places the projected mesh
(``Ocean.step(t) -> Frame``); the GL renderer draws the Frame into its HDR float target; a tone-map
pass (exposure in stops) writes display sRGB to the window; the HUD is blended on top.

The window's part of the viewer: :func:`open_window` (glfw), :class:`Viewer` (the GL context, the
Ocean, the renderer, the display passes of :mod:`realtime.viewer.display`, the render loop and the
screenshots) and :func:`run_viewer`. What the keys and the mouse change lives, window-free, in
:class:`realtime.viewer.control.ViewerControl`; glfw's key presses and a key script (``--keys``) go
through the same :meth:`~realtime.viewer.control.ViewerControl.press`.

Without a display :func:`open_window` raises :class:`~realtime.errors.GLContextError` with one line that
points to ``ocean-ref capture`` (the CLI maps it to exit code 4).
"""

from __future__ import annotations

import os
import re
import sys
import time
from pathlib import Path

import numpy as np

from ..errors import GLContextError, ImageIOError, SceneError
from . import keys as K
from .control import MAX_DT, ViewerControl, registry_strategies

FPS_PERIOD = 0.5  # s between fps readings on the HUD (the HUD text changes only then)

NO_DISPLAY = ("ocean-ref view needs a display ({why}); without a window, render images with "
              "`ocean-ref capture SCENE --out frame.exr`")


# ------------------------------------------------------------------------------------------------------
def open_window(size: tuple[int, int], title: str = "ocean-ref view", visible: bool = True):
    """A glfw window with a current OpenGL 3.3 core context.

    Raises
    ------
    GLContextError
        No display, glfw cannot start, or no OpenGL 3.3 core context; one line that names the cause
        and points to ``ocean-ref capture``.
    """
    if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        raise GLContextError(NO_DISPLAY.format(why="$DISPLAY is not set"))
    try:
        import glfw
    except ImportError as e:
        raise GLContextError(NO_DISPLAY.format(why=f"the glfw library is missing: {e}")) from None
    glfw.ERROR_REPORTING = "raise"
    try:
        if not glfw.init():
            raise GLContextError(NO_DISPLAY.format(why="glfw cannot initialise"))
        glfw.window_hint(glfw.CONTEXT_VERSION_MAJOR, 3)
        glfw.window_hint(glfw.CONTEXT_VERSION_MINOR, 3)
        glfw.window_hint(glfw.OPENGL_PROFILE, glfw.OPENGL_CORE_PROFILE)
        glfw.window_hint(glfw.OPENGL_FORWARD_COMPAT, True)
        glfw.window_hint(glfw.VISIBLE, bool(visible))
        glfw.window_hint(glfw.RESIZABLE, True)
        win = glfw.create_window(int(size[0]), int(size[1]), title, None, None)
        if not win:
            raise GLContextError(NO_DISPLAY.format(why="no window with an OpenGL 3.3 core context"))
        glfw.make_context_current(win)
        glfw.swap_interval(0)
    except glfw.GLFWError as e:
        glfw.terminate()
        # pyGLFW's text is "(code) b'description'"
        why = re.sub(r"^\(\d+\) b?['\"](.*)['\"]$", r"\1", " ".join(str(e).split()))
        raise GLContextError(NO_DISPLAY.format(why=f"glfw: {why}")) from None
    finally:
        glfw.ERROR_REPORTING = "warn"
    return win


GLFW_SPECIAL = {"space": "SPACE", "escape": "ESCAPE", "backspace": "BACKSPACE", "up": "UP", "down": "DOWN",
                "left": "LEFT", "right": "RIGHT", "f12": "F12"}


def glfw_key_names() -> dict[int, str]:
    """glfw key codes -> viewer key names (glfw codes of printable keys are their US-layout ASCII)."""
    import glfw

    names = {getattr(glfw, f"KEY_{v}"): k for k, v in GLFW_SPECIAL.items()}
    names[glfw.KEY_LEFT_SHIFT] = names[glfw.KEY_RIGHT_SHIFT] = "shift"
    for code in range(32, 97):
        ch = chr(code).lower()
        if ch.isprintable() and not ch.isspace():
            names.setdefault(code, ch)
    return names


class Viewer:
    """The window, its context, the Ocean and the renderer, and the render loop.

    Parameters
    ----------
    scene : realtime.scene.Scene
    size : (int, int)
        Window (and render) size in pixels.
    screenshot_dir : path
        Where the screenshot key writes ``view-NNN-<strategy>.exr`` and ``.png``.
    keys : list of str, optional
        A key script: one key name per frame (see :func:`realtime.viewer.keys.parse_key_script`).
    """

    def __init__(self, scene, size=(640, 360), screenshot_dir="screenshots", keys=None, out=None,
                 fixed_dt: float | None = None):
        from ..gl import Renderer
        from ..gl.context import wrap_context
        from ..ocean import Ocean
        from .display import DisplayPasses
        from .hud import HudRaster

        self.out = out or sys.stdout
        self.size = (int(size[0]), int(size[1]))
        self.screenshot_dir = Path(screenshot_dir)
        self.script = list(keys or [])
        if fixed_dt is not None and not (0.0 < fixed_dt <= MAX_DT):
            raise SceneError("fixed clock step out of range", key="--dt", value=fixed_dt,
                             allowed=f"(0, {MAX_DT:g}] seconds")
        self.fixed_dt = fixed_dt
        scene = scene.with_values(camera__resolution=list(self.size))
        # the display first: without one, say so before any other work
        self.win = open_window(self.size)
        import glfw

        self.glfw = glfw
        self.passes = self.renderer = None
        try:
            self.control = ViewerControl(scene, registry_strategies(), out=self.out,
                                         exposure=scene.camera.exposure)
            self.ctx = wrap_context()
            self.passes = DisplayPasses(self.ctx)
            self.renderer = Renderer(self.ctx)
            self.ocean = Ocean(scene, self.control.strategy, size=self.size)
            self.hud = HudRaster()
        except BaseException:
            self.close()
            raise
        self.frames = 0
        self.fps = 0.0
        self.split = np.zeros(3)  # summed seconds of (ocean.step, GL submit, swap) over the frames
        self._key_names = glfw_key_names()
        self._dragging = False
        self._cursor = tuple(glfw.get_cursor_pos(self.win))
        glfw.set_key_callback(self.win, self._on_key)
        glfw.set_mouse_button_callback(self.win, self._on_button)
        glfw.set_cursor_pos_callback(self.win, self._on_cursor)
        glfw.set_framebuffer_size_callback(self.win, self._on_resize)
        self.fb_size = tuple(glfw.get_framebuffer_size(self.win))

    # glfw callbacks ---------------------------------------------------------------------------------
    def _on_key(self, win, code, scancode, action, mods):
        name = self._key_names.get(code)
        if name is None:
            return
        if action == self.glfw.PRESS or (action == self.glfw.REPEAT and name not in K.MOVE_KEYS
                                          and name not in K.LOOK_KEYS):
            self.control.press(name)
        elif action == self.glfw.RELEASE:
            self.control.release(name)

    def _on_button(self, win, button, action, mods):
        # the drag starts at the position of the last motion event, not glfw.get_cursor_pos(): that
        # asks the server for the pointer *now*, past motion events still queued behind the press
        if button == self.glfw.MOUSE_BUTTON_LEFT:
            self._dragging = action == self.glfw.PRESS

    def _on_cursor(self, win, x, y):
        x0, y0 = self._cursor
        self._cursor = (x, y)
        if self._dragging:
            self.control.drag(x - x0, y - y0)

    def _on_resize(self, win, w, h):
        if w > 0 and h > 0:
            self.fb_size = (int(w), int(h))

    # -----------------------------------------------------------------------------------------------
    def _sync_ocean(self) -> None:
        """Hand the control's changes to the Ocean: scene, strategy (re-drawn when waves changed)."""
        c = self.control
        self.ocean.scene = c.scene
        if c.strategy_changed:
            # a new strategy starts its life cycle at t (steady state)
            self.ocean.set_strategy(c.strategy)
        elif c.waves_changed:
            # new [waves] values: the life cycle fades to them (waves.transition = "immediate": re-drawn)
            self.ocean.retarget(c.scene)
        c.waves_changed = c.strategy_changed = False

    def _report_notes(self, frame) -> None:
        """Every new steepness cap or breaking note on stderr, once per change."""
        notes = tuple(n for n in frame.notes if "steepness limit" in n or "breaking" in n)
        if notes != getattr(self, "_notes", ()):
            for n in notes:
                print(f"view: note: {n}", file=sys.stderr, flush=True)
            self._notes = notes

    def _render(self, frame):
        """Draw the Frame into the renderer's HDR float target; return its colour texture.

        The texture is GL's (row 0 at the bottom), so the tone map needs no flip; nothing is read
        back unless a screenshot asks for it.
        """
        self.renderer.prepare(frame)
        self.renderer.draw(frame)
        return self.renderer.target(frame.size).color_attachments[0]

    def write_screenshot(self, frame) -> tuple[Path, Path]:
        """``view-NNN-<strategy>.exr`` (every layer of the render, linear) and ``.png`` (tone-mapped),
        read back from the float target the last frame was drawn into."""
        from ..exr import tonemap_srgb, write_exr, write_png
        from ..gl.context import renderer_string

        d = self.screenshot_dir
        n = 0
        while (d / f"view-{n:03d}-{frame.strategy}.exr").exists():
            n += 1
        base = d / f"view-{n:03d}-{frame.strategy}"
        # the scene as seen: the drawn camera written into [camera], so a capture can reproduce the view
        cam = frame.camera
        sc = frame.scene.with_values(camera__eye=list(cam.eye), camera__target=list(cam.target),
                                     camera__up=list(cam.up))
        meta = {"tool": "ocean-ref view", "scene": sc.to_dict(), "scene_digest": sc.digest(),
                "strategy": frame.strategy, "time": frame.time, "exposure": self.control.exposure,
                "camera": {"eye": list(frame.camera.eye), "target": list(frame.camera.target)},
                "renderer": renderer_string(self.ctx), "notes": list(frame.notes)}
        result = self.renderer.read(frame.size)
        write_exr(base.with_suffix(".exr"), result.exr_layers(), meta)
        write_png(base.with_suffix(".png"), tonemap_srgb(result.rgb, self.control.exposure))
        return base.with_suffix(".exr"), base.with_suffix(".png")

    def run(self, frames: int | None = None) -> int:
        """The render loop; returns the number of frames drawn. Ends on Escape, window close, after
        ``frames`` frames, or when a key script that ends with ``escape`` gets there."""
        glfw, c = self.glfw, self.control
        last = time.perf_counter()
        fps_t0, fps_n = last, 0
        max_amp = float(self.ocean.strategy.max_amp)
        while not glfw.window_should_close(self.win) and not c.quit:
            if frames is not None and self.frames >= frames:
                break
            glfw.poll_events()
            scripted = self.script.pop(0) if self.script else None
            if scripted is not None and scripted != "wait":
                c.press(scripted)
            now = time.perf_counter()
            # the first frame shows t = 0; then the wall clock, or the fixed step of --dt (then frame k
            # shows t = k dt: the waves build_frame gives at that t, the life cycle being a function of t)
            dt = 0.0 if self.frames == 0 else (self.fixed_dt if self.fixed_dt is not None else now - last)
            c.update(dt, max_amp)
            last = now
            if c.quit:
                break
            self._sync_ocean()
            if self.fb_size != self.size:
                self.size = self.fb_size
                self.ocean.size = self.size
            self.ocean.set_camera(c.camera(self.size))
            t_a = time.perf_counter()
            frame = self.ocean.step(c.t)
            max_amp = float(frame.max_amp)
            t_b = time.perf_counter()
            hdr = self._render(frame)
            self.ctx.screen.use()
            self.ctx.viewport = (0, 0, *self.fb_size)
            self.passes.tonemap(hdr, c.exposure)
            fps_n += 1
            if now - fps_t0 >= FPS_PERIOD:
                self.fps, fps_t0, fps_n = fps_n / (now - fps_t0), now, 0
            self._report_notes(frame)
            img = self.hud.update(c.hud(self.fps, self.ocean.strategy.summary()))
            if img is not None:
                self.passes.set_hud(img)
            self.passes.draw_hud(self.fb_size)
            t_c = time.perf_counter()
            glfw.swap_buffers(self.win)
            # where the frame went: ocean.step (CPU), GL submission (uploads, draw calls, tone map,
            # HUD), and the swap, which waits for the GL work (llvmpipe renders at the flush)
            self.split += (t_b - t_a, t_c - t_b, time.perf_counter() - t_c)
            if c.screenshot:
                c.screenshot = False
                try:
                    exr, png = self.write_screenshot(frame)
                    c.say(f"screenshot {exr} {png}")
                except ImageIOError as e:  # an unwritable folder ends no session
                    c.say(f"screenshot failed: {e}")
            if scripted is not None and scripted != "wait":
                c.release(scripted)
            self.frames += 1
        return self.frames

    def close(self) -> None:
        try:
            for part in (self.passes, self.renderer):
                if part is not None:
                    part.release()
        finally:
            self.glfw.destroy_window(self.win)
            self.glfw.terminate()


def run_viewer(scene, *, size=(640, 360), frames=None, screenshot_dir="screenshots", keys=None,
               fixed_dt: float | None = None) -> int:
    """Open the viewer on ``scene`` and run it; return the number of frames drawn.

    ``fixed_dt`` advances the clock by that many seconds per frame instead of the wall clock
    (reproducible demos and screenshots).

    Raises
    ------
    GLContextError
        No display or no OpenGL 3.3 context (the message points to ``ocean-ref capture``).
    """
    v = Viewer(scene, size=size, screenshot_dir=screenshot_dir, keys=keys, fixed_dt=fixed_dt)
    try:
        print(f"ocean-ref view: {scene.name}, {v.size[0]}x{v.size[1]}, "
              f"{v.ctx.info.get('GL_RENDERER', '?')}; h prints the keys", flush=True)
        t0 = time.perf_counter()
        n = v.run(frames)
        wall = time.perf_counter() - t0
        ms = 1e3 * v.split / max(n, 1)
        print(f"ocean-ref view: {n} frames in {wall:.2f} s ({n / max(wall, 1e-9):.1f} fps on average); "
              f"per frame: ocean.step {ms[0]:.1f} ms, GL submit {ms[1]:.1f} ms, swap {ms[2]:.1f} ms",
              flush=True)
        return n
    finally:
        v.close()
