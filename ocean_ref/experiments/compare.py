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
from realtime.limits import default_budget
from realtime.scene import Scene, apply_overrides, load_scene

from ..args import check_option, parse_size
from ..errors import UsageError
from ..metrics.intervals import CONVERGE_BUDGET_S, CONVERGE_REL
from ..report.folder import check_report_folder, write_report_folder
from .base import Renders, Timings
from .judge import judge
from .measure import measure
from .registry import EXPERIMENTS, parse_experiments
from .write import metrics_record, write_outputs

_clock = time.perf_counter  # run_compare's ``time`` parameter shadows the module
# Samples per pixel of the physical reference's first 16 passes when --spp is not given; the
# convergence loop adds passes of the same size where an experiment needs them. 16 (passes of 1 spp):
# at 640x360 on the default scene fog, specular and reflection resolve to 5 % there (2.4, 0.13 and
# 0.32 %) and deep goes on to ~26-32 passes; first passes of 32 spp rendered fog, specular and
# reflection at twice the samples they needed (time to a resolved verdict 137 -> 121 s under load,
# `ocean-ref bench compare`).
COMPARE_DEFAULT_SPP = 16
# The default convergence (declared with the intervals): target and budget
DEFAULT_TARGET, DEFAULT_BUDGET_S = CONVERGE_REL, CONVERGE_BUDGET_S


def default_spp(spp: int | None) -> int:
    """``spp`` or :data:`COMPARE_DEFAULT_SPP` (``reference.spp`` of a scene is ``ocean-ref render``'s)."""
    return COMPARE_DEFAULT_SPP if spp is None else int(spp)


def convergence_plan(spp: int | None, target: float | None, budget_s: float | None):
    """``(spp, target, budget)`` of a compare: without ``--spp`` (or with ``--target``/``--budget``) it
    converges by target (defaults :data:`DEFAULT_TARGET`, :data:`DEFAULT_BUDGET_S`); ``--spp N`` alone
    renders exactly N spp (reproducible, as the regression tests run it)."""
    if spp is not None and target is None and budget_s is None:
        return int(spp), None, None
    t = DEFAULT_TARGET if target is None else float(target)
    b = DEFAULT_BUDGET_S if budget_s is None else float(budget_s)
    if not (np.isfinite(t) and 0.0 < t < 1.0):
        raise UsageError(f"--target {target!r}: must be a relative half-width in (0, 1), e.g. 0.05")
    if not (np.isfinite(b) and b > 0.0):
        raise UsageError(f"--budget {budget_s!r}: must be a number of seconds > 0")
    return default_spp(spp), t, b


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
    convergence: object = None  # measure.Convergence: passes, rates, why the loop stopped

    @property
    def ok(self) -> bool:
        """Every judged metric within its tolerance (the CLI's exit 0)."""
        return not self.violations

    def to_json(self) -> str:
        return _json.dumps(self.metrics, indent=2, sort_keys=True, default=_jsonable)

    def table(self) -> str:
        """A readable summary for stdout: one line per experiment."""
        from ..metrics.intervals import Interval

        def cell(e, k):
            iv = e["intervals"].get(k)
            return "-" if iv is None else Interval.from_dict(iv, spp=e["spp"]).text(".3g")

        cols = (("rmse_unbiased", "error (RMSE, noise-free)"), ("mae", "MAE (incl. noise)"),
                ("ciede2000_mean", "CIEDE2000 (incl. noise)"), ("hdr_flip", "HDR-FLIP (incl. noise)"))
        rows = [[name, *(cell(e, k) for k, _ in cols), str(e["spp"] or "exact"), e["verdict"]]
                for name, e in self.metrics["experiments"].items()]
        head = ["experiment", *(h for _, h in cols), "spp", "verdict"]
        w = [max(len(head[i]), *(len(r[i]) for r in rows)) for i in range(len(head) - 1)]
        lines = ["  ".join(f"{h:<{w[i]}}" if i < len(w) else h for i, h in enumerate(head))]
        lines += ["  ".join(f"{c:<{w[i]}}" if i < len(w) else c for i, c in enumerate(r)) for r in rows]
        lines.append("values ± half-width of the 95 % interval from independent passes; unresolved: half-width "
                     "> 20 % of the value")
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
                extra_tolerances: dict | None = None, write_report: bool = True,
                max_memory: int | None = None, target: float | None = None, budget_s: float | None = None,
                sampler: str = "independent") -> CompareResult:
    """Run ``ocean-ref compare`` on a scene and write everything into ``out_dir``.

    Parameters
    ----------
    scene : str, Path or realtime.scene.Scene
        A scene file or a loaded scene.
    out_dir : str or Path, optional
        Output folder (default ``reports/<scene>/``).
    spp : int, optional
        Samples per pixel of the physical reference's first passes (default
        :data:`COMPARE_DEFAULT_SPP`). Given alone, the compare renders exactly that (no convergence).
    target : float, optional
        Converge: more passes until every path-traced headline error has a 95 % half-width of at
        most this share of its value (default :data:`DEFAULT_TARGET` when ``spp`` is not given).
    budget_s : float, optional
        Seconds the convergence may spend, counted from the start of the compare (default
        :data:`DEFAULT_BUDGET_S` when converging).
    sampler : str
        Mitsuba sampler of the physical passes (``ocean-ref bench compare`` measures the choice).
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
    max_memory : int, optional
        Memory budget in bytes (default :func:`realtime.limits.default_budget`); a run whose estimate
        (:func:`ocean_ref.resources.compare_bytes`) exceeds it is refused before rendering.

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
    start = _clock()
    spp, target, budget_s = convergence_plan(spp, target, budget_s)
    try:
        spp = int(check_option("compare --spp", spp, shown="--spp"))
    except UsageError as e:  # one sample gives no variance to judge by
        raise UsageError(f"{e} (the reference noise is estimated between passes, so it needs at least 2 "
                         "samples per pixel)") from None
    t = float(check_option("--time", float(sc.time.t if time is None else time)))
    scene_key = Path(sc.source).stem if sc.source else sc.name
    out = Path(out_dir) if out_dir is not None else Path("reports") / scene_key
    inputs = _inputs(sc, tolerances)
    check_report_folder(out, inputs)  # before minutes of rendering
    from ..resources import check_compare_memory
    from ..twin.render import pass_plan

    check_compare_memory(wh[0], wh[1], spp, len(pass_plan(spp)), len(names) - 1,
                         default_budget() if max_memory is None else max_memory)
    tol = tolerances if tolerances is not None else load_tolerances()

    from ..variant import choose_variant

    variant, variant_message = choose_variant(variant)  # in a child process: an abort cannot reach here
    variant_notes = [f"Mitsuba variant {variant_message}"] if variant == "scalar_rgb" else []
    timings = Timings()
    renders = Renders(sc, wh, t, spp, progress=progress, variant=variant, timings=timings, sampler=sampler)
    renders.say(f"variant {variant_message}")
    names, skipped = _water_or_gates(renders, names)
    measured = measure(renders, names, target=target, budget_s=budget_s, start=start)
    judgement = judge(measured.results, tol, scene_key, extra_tolerances)
    t0 = _clock()
    # a user's own scene (no bounds of its own in the file): said on stderr and in the report
    unjudged = [n for n in [tol.unjudged_note(scene_key)] if n and any(not EXPERIMENTS[e].gate for e in names)]
    metrics = metrics_record({"scene": scene_key, "size": wh, "spp": spp, "time": t,
                              "convergence": measured.convergence.to_dict(renders.pass_counts)}, sc,
                             [*renders.frame.notes, *variant_notes, *skipped, *unjudged], measured, judgement)
    if skipped:
        metrics["no_water_in_view"] = True
    metrics["variant"] = variant  # its numbers differ from another variant's: recorded with them

    def fill(tmp: Path) -> None:  # the write stage, into the report's temporary sibling
        written = write_outputs(tmp, metrics, measured, judgement, write_report=write_report)
        timings.report += _clock() - t0
        timings.converged, timings.wall = measured.convergence.seconds, _clock() - start
        atomic_write_bytes(tmp / "timings.json", (_json.dumps(timings.to_dict(), indent=2) + "\n").encode())
        files.update({k: out / Path(v).relative_to(tmp) for k, v in written.items()},
                     **{"timings.json": out / "timings.json"})

    files: dict[str, Path] = {}
    write_report_folder(out, fill, inputs)
    renders.say(f"done in {timings.to_dict()['total']:.1f} s -> {out}")
    return CompareResult(scene=scene_key, out_dir=out, metrics=metrics,
                         violations=judgement.violation_lines(), files=files, timings=timings,
                         trustworthy=judgement.trustworthy, convergence=measured.convergence)


def _scene(scene, overrides) -> Scene:
    """The scene of a compare: a file loaded, or a Scene, with the ``--set`` overrides applied."""
    if isinstance(scene, str | Path):
        return load_scene(scene, overrides or [])
    if isinstance(scene, Scene):
        return apply_overrides(scene, overrides or [])
    raise UsageError(f"compare: expected a scene file or Scene, got {type(scene).__name__}")


NO_WATER = "no water in view"


def _water_or_gates(renders: Renders, names: list[str]) -> tuple[list[str], list[str]]:
    """Without a water pixel in the view only the gates (the control) can run: every other experiment
    prices a term of the water's shading. Returns the names to run and the note saying what was not."""
    from .registry import EXPERIMENTS

    if renders.frame.visible and bool((renders.realtime().layers["mask"] > 0.5).any()):
        return names, []
    gates = [n for n in names if EXPERIMENTS[n].gate]
    rest = [n for n in names if n not in gates]
    return gates, ([f"{NO_WATER}: {', '.join(rest)} not run (each prices a term of the water's shading)"]
                   if rest else [f"{NO_WATER}"])


def _inputs(sc: Scene, tolerances) -> list[Path]:
    """The files a compare reads (the report folder must not hold them: replacing it would delete them)."""
    files = [Path(sc.source)] if sc.source else []
    files.append(sc.env_path)
    src = getattr(tolerances, "path", None)
    if src:
        files.append(Path(src))
    return files
