"""The viewer's window-free control: everything the keys and the mouse change.

:class:`ViewerControl` holds the scene, the strategy, the fly camera, the exposure, the clock and the
pause state, and changes them on key presses (:meth:`ViewerControl.press`: glfw callbacks and key
scripts alike), mouse drags and the frame clock (:meth:`ViewerControl.update`). It opens no window and
needs no GL, so it can be tested and scripted; the window (:mod:`realtime.viewer.window`) reads its
state each frame and clears the requests it carries out (``waves_changed``, ``strategy_changed``,
``screenshot``, ``quit``).
"""

from __future__ import annotations

import sys
from dataclasses import dataclass, field

import numpy as np

from ..camera import CameraState
from ..errors import SceneError
from . import keys as K
from .hud import hud_lines
from .nav import FlyCamera, height_band

MOVE_SPEED = 8.0  # m/s of W/A/S/D/Q/E
FAST = 4.0  # speed factor while shift is held
LOOK_SPEED = 60.0  # deg/s of the arrow keys
MOUSE_DEG_PER_PX = 0.2
EXPOSURE_STEP = 0.5  # stops per key press
MAX_DT = 0.25  # s; a longer frame (a stall, a breakpoint) advances the clock by this much only


def registry_strategies() -> list[str]:
    """The strategy names of :data:`realtime.waves.STRATEGIES`, in key order."""
    from ..waves import STRATEGIES  # the registry imports every strategy module

    return list(STRATEGIES)


@dataclass
class ViewerControl:
    """The state the keys and the mouse change; window-free.

    Parameters
    ----------
    scene : realtime.scene.Scene
        The validated scene; every parameter change makes a new one through
        :func:`realtime.viewer.keys.apply_step` (schema-clamped, cross-checked).
    strategies : list of str
        The registry's strategy names, in key order (``1`` is the first).
    """

    scene: object
    strategies: list[str]
    out: object = None  # where notes and the key map are printed (default sys.stdout)
    exposure: float = 0.0
    paused: bool = False
    t: float = 0.0
    fly: FlyCamera = None
    strategy: str = ""
    note: str | None = None
    held: set = field(default_factory=set)
    # what the last presses asked the window to do (the viewer clears them)
    waves_changed: bool = False
    strategy_changed: bool = False
    screenshot: bool = False
    quit: bool = False

    def __post_init__(self):
        K.check_bindings(self.strategies)
        self.keys_of_strategy = K.strategy_keys(self.strategies)
        if not self.strategy:
            self.strategy = self.scene.waves.strategy
        if self.strategy not in self.strategies:
            raise SceneError("strategy is not in the registry", key="waves.strategy", value=self.strategy,
                             allowed=" | ".join(self.strategies))
        if self.fly is None:
            self.fly = FlyCamera.from_scene(self.scene.camera)
        self.home = self.fly

    # --------------------------------------------------------------------------------------------
    def say(self, text: str) -> None:
        """A note for the user: printed, and shown on the HUD until the next one."""
        self.note = text
        print(text, file=self.out or sys.stdout, flush=True)

    def press(self, key: str) -> None:
        """One key press (glfw callback or key script); ``key`` as :func:`realtime.viewer.keys.key_name`.

        A change the scene model refuses is reported as a note; the state stays as it was.
        """
        try:
            self._press(key)
        except SceneError as e:
            self.say(f"refused: {e}")

    def _press(self, key: str) -> None:
        if key in K.MOVE_KEYS or key in K.LOOK_KEYS or key == "shift":
            self.held.add(key)
            return
        if key in self.keys_of_strategy:
            name = self.keys_of_strategy[key]
            if name != self.strategy:
                self.scene = self.scene.with_values(waves__strategy=name)  # validated first
                self.strategy = name
                self.strategy_changed = True
            self.say(f"strategy {name}")
            return
        if key in K.STEP_OF_KEY:
            step = K.STEP_OF_KEY[key]
            new, why = K.apply_step(self.scene, step)
            if new is not self.scene:
                self.waves_changed |= step.section == "waves"
                self.scene = new
            self.say(K.describe(self.scene, step) + (f"  ({why})" if why else ""))
            return
        action = K.ACTION_KEYS.get(key, (None,))[0]
        if action == "cycle_fresnel":
            self.scene = K.cycle_choice(self.scene, "shading", "fresnel")
            self.say(f"shading.fresnel = {self.scene.shading.fresnel}")
        elif action == "toggle_fog":
            self.scene = self.scene.with_values(shading__fog="off" if self.scene.shading.fog != "off"
                                                else "exp2")
            self.say(f"shading.fog = {self.scene.shading.fog}")
        elif action in ("exposure_down", "exposure_up"):
            self.exposure += EXPOSURE_STEP if action == "exposure_up" else -EXPOSURE_STEP
            self.say(f"exposure {self.exposure:+.1f} stops")
        elif action == "pause":
            self.paused = not self.paused
            self.say("paused" if self.paused else "running")
        elif action == "screenshot":
            self.screenshot = True
        elif action == "reset_camera":
            self.fly = self.home
            self.say("camera reset")
        elif action == "help":
            print(K.key_map_text(self.strategies), file=self.out or sys.stdout, flush=True)
        elif action == "quit":
            self.quit = True
        else:
            self.note = f"key {key!r} does nothing (h: keys)"

    def release(self, key: str) -> None:
        self.held.discard(key)

    def look(self, dyaw: float, dpitch: float) -> None:
        self.fly = self.fly.look(dyaw, dpitch)

    def drag(self, dx: float, dy: float) -> None:
        """A mouse drag of ``(dx, dy)`` window pixels: right looks right, up looks up (screen y grows
        downwards), :data:`MOUSE_DEG_PER_PX` degrees per pixel."""
        self.look(dx * MOUSE_DEG_PER_PX, -dy * MOUSE_DEG_PER_PX)

    def update(self, dt: float, max_amp: float) -> None:
        """Advance the clock (unless paused) and fly with the held keys over ``dt`` seconds of wall time.

        The camera stays in :func:`realtime.viewer.nav.height_band` of ``max_amp`` (the strategy's
        wave band) and the scene's ``camera.max_height``.
        """
        dt = min(max(dt, 0.0), MAX_DT)
        if not self.paused:
            self.t += dt * float(self.scene.time.scale)
        speed = MOVE_SPEED * (FAST if "shift" in self.held else 1.0) * dt
        mv = np.zeros(3)
        for k in self.held & K.MOVE_KEYS.keys():
            mv += K.MOVE_KEYS[k]
        lk = np.zeros(2)
        for k in self.held & K.LOOK_KEYS.keys():
            lk += K.LOOK_KEYS[k]
        if lk.any():
            self.fly = self.fly.look(lk[0] * LOOK_SPEED * dt, lk[1] * LOOK_SPEED * dt)
        lo, hi = height_band(max_amp, float(self.scene.camera.max_height), float(self.scene.camera.near))
        self.fly = self.fly.move(mv[0] * speed, mv[1] * speed, mv[2] * speed, lo, hi)

    def hud(self, fps: float, drawn: str = "") -> list[str]:
        """The HUD text of the current state (:func:`realtime.viewer.hud.hud_lines`); ``drawn`` is the
        strategy's line of the amplitudes actually drawn (``WaveStrategy.summary``)."""
        return hud_lines(fps=fps, strategy=self.strategy, scene=self.scene, eye=self.fly.eye,
                         exposure=self.exposure, paused=self.paused, t=self.t, note=self.note, drawn=drawn)

    def camera(self, size: tuple[int, int]) -> CameraState:
        """The render camera: the fly camera with the scene's lens at ``size = (W, H)``."""
        c = self.scene.camera
        return CameraState(self.fly.eye, self.fly.target, (0.0, 1.0, 0.0), float(c.fov), float(c.near),
                           float(c.far), int(size[0]), int(size[1]))
