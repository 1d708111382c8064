"""``ocean-ref compare SCENE``: measure the experiments, judge them against tolerances, write the results.

:func:`run_compare` is the scene mode of the CLI command (``ocean_ref/cli/compare.py``). After its
inputs are checked (before minutes of rendering) it runs three stages:

1. **measure** (:mod:`.measure`): one Frame, the scene as configured on both sides, then each chosen
   experiment (:mod:`.registry`: ``control`` always, first) and the metrics of its comparisons,
   overall and per band of distance and incidence angle, with the reference noise beside them;
2. **judge** (:mod:`.judge`): each headline against ``tolerances.toml``, the control's verdict deciding
   whether the comparison can be trusted;
3. **write** (:mod:`.write`): ``realtime.exr``, ``reference.exr``, ``error.exr``, one
   ``experiment_<name>.exr`` each, ``metrics.json`` (deterministic: the same inputs give the same
   bytes), ``timings.json``, and the report (``report.html`` / ``report.md`` and their PNGs).
"""

from __future__ import annotations

import json as _json
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from realtime.exr import atomic_write_bytes
from realtime.scene import Scene, apply_overrides, load_scene

from ..args import parse_size
from ..errors import UsageError
from .base import Renders, Timings
from .judge import judge
from .measure import measure
from .registry import EXPERIMENTS, parse_experiments
from .write import metrics_record, write_outputs

_clock = time.perf_counter  # run_compare's ``time`` parameter shadows the module
# Samples per pixel of the physical reference when --spp is not given: chosen with
# `ocean-ref bench compare` so the whole compare of the default scene at 640x360 stays under two
# minutes on 2 cores (see the benchmark's noise table for what that buys).
COMPARE_DEFAULT_SPP = 64


def default_spp(spp: int | None) -> int:
    """``spp`` or :data:`COMPARE_DEFAULT_SPP` (``reference.spp`` of a scene is ``ocean-ref render``'s)."""
    return COMPARE_DEFAULT_SPP if spp is None else int(spp)


@dataclass
class CompareResult:
    """What a compare produced: the metrics (as in ``metrics.json``), tolerance violations, files."""

    scene: str
    out_dir: Path
    metrics: dict
    violations: list[str] = field(default_factory=list)  # "experiment: metric = ... outside ..."
    files: dict[str, Path] = field(default_factory=dict)
    timings: Timings = field(default_factory=Timings)
    trustworthy: bool = True

    @property
    def ok(self) -> bool:
        """Every judged metric within its tolerance (the CLI's exit 0)."""
        return not self.violations

    def to_json(self) -> str:
        return _json.dumps(self.metrics, indent=2, sort_keys=True, default=_jsonable)

    def table(self) -> str:
        """A readable summary for stdout: one line per experiment."""
        lines = [f"{'experiment':<10} {'MAE':>10} {'CIEDE2000':>10} {'HDR-FLIP':>9} {'noise':>9}  verdict"]
        for name, e in self.metrics["experiments"].items():
            h = e["comparisons"][0]
            m = h["metrics"]
            noise = "-" if h["noise_sigma"] is None else f"{h['noise_sigma']:.2e}"
            lines.append(f"{name:<10} {m['mae']:>10.3e} {m['ciede2000_mean']:>10.3f} {m['hdr_flip']:>9.4f} "
                         f"{noise:>9}  {e['verdict']}")
        lines.append(f"output: {self.out_dir}")
        return "\n".join(lines)


def _jsonable(x):
    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, Path):
        return str(x)
    raise TypeError(type(x))


def run_compare(scene, out_dir=None, spp: int | None = None, size=None, time: float | None = None,
                experiments="all", overrides: list[str] | None = None, json: bool = False,
                progress: bool = True, *, variant: str = "auto", tolerances=None,
                extra_tolerances: dict | None = None, write_report: bool = True) -> CompareResult:
    """Run ``ocean-ref compare`` on a scene and write everything into ``out_dir``.

    Parameters
    ----------
    scene : str, Path or realtime.scene.Scene
        A scene file or a loaded scene.
    out_dir : str or Path, optional
        Output folder (default ``reports/<scene>/``).
    spp : int, optional
        Samples per pixel of the physical reference (default :data:`COMPARE_DEFAULT_SPP`).
    size : "WxH" or (W, H), optional
        Image size (default the scene's camera resolution).
    time : float, optional
        Simulation time (default the scene's ``time.t``).
    experiments : "all", comma-separated names or a list
        Which experiments to run; ``control`` always runs, first.
    overrides : list of str
        ``section.key=value`` scene overrides (``--set``).
    json : bool
        The CLI's ``--json``. ``run_compare`` itself prints nothing on stdout (only progress on
        stderr); the caller prints :meth:`CompareResult.to_json` or :meth:`CompareResult.table`.
    progress : bool
        Progress lines on stderr.
    variant : str
        Mitsuba variant request.
    tolerances : ocean_ref.tolerances.Tolerances, optional
        Default: ``tolerances.toml`` of the repository.
    extra_tolerances : dict, optional
        ``{metric: bound}`` overriding every experiment's bounds (the CLI's ``--tolerance``).
    write_report : bool
        Write ``report.html``/``report.md`` and the PNGs (the EXRs and JSON are always written).

    Returns
    -------
    CompareResult

    Raises
    ------
    realtime.errors.SceneError, UsageError
        Bad scene, override, size, spp or experiment name (exit 2).
    realtime.errors.ImageIOError
        The output folder cannot be written (exit 4).
    """
    from ..tolerances import load_tolerances

    sc = _scene(scene, overrides)
    names = parse_experiments(experiments)
    wh = parse_size(size) or tuple(sc.camera.resolution)
    spp = default_spp(spp)
    if not 2 <= spp <= 1 << 20:
        # the reference's noise is estimated between passes: one sample gives no variance to judge by
        raise UsageError(f"--spp {spp}: must lie in [2, {1 << 20}] (the reference noise is estimated "
                         "between passes, so it needs at least 2 samples per pixel)")
    t = float(sc.time.t if time is None else time)
    if not (np.isfinite(t) and t >= 0):
        raise UsageError(f"--time {t!r}: must be a finite number >= 0")
    scene_key = Path(sc.source).stem if sc.source else sc.name
    out = Path(out_dir) if out_dir is not None else Path("reports") / scene_key
    _check_writable(out)
    tol = tolerances if tolerances is not None else load_tolerances()

    timings = Timings()
    renders = Renders(sc, wh, t, spp, progress=progress, variant=variant, timings=timings)
    measured = measure(renders, names)
    judgement = judge(measured.results, tol, scene_key, extra_tolerances)
    t0 = _clock()
    # a user's own scene (no bounds of its own in the file): said on stderr and in the report
    unjudged = [n for n in [tol.unjudged_note(scene_key)] if n and any(not EXPERIMENTS[e].gate for e in names)]
    metrics = metrics_record({"scene": scene_key, "size": wh, "spp": spp, "time": t}, sc,
                             [*renders.frame.notes, *unjudged], measured, judgement)
    files = write_outputs(out, metrics, measured, judgement, write_report=write_report)
    timings.report += _clock() - t0
    atomic_write_bytes(out / "timings.json", (_json.dumps(timings.to_dict(), indent=2) + "\n").encode())
    files["timings.json"] = out / "timings.json"
    renders.say(f"done in {timings.to_dict()['total']:.1f} s -> {out}")
    return CompareResult(scene=scene_key, out_dir=out, metrics=metrics,
                         violations=judgement.violation_lines(), files=files, timings=timings,
                         trustworthy=judgement.trustworthy)


def _scene(scene, overrides) -> Scene:
    """The scene of a compare: a file loaded, or a Scene, with the ``--set`` overrides applied."""
    if isinstance(scene, str | Path):
        return load_scene(scene, overrides or [])
    if isinstance(scene, Scene):
        return apply_overrides(scene, overrides or [])
    raise UsageError(f"compare: expected a scene file or Scene, got {type(scene).__name__}")


def _check_writable(out: Path) -> None:
    """Fail early (before minutes of rendering) when the output folder cannot be written."""
    from realtime.errors import ImageIOError

    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / ".ocean-ref-write-test"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as e:
        raise ImageIOError(f"{out}: output folder is not writable ({e.strerror or e})") from None
