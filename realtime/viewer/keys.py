"""The viewer's key map: key names, the parameter steps they make, and the key-script syntax.

Everything here is window-free so that it can be tested without a display. A parameter step goes
through the validated scene model (:meth:`realtime.scene.Scene.with_values`): a value that would leave
its :data:`realtime.scene.SCHEMA` range is clamped to the range (with a note), and a change the scene
model refuses (a cross-check between keys) leaves the scene as it was, with the model's message.
The thesis' GLUT application changed the same parameters from the keyboard (spec §5,
``GLUTWindowWrapper``); the bindings below are this project's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..errors import SceneError
from ..scene import SCHEMA

# Key names: printable keys are their lower-case character; the others have names. ``KEY_ALIASES``
# maps the spellings accepted in key scripts (and xdotool's keysym names) onto these.
SPECIAL_KEYS = ("space", "escape", "backspace", "up", "down", "left", "right", "f12", "shift")
KEY_ALIASES = {
    "esc": "escape", "spc": "space", "bs": "backspace", "comma": ",", "period": ".", "minus": "-",
    "equal": "=", "plus": "=", "bracketleft": "[", "bracketright": "]", "leftbracket": "[",
    "rightbracket": "]", "semicolon": ";", "apostrophe": "'", "slash": "/", "backslash": "\\",
}


def key_name(text: str) -> str:
    """Canonical name of a key as written by a user (``'W'`` -> ``'w'``, ``'Esc'`` -> ``'escape'``).

    Raises
    ------
    SceneError
        For a name that is neither a single printable character nor a known key name.
    """
    t = text.strip()
    if len(t) == 1 and t.isprintable() and not t.isspace():
        return t.lower()
    low = t.lower()
    low = KEY_ALIASES.get(low, low)
    if low in SPECIAL_KEYS or (len(low) == 1 and low.isprintable()):
        return low
    raise SceneError("unknown key name", key="--keys", value=text,
                     allowed="a single character, or " + ", ".join(SPECIAL_KEYS + tuple(KEY_ALIASES)))


def parse_key_script(text: str) -> list[str]:
    """Split a key script ``"1,p,w*10,esc"`` into one key name per frame.

    Tokens are separated by commas (write a comma key as ``comma``); ``name*N`` repeats a key on N
    consecutive frames (a movement key moves one frame's worth per press), and ``wait`` or ``wait*N``
    lets frames pass without a key.

    Raises
    ------
    SceneError
        For an unknown key name or a bad repeat count.
    """
    out: list[str] = []
    for raw in text.split(","):
        tok = raw.strip()
        if not tok:
            continue
        n = 1
        if "*" in tok[1:]:
            tok, _, count = tok.rpartition("*")
            if not count.isdigit() or not 1 <= int(count) <= 100000:
                raise SceneError("bad repeat count in key script", key="--keys", value=raw.strip(),
                                 allowed="name*N with N an integer in [1, 100000]")
            n = int(count)
        name = "wait" if tok.lower() == "wait" else key_name(tok)
        out.extend([name] * n)
    return out


@dataclass(frozen=True)
class Step:
    """One parameter change: ``value = value + amount`` (``op='add'``) or ``value * amount`` (``'mul'``);
    for a direction (``sun.direction``) ``op='elevation'`` or ``'azimuth'`` adds ``amount`` degrees to
    its elevation above the horizon or its azimuth (from +x towards +z).

    ``floor`` is where a multiplicative increase starts from when the value is 0 (0 times anything
    stays 0); ``wrap`` keeps an angle in (-180, 180] instead of clamping it.
    """

    section: str
    key: str
    op: str
    amount: float
    floor: float = 0.0
    wrap: bool = False

    @property
    def dotted(self) -> str:
        return f"{self.section}.{self.key}"


def _clamp_to_schema(section: str, key: str, v: float) -> tuple[float, str | None]:
    """Clamp ``v`` into the key's declared range; return the value and a note if it was clamped."""
    k = SCHEMA[section][key]
    if k.lo is not None and (v < k.lo or (k.lo_open and v <= k.lo)):
        lo = k.lo if not k.lo_open else math.nextafter(k.lo, math.inf)
        return lo, f"{section}.{key}: {k.lo:g} is the smallest allowed value ({k.allowed()})"
    if k.hi is not None and v > k.hi:
        return k.hi, f"{section}.{key}: {k.hi:g} is the largest allowed value ({k.allowed()})"
    return v, None


SUN_ELEVATION_RANGE = (-89.0, 89.0)  # degrees: a direction off the pole keeps its azimuth


def elevation_azimuth(d) -> tuple[float, float]:
    """(elevation, azimuth) in degrees of a direction (y up; azimuth from +x towards +z). The sun keys turn
    ``sun.direction`` and, with ``sun.model = "position"``, ``sun.position`` about the origin with it."""
    x, y, z = (float(c) for c in d)
    return math.degrees(math.atan2(y, math.hypot(x, z))), math.degrees(math.atan2(z, x))


def from_elevation_azimuth(el: float, az: float) -> tuple[float, float, float]:
    e, a = math.radians(el), math.radians(az)
    return (math.cos(e) * math.cos(a), math.sin(e), math.cos(e) * math.sin(a))


def _turn(step: Step, old) -> tuple[tuple[float, float, float], str | None]:
    """A direction turned by ``step`` (elevation clamped to :data:`SUN_ELEVATION_RANGE`, azimuth wrapped)."""
    el, az = elevation_azimuth(old)
    note = None
    if step.op == "elevation":
        lo, hi = SUN_ELEVATION_RANGE
        el = el + step.amount
        if not lo <= el <= hi:
            el = min(max(el, lo), hi)
            note = f"{step.dotted}: elevation kept in [{lo:g}, {hi:g}] deg"
    else:
        az = (az + step.amount + 180.0) % 360.0 - 180.0
    return from_elevation_azimuth(el, az), note


def describe(scene, step: Step) -> str:
    """``key = value`` of the key a step changes, as the viewer says it."""
    v = getattr(getattr(scene, step.section), step.key)
    if step.op in ("elevation", "azimuth"):
        el, az = elevation_azimuth(v)
        return f"{step.dotted}: elevation {el:.1f} deg, azimuth {az:.1f} deg"
    return f"{step.dotted} = {v:.4g}"


def apply_step(scene, step: Step):
    """Apply one :class:`Step` to ``scene``; return ``(new_scene, note)``.

    ``note`` is None when the change went through unchanged; otherwise it says why the value was
    clamped, or why the scene model refused the change (then ``new_scene is scene``).
    """
    old = getattr(getattr(scene, step.section), step.key)
    if step.op in ("elevation", "azimuth"):
        v, note = _turn(step, old)
        values = {f"{step.section}__{step.key}": list(v)}
        if step.section == "sun" and scene.sun.model == "position":  # the thesis' sun turns with it
            r = math.hypot(*scene.sun.position)
            values["sun__position"] = [r * c for c in v]
        try:
            return scene.with_values(**values), note
        except SceneError as e:
            return scene, f"refused: {e}"
    if step.op == "add":
        v = old + step.amount
    elif step.op == "mul":
        v = step.floor if (old == 0 and step.amount > 1) else old * step.amount
    else:
        raise ValueError(f"unknown step op {step.op!r}")
    note = None
    if step.wrap:
        v = (v + 180.0) % 360.0 - 180.0
        v = 180.0 if v == -180.0 else v
    else:
        v, note = _clamp_to_schema(step.section, step.key, v)
    if SCHEMA[step.section][step.key].kind == "int":
        v = int(round(v))
    if v == old:
        return scene, note
    try:
        return scene.with_values(**{f"{step.section}__{step.key}": v}), note
    except SceneError as e:
        return scene, f"refused: {e}"


def cycle_choice(scene, section: str, key: str, choices: tuple[str, ...] | None = None):
    """The scene with ``section.key`` set to the next of its allowed choices (wrapping)."""
    choices = choices or SCHEMA[section][key].choices
    cur = getattr(getattr(scene, section), key)
    nxt = choices[(choices.index(cur) + 1) % len(choices)] if cur in choices else choices[0]
    return scene.with_values(**{f"{section}__{key}": nxt})


# The parameter keys: (decrease key, increase key, label, step down, step up). The labels are what
# ``h`` prints and the HUD shows.
PARAM_KEYS: tuple[tuple[str, str, str, Step, Step], ...] = (
    ("z", "x", "wind direction -/+ 15 deg", Step("waves", "wind_direction", "add", -15.0, wrap=True),
     Step("waves", "wind_direction", "add", 15.0, wrap=True)),
    ("c", "v", "wind speed -/+ 1 m/s", Step("waves", "wind_speed", "add", -1.0),
     Step("waves", "wind_speed", "add", 1.0)),
    ("r", "t", "amplitude /x 1.25", Step("waves", "amplitude", "mul", 1 / 1.25),
     Step("waves", "amplitude", "mul", 1.25, floor=0.05)),
    ("y", "u", "wavelength /x 1.25", Step("waves", "wavelength", "mul", 1 / 1.25),
     Step("waves", "wavelength", "mul", 1.25, floor=1.0)),
    ("n", "m", "Fresnel power -/+ 0.5", Step("shading", "fresnel_power", "add", -0.5),
     Step("shading", "fresnel_power", "add", 0.5)),
    (",", ".", "fog density /x 1.5", Step("shading", "fog_density", "mul", 1 / 1.5),
     Step("shading", "fog_density", "mul", 1.5, floor=1e-4)),
    ("k", "l", "bumpyness -/+ 0.1", Step("shading", "bumpyness", "add", -0.1),
     Step("shading", "bumpyness", "add", 0.1)),
    ("[", "]", "time scale /x 2", Step("time", "scale", "mul", 0.5),
     Step("time", "scale", "mul", 2.0, floor=0.125)),
    ("i", "o", "sun elevation -/+ 5 deg", Step("sun", "direction", "elevation", -5.0),
     Step("sun", "direction", "elevation", 5.0)),
    ("g", "j", "sun azimuth -/+ 15 deg", Step("sun", "direction", "azimuth", -15.0),
     Step("sun", "direction", "azimuth", 15.0)),
    (";", "'", "mesh resolution /x 2", Step("mesh", "resolution", "mul", 0.5),
     Step("mesh", "resolution", "mul", 2.0)),
    ("/", "\\", "wave count -/+ 1 (through the life cycle)", Step("waves", "wave_count", "add", -1.0),
     Step("waves", "wave_count", "add", 1.0)),
)

STEP_OF_KEY: dict[str, Step] = {}
for _dn, _up, _label, _sdn, _sup in PARAM_KEYS:
    STEP_OF_KEY[_dn], STEP_OF_KEY[_up] = _sdn, _sup

# Keys that act while held (navigation): forward/back, left/right, down/up.
MOVE_KEYS = {"w": (1, 0, 0), "s": (-1, 0, 0), "d": (0, 1, 0), "a": (0, -1, 0), "e": (0, 0, 1),
             "q": (0, 0, -1)}
LOOK_KEYS = {"left": (-1, 0), "right": (1, 0), "up": (0, 1), "down": (0, -1)}

# Other single actions: key -> (action id, label).
ACTION_KEYS: dict[str, tuple[str, str]] = {
    "b": ("cycle_fresnel", "cycle Fresnel model " + " / ".join(SCHEMA["shading"]["fresnel"].choices)),
    "f": ("toggle_fog", "fog on / off"),
    "-": ("exposure_down", "exposure -0.5 stop"),
    "=": ("exposure_up", "exposure +0.5 stop"),
    "space": ("pause", "pause / resume time"),
    "p": ("screenshot", "screenshot: EXR (all layers) + PNG"),
    "backspace": ("reset_camera", "camera back to the scene's"),
    "h": ("help", "print this key map"),
    "escape": ("quit", "quit"),
}


def strategy_keys(names) -> dict[str, str]:
    """Digit keys for the strategies of the registry, in its order: ``{'1': names[0], ...}`` (1-9)."""
    names = list(names)
    if len(names) > 9:
        names = names[:9]
    return {str(i + 1): n for i, n in enumerate(names)}


def key_map_text(strategies) -> str:
    """The key map as plain text (what ``h`` prints)."""
    lines = ["keys of the viewer:"]
    for k, n in strategy_keys(strategies).items():
        lines.append(f"  {k:<11} strategy {n}")
    lines.append(f"  {'w a s d':<11} move forward / left / back / right (shift: faster)")
    lines.append(f"  {'q e':<11} move down / up (height capped by camera.max_height, kept above the waves)")
    lines.append(f"  {'mouse drag':<11} look around; arrow keys too")
    for dn, up, label, _, _ in PARAM_KEYS:
        lines.append(f"  {dn} {up:<9} {label}")
    for k, (_, label) in ACTION_KEYS.items():
        lines.append(f"  {k:<11} {label}")
    return "\n".join(lines)


def check_bindings(strategies) -> None:
    """Assert that no key is bound twice (a programming error, checked at start-up and in tests)."""
    seen: dict[str, str] = {}
    groups = [("strategy", strategy_keys(strategies)), ("param", STEP_OF_KEY), ("move", MOVE_KEYS),
              ("look", LOOK_KEYS), ("action", ACTION_KEYS)]
    for g, keys in groups:
        for k in keys:
            if k in seen:
                raise AssertionError(f"key {k!r} bound twice ({seen[k]} and {g})")
            seen[k] = g
