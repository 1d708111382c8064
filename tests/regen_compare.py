"""Stored baselines of ``ocean-ref compare``: how they are made and what the regression test checks.

Regenerate (explicitly, never to make a test pass; say why in the commit)::

    .venv/bin/python -m tests.regen_compare              # every scenes/*.toml
    .venv/bin/python -m tests.regen_compare storm calm   # some of them

Each baseline is ``tests/references/compare/<scene>.json``: the headline metrics of every experiment
of a small compare (:data:`SIZE`, :data:`SPP` spp, all experiments) with metadata (scene digest,
size, spp, seed, Mitsuba variant, GL renderer, date, command, versions). ``tests/test_compare_regression.py``
re-runs the same compare and asserts (1) every headline metric within the ``[compare.*]`` bounds of
``tolerances.toml`` (the price of each shortcut may not leave its interval either way; each per-scene
override states its reason) and (2) the metrics equal the stored baseline where the run is reproducible (same
Mitsuba variant and GL renderer), to :data:`BASELINE_RTOL`.

After a regeneration the script prints each experiment's values, so a changed price is seen and
argued for, not silently absorbed. Only when the price changed on purpose (a new default, a new
scene), ``--write-tolerances`` rewrites the per-scene ``[compare.<scene>.<exp>]`` bounds of
``tolerances.toml`` by the file's stated rule: each judged metric gets the two-sided interval
:func:`price_interval` of every price measured for it, namely the regression compare (:data:`SIZE`,
:data:`SPP`, the scene's seed), the same compare at each of :data:`SPREAD_SEEDS` (how far the
path-traced prices move from seed to seed) and a compare at the scene's own defaults (camera
resolution, default spp; that is what ``ocean-ref compare SCENE`` runs, and glints resolve
differently there). The seed runs are stored as ``seed_spread`` and the full-size run as
``calibration`` in the baseline file, each with its reason in the bound. ``--keep-calibration`` reuses
the stored full-size run (it takes minutes) and measures only the seed spread again. Say why in the
commit::

    .venv/bin/python -m tests.regen_compare --write-tolerances [--keep-calibration] [--keep-spread]

``--keep-spread`` reuses the stored seed-spread runs instead of re-running them (after a change that
moves only the regression run's own samples, e.g. new pass seeds: the stored seeds are as valid a
sample of the seed-to-seed spread as new ones).

``--experiments a,b`` (with either form) measures only those experiments (and the control, which
always runs) and merges their prices into the stored baselines, the other experiments' stored prices
kept as they are: for a new experiment, whose change touches no other price::

    .venv/bin/python -m tests.regen_compare --write-tolerances --experiments reflection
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
SPREAD_SEEDS = (1, 2, 3, 4, 5, 6)  # reference.seed of the seed-spread runs (the scenes use 0)
# The interval of a price: [smallest measured / WIDEN, largest measured x WIDEN]. 25 % beyond the
# measured range leaves room for seeds not measured and other machines (the seed-to-seed spread of
# CIEDE2000 is at most 4 %), while a price that halves or doubles falls out of it: see tolerances.toml.
WIDEN = 1.25


def scene_files() -> list[Path]:
    return sorted((ROOT / "scenes").glob("*.toml"))


def cpu_fingerprint() -> str:
    """The CPU's vendor and widest vector extension (what LLVM's host target, and with it Dr.Jit's
    compiled code, follows): the same variant renders differently on an AVX-512 and an AVX2 machine
    (fused multiply-adds and vector widths change the last bits, and a path that parts on them)."""
    try:
        info = Path("/proc/cpuinfo").read_text()
    except OSError:
        import platform

        return platform.machine() or "unknown"
    vendor = next((ln.split(":", 1)[1].strip() for ln in info.splitlines() if ln.startswith("vendor_id")), "")
    flags = set(next((ln.split(":", 1)[1].split() for ln in info.splitlines() if ln.startswith(("flags", "Features"))), []))
    isa = next((f for f in ("avx512f", "avx2", "avx", "sse4_2", "asimd") if f in flags), "baseline")
    return " ".join(x for x in (vendor, isa, "fma" if "fma" in flags else "") if x)


def environment() -> dict:
    """What makes a run reproducible: the Mitsuba variant, the GL renderer string and the CPU
    (:func:`cpu_fingerprint`)."""
    from ocean_ref.variant import choose_variant

    variant, _ = choose_variant("auto")
    try:
        from realtime.capture import shared_renderer
        from realtime.gl.context import renderer_string

        gl = renderer_string(shared_renderer().ctx)
    except Exception:  # noqa: BLE001 - informational only
        gl = "unknown"
    return {"variant": variant, "gl_renderer": gl, "cpu": cpu_fingerprint()}


def run_small(path: Path, out_dir: Path, seed: int | None = None, experiments="all"):
    """The regression compare of one scene file (every experiment, small, no report), at the scene's
    own reference seed or at ``seed``."""
    from ocean_ref.experiments import run_compare

    overrides = [] if seed is None else [f"reference.seed={int(seed)}"]
    return run_compare(path, out_dir=out_dir, spp=SPP, size=SIZE, experiments=experiments, progress=False,
                       write_report=False, overrides=overrides)


def merged(old: dict | None, new: dict, only) -> dict:
    """``new`` headline entries of the experiments ``only`` (all when None) over the ``old`` ones."""
    if only is None or old is None:
        return new
    return {**old, **{k: v for k, v in new.items() if k in only}}


def headline(metrics: dict) -> dict:
    return {name: e["comparisons"][0]["metrics"] for name, e in metrics["experiments"].items()}


def regenerate(names: list[str], only=None) -> None:
    import tempfile

    import numpy as np

    BASELINE_DIR.mkdir(parents=True, exist_ok=True)
    env = environment()
    for path in scene_files():
        if names and path.stem not in names:
            continue
        with tempfile.TemporaryDirectory() as tmp:
            res = run_small(path, Path(tmp), experiments=only or "all")
        old = BASELINE_DIR / f"{path.stem}.json"
        prev = json.loads(old.read_text()) if old.is_file() else {}
        data = {
            "metadata": {"scene": path.stem, "scene_digest": res.metrics["scene_digest"], "size": list(SIZE),
                         "spp": SPP, "seed": res.metrics["seed"], **env,
                         "date": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
                         "command": " ".join(["python -m tests.regen_compare", *sys.argv[1:]]),
                         "numpy": np.__version__},
            "headline": merged(prev.get("headline"), headline(res.metrics), only),
        }
        # the runs behind the tolerance bounds (full-size calibration, seed spread) are refreshed only
        # by --write-tolerances
        data.update({k: prev[k] for k in ("calibration", "seed_spread") if k in prev})
        (BASELINE_DIR / f"{path.stem}.json").write_text(json.dumps(data, indent=2, sort_keys=True) + "\n")
        print(f"[{path.stem}] -> {BASELINE_DIR / (path.stem + '.json')}")
        for exp, m in data["headline"].items():
            print(f"  {exp:<9} " + "  ".join(f"{k} {m[k]:.4g}" for k in JUDGED))
        for v in res.violations:
            print(f"  OUTSIDE TOLERANCE: {v}")


TOLERANCE_FILE = ROOT / "tolerances.toml"
MARK = "# --- per-scene bounds written by `python -m tests.regen_compare --write-tolerances` ---"


def calibrate(f: Path, only=None) -> dict:
    """Run the full-size compare of a baseline's scene (its defaults) and store it as ``calibration``.

    With ``only`` and a stored calibration, the experiments ``only`` are run at the stored calibration's
    size and spp, so that every price of the calibration is measured alike (and its size and spp, written
    into every bound's reason, stay true for the experiments not run again)."""
    import tempfile

    from ocean_ref.experiments import run_compare

    data = json.loads(f.read_text())
    path = ROOT / "scenes" / f"{data['metadata']['scene']}.toml"
    stored = data.get("calibration") if only else None
    like = {"size": tuple(stored["size"]), "spp": int(stored["spp"])} if stored else {}
    with tempfile.TemporaryDirectory() as tmp:
        res = run_compare(path, out_dir=Path(tmp), experiments=only or "all", progress=False,
                          write_report=False, **like)
    data["calibration"] = {"size": list(res.metrics["size"]), "spp": res.metrics["spp"],
                           "headline": merged(data.get("calibration", {}).get("headline"),
                                              headline(res.metrics), only)}
    f.write_text(json.dumps(data, indent=2, sort_keys=True) + "\n")
    print(f"[{path.stem}] calibrated at {res.metrics['size']} / {res.metrics['spp']} spp")
    return data


def seed_spread(f: Path, only=None) -> dict:
    """Run the regression compare of a baseline's scene at every seed of :data:`SPREAD_SEEDS` and store
    the headline metrics as ``seed_spread`` (``{experiment: {metric: [one value per seed]}}``)."""
    import tempfile

    data = json.loads(f.read_text())
    path = ROOT / "scenes" / f"{data['metadata']['scene']}.toml"
    runs = []
    for seed in SPREAD_SEEDS:
        with tempfile.TemporaryDirectory() as tmp:
            runs.append(headline(run_small(path, Path(tmp), seed, only or "all").metrics))
    spread = {exp: {k: [r[exp][k] for r in runs] for k in JUDGED} for exp in runs[0]}
    data["seed_spread"] = {"seeds": list(SPREAD_SEEDS), "size": list(SIZE), "spp": SPP,
                           "headline": merged(data.get("seed_spread", {}).get("headline"), spread, only)}
    f.write_text(json.dumps(data, indent=2, sort_keys=True) + "\n")
    print(f"[{path.stem}] seed spread over seeds {list(SPREAD_SEEDS)}")
    return data


def measured_prices(data: dict, exp: str, metric: str) -> list[float]:
    """Every price a baseline file holds for ``exp`` and ``metric``: the regression run, the seed-spread
    runs and the full-size calibration."""
    return [data["headline"][exp][metric], *data["seed_spread"]["headline"][exp][metric],
            data["calibration"]["headline"][exp][metric]]


def price_interval(prices: list[float]) -> tuple[float, float]:
    """[min / WIDEN, max x WIDEN] of the measured ``prices``, written to 3 significant digits."""
    return float(f"{min(prices) / WIDEN:.3g}"), float(f"{max(prices) * WIDEN:.3g}")


def write_tolerances(recalibrate: bool = True, only=None, *, spread: bool = True) -> None:
    """Rewrite the per-scene compare bounds: the two-sided :func:`price_interval` of each price
    (``spread=False``, ``--keep-spread``: from the stored seed spreads, none measured again)."""
    text = TOLERANCE_FILE.read_text()
    head = text.split(MARK)[0].rstrip() + "\n\n" + MARK + "\n"
    out = []
    for f in sorted(BASELINE_DIR.glob("*.json")):
        if recalibrate:
            calibrate(f, only)
        data = seed_spread(f, only) if spread else json.loads(f.read_text())
        meta, cal = data["metadata"], data["calibration"]
        small = f"{meta['size'][0]}x{meta['size'][1]} {meta['spp']} spp"
        full = f"{cal['size'][0]}x{cal['size'][1]} {cal['spp']} spp"
        n = 1 + len(data["seed_spread"]["seeds"])
        for exp in sorted(data["headline"]):
            if exp == "control":
                continue  # the control is judged by the default bounds themselves
            try:
                for k in JUDGED:
                    measured_prices(data, exp, k)
            except KeyError:  # e.g. --experiments for a baseline whose other prices were never spread
                print(f"[{meta['scene']}] {exp}: no seed spread or calibration stored, no bound written "
                      f"(measure it: --write-tolerances --experiments {exp})")
                continue
            out.append(f"[compare.{meta['scene']}.{exp}]")
            said = []
            for k, name in zip(JUDGED, ("MAE", "CIEDE2000"), strict=True):
                p = measured_prices(data, exp, k)
                said.append(f"{name} {min(p[:-1]):.3g}..{max(p[:-1]):.3g} ({small}, {n} seeds) and "
                            f"{p[-1]:.3g} ({full})")
            out.append(f'reason = "price of the {exp} shortcut on this view: {"; ".join(said)}; interval '
                       f'[smallest / {WIDEN:g}, largest x {WIDEN:g}]"')
            for k in JUDGED:
                lo, hi = price_interval(measured_prices(data, exp, k))
                out.append(f"{k} = [{lo:.3g}, {hi:.3g}]")
    TOLERANCE_FILE.write_text(head + "\n".join(out) + "\n")
    print(f"wrote {len(out) // (2 + len(JUDGED))} per-scene intervals into {TOLERANCE_FILE}")


if __name__ == "__main__":
    args = sys.argv[1:]
    if "--help" in args or "-h" in args:
        print(__doc__)
        sys.exit(0)
    only = None
    if "--experiments" in args:
        i = args.index("--experiments")
        only = [e for e in args[i + 1].split(",") if e]
        del args[i:i + 2]
    if "--write-tolerances" in args:
        args.remove("--write-tolerances")
        keep = "--keep-calibration" in args
        if keep:
            args.remove("--keep-calibration")
        keep_spread = "--keep-spread" in args
        if keep_spread:
            args.remove("--keep-spread")
        if args or only:
            regenerate(args, only)
        write_tolerances(recalibrate=not keep, only=only, spread=not keep_spread)
    else:
        regenerate(args, only)
