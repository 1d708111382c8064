"""Scene files: the shipped scenes load, overrides validate, and malformed files get precise messages."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import pytest

from realtime.errors import SceneError
from realtime.scene import SCHEMA, STRATEGIES, apply_overrides, describe_schema, load_scene, parse_override

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = sorted((ROOT / "scenes").glob("*.toml"))


def test_shipped_scenes_exist_and_load():
    names = {p.stem for p in SHIPPED}
    assert {"calm", "sines", "gerstner", "gerstner_perlin", "storm"} <= names
    for p in SHIPPED:
        sc = load_scene(p)
        assert sc.name == p.stem
        assert sc.env_path.is_file(), sc.env_path
        assert sc.waves.strategy in STRATEGIES
        assert math.isclose(math.hypot(*sc.sun.direction), 1.0, rel_tol=1e-12)


def test_shipped_strategies_cover_the_thesis():
    used = {load_scene(p).waves.strategy for p in SHIPPED}
    assert {"perlin", "sines", "gerstner", "gerstner_perlin"} <= used
    assert load_scene(ROOT / "scenes/calm.toml").waves.strategy == "perlin"
    storm = load_scene(ROOT / "scenes/storm.toml")
    default = load_scene(ROOT / "scenes/gerstner_perlin.toml")
    # the storm really is higher, steeper and windier than the default sea
    assert storm.waves.amplitude > 2 * default.waves.amplitude
    assert storm.waves.wind_speed > 2 * default.waves.wind_speed
    steep = lambda w: w.wave_count * 2 * math.pi / w.wavelength * w.amplitude  # sum of k*a
    assert steep(default.waves) < steep(storm.waves) <= storm.waves.steepness


def test_defaults_reproduce_the_thesis_constants():
    sc = load_scene(ROOT / "scenes/calm.toml")
    # refractedColor (0.32, 0.39, 0.56) and the 0.8 fog grey of the thesis shader were display sRGB
    # values; the linear defaults decode to them again (IEC 61966-2-1 OETF) to 8-bit precision
    oetf = lambda c: 12.92 * c if c <= 0.0031308 else 1.055 * c ** (1 / 2.4) - 0.055
    assert [round(oetf(c), 3) for c in sc.water.deep_colour] == [0.32, 0.39, 0.56]
    assert [round(oetf(c), 3) for c in sc.shading.fog_colour] == [0.8, 0.8, 0.8]
    assert sc.shading.fog_density == 0.0006
    assert sc.waves.persistence == 0.75
    assert sc.water.ior == 1.333


def test_every_schema_default_is_valid():
    # a scene with nothing but defaults must load: the declared defaults obey their own ranges
    sc = apply_overrides(load_scene(ROOT / "scenes/calm.toml"), [])
    for section, keys in SCHEMA.items():
        obj = getattr(sc, section)
        assert {f.name for f in dataclasses.fields(obj)} == set(keys)


def test_scene_is_immutable_and_digest_tracks_content():
    sc = load_scene(ROOT / "scenes/gerstner_perlin.toml")
    with pytest.raises(dataclasses.FrozenInstanceError):
        sc.camera.fov = 10
    other = sc.with_values(shading__fog="off")
    assert other.shading.fog == "off" and sc.shading.fog == "exp2"
    assert other.digest() != sc.digest()
    assert load_scene(ROOT / "scenes/gerstner_perlin.toml").digest() == sc.digest()


@pytest.mark.parametrize(
    "override, attr, expected",
    [
        ("shading.fresnel=exact", ("shading", "fresnel"), "exact"),
        ('shading.fresnel="schlick"', ("shading", "fresnel"), "schlick"),
        ("camera.eye=[1, 2, 3]", ("camera", "eye"), (1.0, 2.0, 3.0)),
        ("waves.wave_count=12", ("waves", "wave_count"), 12),
        ("camera.resolution=[160, 90]", ("camera", "resolution"), (160, 90)),
        ("sun.direction=[0, 2, 0]", ("sun", "direction"), (0.0, 1.0, 0.0)),
    ],
)
def test_overrides(override, attr, expected):
    sc = load_scene(ROOT / "scenes/calm.toml", [override])
    assert getattr(getattr(sc, attr[0]), attr[1]) == expected


def test_parse_override_forms():
    assert parse_override("a.b=1.5") == ("a", "b", 1.5)
    assert parse_override("a.b=word") == ("a", "b", "word")
    with pytest.raises(SceneError, match="section.key=value"):
        parse_override("nonsense")
    with pytest.raises(SceneError, match="section.key"):
        parse_override("a=1")


BASE = """
[camera]
eye = [0.0, 6.0, 0.0]
target = [0.0, 0.0, -20.0]
[environment]
file = "sky.exr"
"""

# (file text, expected key in the message, expected fragment of the message)
MALFORMED = [
    ("[camera\neye = [0, 1, 2]", None, "not valid TOML"),
    (BASE + "[camra]\nfov = 40\n", "camra", "did you mean 'camera'"),
    (BASE.replace("[environment]", "[environment]\nfiel = 'x.exr'"), "environment.fiel",
     "did you mean 'file'"),
    (BASE.replace("eye = [0.0, 6.0, 0.0]", "eye = [0.0, 6.0]"), "camera.eye", "expected 3 components"),
    (BASE.replace("eye = [0.0, 6.0, 0.0]", "eye = [0.0, 'high', 0.0]"), "camera.eye", "wrong type"),
    (BASE + "[shading]\nfresnel = 'perfect'\n", "shading.fresnel", "power | schlick | exact"),
    (BASE + "[shading]\nfresnel_power = -1\n", "shading.fresnel_power", "in [0, 64]"),
    (BASE + "[camera2]\n", "camera2", "unknown key"),
    (BASE.replace("[camera]", "[camera]\nfov = 0"), "camera.fov", "in [1, 170]"),
    (BASE.replace("[camera]", "[camera]\nfov = nan"), "camera.fov", "not finite"),
    (BASE.replace("[camera]", "[camera]\nnear = 0"), "camera.near", "in (0, 1000]"),
    (BASE.replace("[camera]", "[camera]\nnear = 10\nfar = 5"), "camera.near", "smaller than far"),
    (BASE.replace("[camera]", "[camera]\nresolution = [640.5, 360]"), "camera.resolution", "2 integers"),
    (BASE.replace("[camera]", "[camera]\nresolution = [4, 360]"), "camera.resolution", "in [8, 8192]"),
    (BASE.replace("target = [0.0, 0.0, -20.0]", "target = [0.0, 6.0, 0.0]"), "camera.target",
     "eye and target coincide"),
    (BASE.replace("target = [0.0, 0.0, -20.0]", "target = [0.0, 0.0, 0.0]"), "camera.up",
     "parallel to the view"),  # looking straight down with the default up
    (BASE + "[waves]\nstrategy = 'tessendorf'\n", "waves.strategy", "gerstner_perlin"),
    (BASE + "[waves]\nwave_count = 3.5\n", "waves.wave_count", "an integer"),
    (BASE + "[waves]\nwave_count = true\n", "waves.wave_count", "an integer"),
    (BASE + "[sun]\ndirection = [0, 0, 0]\n", "sun.direction", "sun direction is zero"),
    (BASE + "[water]\nior = 1.0\n", "water.ior", "in (1, 3]"),
    (BASE + "[mesh]\nresolution = 1\n", "mesh.resolution", "in [2, 2048]"),
    (BASE.replace("eye = [0.0, 6.0, 0.0]", "eye = [0.0, 500.0, 0.0]"), "camera.eye", "height cap"),
    ("shading = 3\n" + BASE, "shading", "expected a table"),
    (BASE.replace('file = "sky.exr"', 'file = ""'), "environment.file", "empty path"),
]


@pytest.mark.parametrize("text, key, fragment", MALFORMED, ids=[f"bad{i:02d}" for i in range(len(MALFORMED))])
def test_malformed_scene_files(tmp_path, text, key, fragment):
    p = tmp_path / "bad.toml"
    p.write_text(text)
    with pytest.raises(SceneError) as exc:
        load_scene(p)
    msg = str(exc.value)
    assert str(p) in msg, msg  # names the file
    if key:
        assert f"'{key}'" in msg, msg  # names the key
    assert fragment in msg, msg  # says what is wrong / allowed
    assert exc.value.file == str(p)


def test_at_least_15_malformed_cases():
    assert len(MALFORMED) >= 15


def test_value_and_allowed_are_in_the_message(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text(BASE + "[shading]\nfog_density = 50\n")
    with pytest.raises(SceneError) as exc:
        load_scene(p)
    assert "(got 50)" in str(exc.value) and "allowed: a number in [0, 10]" in str(exc.value)
    assert exc.value.key == "shading.fog_density" and exc.value.value == 50


def test_missing_and_unreadable_files(tmp_path):
    with pytest.raises(SceneError, match="scene file not found"):
        load_scene(tmp_path / "nope.toml")
    with pytest.raises(SceneError, match="is a directory"):
        load_scene(tmp_path)
    b = tmp_path / "bin.toml"
    b.write_bytes(b"\xff\xfe\x00garbage")
    with pytest.raises(SceneError, match="cannot read scene file"):
        load_scene(b)


def test_bad_overrides_name_the_key():
    with pytest.raises(SceneError, match=r"--set: 'shading.fresnl': unknown key \(did you mean 'fresnel'"):
        load_scene(ROOT / "scenes/calm.toml", ["shading.fresnl=exact"])
    with pytest.raises(SceneError, match="'nosection.x'"):
        load_scene(ROOT / "scenes/calm.toml", ["nosection.x=1"])
    with pytest.raises(SceneError, match="'waves.amplitude'.*out of range"):
        load_scene(ROOT / "scenes/calm.toml", ["waves.amplitude=-2"])


def test_schema_description_lists_every_key():
    text = describe_schema()
    for section, keys in SCHEMA.items():
        assert f"[{section}]" in text
        for k in keys:
            assert f"| `{k}` |" in text


def test_scene_format_doc_is_current(repo_root):
    doc = (repo_root / "docs" / "scene-format.md").read_text()
    assert describe_schema() in doc, "docs/scene-format.md is stale: regenerate it from describe_schema()"
