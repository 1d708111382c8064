"""Stored baselines of ``ocean-ref compare``: how they are made and what the regression test checks.

Regenerate (explicitly, never to make a test pass; say why in the commit)::

    .venv/bin/python -m tests.regen_compare              # every scenes/*.toml
    .venv/bin/python -m tests.regen_compare storm calm   # some of them

Each baseline is ``tests/references/compare/<scene>.json``: the headline metrics of every experiment
of a small compare (:data:`SIZE`, :data:`SPP` spp, all experiments) with metadata (scene digest,
size, spp, seed, Mitsuba variant, GL renderer, date, command, versions). ``tests/test_compare_regression.py``
re-runs the same compare and asserts (1) every headline metric within the ``[compare.*]`` bounds of
``tolerances.toml`` (the price of each shortcut may not grow past its bound; each per-scene override
states its reason) and (2) the metrics equal the stored baseline where the run is reproducible (same
Mitsuba variant and GL renderer), to :data:`BASELINE_RTOL`.

After a regeneration the script prints each experiment's values and the bound they would need, so a
changed price is seen and argued for, not silently absorbed. Only when the price changed on purpose
(a new default, a new scene), ``--write-tolerances`` rewrites the per-scene ``[compare.<scene>.<exp>]``
bounds of ``tolerances.toml`` by the file's stated rule: 2x the larger of the price measured at the
regression size and the price measured by a compare at the scene's own defaults (camera resolution,
default spp; that is what ``ocean-ref compare SCENE`` runs, and glints resolve differently there),
never below ``[compare.default]``, each with its reason. The second run is stored as ``calibration``
in the baseline file. Say why in the commit::

    .venv/bin/python -m tests.regen_compare --write-tolerances
"""

from __future__ import annotations

import datetime
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BASELINE_DIR = ROOT / "tests" / "references" / "compare"
SIZE = (160, 90)
SPP = 8
BASELINE_RTOL = 1e-4  # the same machine kind re-renders bit-identically; this absorbs JSON rounding
JUDGED = ("mae", "ciede2000_mean")


def scene_files() -> list[Path]:
    return sorted((ROOT / "scenes").glob("*.toml"))


def environment() -> dict:
    """What makes a run reproducible: the Mitsuba variant and the GL renderer string."""
    from ocean_ref.variant import choose_variant

    variant, _ = choose_variant("auto")
    try:
        from realtime.capture import shared_renderer
        from realtime.gl.context import renderer_string

        gl = renderer_string(shared_renderer().ctx)
    except Exception:  # noqa: BLE001 - informational only
        gl = "unknown"
    return {"variant": variant, "gl_renderer": gl}


def run_small(path: Path, out_dir: Path):
    """The regression compare of one scene file (every experiment, small, no report)."""
    from ocean_ref.experiments import run_compare

    return run_compare(path, out_dir=out_dir, spp=SPP, size=SIZE, experiments="all", progress=False,
                       write_report=False)


def headline(metrics: dict) -> dict:
    return {name: e["comparisons"][0]["metrics"] for name, e in metrics["experiments"].items()}


def regenerate(names: list[str]) -> None:
    import tempfile

    import numpy as np

    BASELINE_DIR.mkdir(parents=True, exist_ok=True)
    env = environment()
    for path in scene_files():
        if names and path.stem not in names:
            continue
        with tempfile.TemporaryDirectory() as tmp:
            res = run_small(path, Path(tmp))
        data = {
            "metadata": {"scene": path.stem, "scene_digest": res.metrics["scene_digest"], "size": list(SIZE),
                         "spp": SPP, "seed": res.metrics["seed"], **env,
                         "date": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
                         "command": "python -m tests.regen_compare " + " ".join(names),
                         "numpy": np.__version__},
            "headline": headline(res.metrics),
        }
        # the full-size calibration behind the tolerance bounds is refreshed only by --write-tolerances
        old = BASELINE_DIR / f"{path.stem}.json"
        if old.is_file() and "calibration" in (prev := json.loads(old.read_text())):
            data["calibration"] = prev["calibration"]
        (BASELINE_DIR / f"{path.stem}.json").write_text(json.dumps(data, indent=2, sort_keys=True) + "\n")
        print(f"[{path.stem}] -> {BASELINE_DIR / (path.stem + '.json')}")
        for exp, m in data["headline"].items():
            print(f"  {exp:<9} " + "  ".join(f"{k} {m[k]:.4g}" for k in JUDGED))
        for v in res.violations:
            print(f"  OUTSIDE TOLERANCE: {v}")


TOLERANCE_FILE = ROOT / "tolerances.toml"
MARK = "# --- per-scene bounds written by `python -m tests.regen_compare --write-tolerances` ---"


def calibrate(f: Path) -> dict:
    """Run the full-size compare of a baseline's scene (its defaults) and store it as ``calibration``."""
    import tempfile

    from ocean_ref.experiments import run_compare

    data = json.loads(f.read_text())
    path = ROOT / "scenes" / f"{data['metadata']['scene']}.toml"
    with tempfile.TemporaryDirectory() as tmp:
        res = run_compare(path, out_dir=Path(tmp), experiments="all", progress=False, write_report=False)
    data["calibration"] = {"size": list(res.metrics["size"]), "spp": res.metrics["spp"],
                           "headline": headline(res.metrics)}
    f.write_text(json.dumps(data, indent=2, sort_keys=True) + "\n")
    print(f"[{path.stem}] calibrated at {res.metrics['size']} / {res.metrics['spp']} spp")
    return data


def write_tolerances() -> None:
    """Rewrite the per-scene compare bounds (2x the larger price of the two runs, floor = default)."""
    import tomllib

    text = TOLERANCE_FILE.read_text()
    default = tomllib.loads(text)["compare"]["default"]
    head = text.split(MARK)[0].rstrip() + "\n\n" + MARK + "\n"
    out = []
    for f in sorted(BASELINE_DIR.glob("*.json")):
        data = calibrate(f)
        meta, cal = data["metadata"], data["calibration"]
        for exp, m in sorted(data["headline"].items()):
            if exp == "control":
                continue  # the control is judged by the default bounds themselves
            c = cal["headline"][exp]
            w, h = meta["size"]
            W, H = cal["size"]
            out.append(f"[compare.{meta['scene']}.{exp}]")
            small, full = f"{w}x{h} {meta['spp']} spp", f"{W}x{H} {cal['spp']} spp"
            out.append(f'reason = "price of the {exp} shortcut on this view: MAE {m["mae"]:.3g} / '
                       f'{c["mae"]:.3g}, CIEDE2000 {m["ciede2000_mean"]:.3g} / {c["ciede2000_mean"]:.3g} '
                       f'({small} / {full}); bound 2x the larger"')
            for k in JUDGED:
                out.append(f"{k} = {max(2 * m[k], 2 * c[k], default[k]):.3g}")
    TOLERANCE_FILE.write_text(head + "\n".join(out) + "\n")
    print(f"wrote {len(out) // (2 + len(JUDGED))} per-scene bounds into {TOLERANCE_FILE}")


if __name__ == "__main__":
    args = sys.argv[1:]
    if "--write-tolerances" in args:
        args.remove("--write-tolerances")
        if args:
            regenerate(args)
        write_tolerances()
    else:
        regenerate(args)
