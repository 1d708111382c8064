"""Regenerate the stored Mitsuba-twin references: ``python -m tests.regen_reference``.

The only writer of ``tests/references/reference/``. Run it when the physical twin changes *on
purpose* (say why in the commit), never to make a failing regression pass. Each case is a physical
render of a sine swell (:func:`ocean_ref.twin.flat.swell_frame`, independent of the wave strategies)
with its variance and metadata; ``tests/test_twin_regression.py`` re-renders each case with another
seed and compares per pixel with a Welch t-test (bounds in ``tolerances.toml [golden.reference]``).
"""

from __future__ import annotations

import sys
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "tests" / "references" / "reference"
REF_SEED = 1000  # the test renders with scene.reference.seed (0): independent samples

# name -> scene overrides (on top of BASE); every physical ingredient is covered by some case
BASE = {"camera": {"eye": [0.0, 3.0, 0.0], "target": [0.0, 0.0, -6.0], "fov": 45.0},
        "sun": {"direction": [0.2, 0.5, -1.0], "radiance": 40.0, "angular_diameter": 2.0}}
CASES = {
    # smooth dielectric + C eta^2 emitter; the sun disk rasterised into the sky
    "swell_emitter": {"shading": {"foam": "off", "fog": "off", "specular": "off"}},
    # Beckmann glint from the Phong exponent, foam mixture, exp2 fog medium (volpath)
    "swell_glint_foam_fog": {"shading": {"foam": "heuristic", "fog": "exp2", "fog_density": 0.01,
                                         "specular": "phong", "shininess": 50.0}},
    # homogeneous water body instead of the emitter
    "swell_medium": {"shading": {"foam": "off", "fog": "off", "specular": "off"},
                     "reference": {"deep_model": "medium"},
                     "water": {"absorption": [0.45, 0.0638, 0.0145], "scattering": [0.3, 0.5, 0.8],
                               "depth": 20.0}},
}


def settings() -> dict:
    return tomllib.loads((ROOT / "tolerances.toml").read_text())["golden"]["reference"]


def case_scene(name: str):
    from realtime.scene import scene_from_dict

    s = settings()
    d = {k: dict(v) for k, v in BASE.items()}
    for sec, vals in CASES[name].items():
        d.setdefault(sec, {}).update(vals)
    d.setdefault("camera", {})["resolution"] = list(s["size"])
    d.setdefault("reference", {}).update({"mode": "physical", "spp": int(s["spp"])})
    d["name"] = name
    return scene_from_dict(d, source=f"regen_reference:{name}")


def case_frame(name: str):
    from ocean_ref.twin.flat import swell_frame
    from realtime.envmap import smooth_env

    return swell_frame(case_scene(name), t=0.5, environment=smooth_env((128, 64)))


def main(argv: list[str] | None = None) -> int:
    from ocean_ref.twin import render_reference
    from realtime.exr import write_exr

    names = (argv if argv else None) or list(CASES)
    for name in names:
        if name not in CASES:
            print(f"unknown case {name!r}; cases: {', '.join(CASES)}", file=sys.stderr)
            return 2
        fr = case_frame(name)
        ref = render_reference(fr, "physical", seed=REF_SEED, progress=True)
        meta = {**ref.metadata, "dof": ref.dof, "case": name, "scene": fr.scene.to_dict(),
                "written_by": "python -m tests.regen_reference"}
        path = OUT / f"{name}.exr"
        write_exr(path, {k: ref.layers[k] for k in ("RGB", "variance", "mask")}, meta)
        print(f"{path.relative_to(ROOT)}: {ref.variant} spp={ref.spp} passes={ref.passes} "
              f"render {ref.timings['render_s']:.2f}s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
