"""Benchmark of the command line's start-up: ``ocean-ref --help``, every ``<cmd> --help``, ``scene``.

Each command runs as a child process, as a user runs it (the ``ocean-ref`` script of this
interpreter's environment), its output discarded; the baseline is the bare interpreter, ``python -c
pass``, run in the same rounds (interleaved, so a load change on a shared machine hits both). Figures
are medians over the rounds, in wall time and in the child's CPU time (user + system, which other
processes' load changes much less); each row gives its ratio to the baseline, and whether it meets
the start-up target (:data:`TARGET_S`) judged on its fastest round (the one least slowed by other
processes on a shared machine; the median is printed next to it).

A second child per command, run under ``python -X importtime``, records which of the heavy libraries
(:data:`HEAVY_MODULES`) the command loaded (none should be: they are imported where a command needs
them) and the top-level imports that cost the most (cumulative microseconds of ``-X importtime``).
:func:`probe` is that child; ``tests/test_startup.py`` uses it too.

Run: ``ocean-ref bench startup`` (``--quick``: fewer rounds).
"""

from __future__ import annotations

import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
SCENE = ROOT / "scenes" / "gerstner_perlin.toml"
TARGET_S = 0.5  # issue 9: --help, <cmd> --help and scene SCENE under half a second
# Libraries that cost a large part of that budget to import (colour-science alone ~1 s with its
# plotting, matplotlib and scipy.interpolate) and that no start-up path needs; top-level names.
HEAVY_MODULES = ("colour", "matplotlib", "mitsuba", "drjit", "moderngl", "glfw", "OpenEXR", "scipy",
                 "flip_evaluator")
BASELINE = "python -c pass"

# The probe child: run the CLI with the given arguments, then write its exit code and sys.modules.
_PROBE = r"""
import json, sys
out, sys.argv = sys.argv[1], ["ocean-ref", *sys.argv[2:]]
code = 0
try:
    from ocean_ref.cli import main
    main()
except SystemExit as e:
    code = e.code if isinstance(e.code, int) else (0 if e.code is None else 1)
finally:
    with open(out, "w") as f:
        json.dump({"code": code, "modules": sorted(sys.modules)}, f)
"""


def cli_argv() -> list[str]:
    """How a user starts ``ocean-ref`` with this interpreter: its environment's console script, or
    the same entry point through ``python -c`` when the script is not installed next to it."""
    script = Path(sys.executable).with_name("ocean-ref")
    if script.is_file() and os.access(script, os.X_OK):
        return [str(script)]
    return [sys.executable, "-c", "from ocean_ref.cli import main; main()"]


def commands() -> dict[str, list[str]]:
    """Label -> argument list of every start-up command: ``--help``, each subcommand's ``--help``
    (the registered subcommands, so a new one is measured too) and ``scene SCENE``."""
    from ..cli import app

    out = {"ocean-ref --help": ["--help"]}
    for c in app.registered_commands:
        name = c.name or c.callback.__name__.replace("_", "-")
        out[f"ocean-ref {name} --help"] = [name, "--help"]
    out[f"ocean-ref scene scenes/{SCENE.name}"] = ["scene", str(SCENE)]
    return out


def probe(args: list[str], *, importtime: bool = False) -> dict:
    """Run ``ocean-ref ARGS`` in a child process; return its exit code, the names in its
    ``sys.modules`` when it ended, and (``importtime=True``) ``-X importtime``'s top-level imports
    as ``{module: cumulative microseconds}``."""
    with tempfile.TemporaryDirectory(prefix="ocean-ref-startup-") as tmp:
        out = Path(tmp) / "modules.json"
        flags = ["-X", "importtime"] if importtime else []
        p = subprocess.run([sys.executable, *flags, "-c", _PROBE, str(out), *args], cwd=ROOT,
                           stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, timeout=120)
        if not out.exists():
            raise RuntimeError(f"ocean-ref {' '.join(args)}: the probe child wrote nothing (exit "
                               f"{p.returncode}): " + " ".join(p.stderr.split()[-30:]))
        rec = json.loads(out.read_text())
    rec["top_imports_us"] = _top_level_imports(p.stderr) if importtime else {}
    return rec


def heavy_loaded(modules) -> list[str]:
    """The :data:`HEAVY_MODULES` among ``modules`` (any submodule counts for its package)."""
    tops = {m.split(".")[0] for m in modules}
    return [h for h in HEAVY_MODULES if h in tops]


def _top_level_imports(stderr: str) -> dict[str, int]:
    """``-X importtime`` lines ``import time: self | cumulative | name``: the imports made directly by
    the program (no indent before the name) -> cumulative microseconds."""
    out: dict[str, int] = {}
    for line in stderr.splitlines():
        if not line.startswith("import time:"):
            continue
        parts = line[len("import time:"):].split("|")
        if len(parts) != 3 or not parts[1].strip().isdigit():
            continue  # the header line
        name = parts[2]
        if name.strip() and not name[1:].startswith(" "):  # one space after '|', no nesting indent
            out[name.strip()] = out.get(name.strip(), 0) + int(parts[1])
    return out


def _run(argv: list[str]) -> tuple[float, float]:
    """Wall and CPU seconds (user + system of the child) of one run of ``argv``."""
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run(argv, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, timeout=120,
                   check=False)
    wall = time.perf_counter() - t0
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)


def main(quick: bool = False) -> dict:
    """Run the benchmark, print a table; return ``{label: {ms, best_ms, cpu_ms, ratio, cpu_ratio,
    meets_target, exit_code, heavy, top_imports_ms, rounds_ms}, "loadavg_1min": {...}}``."""
    rounds = 3 if quick else 7
    cmds = commands()
    argvs = {BASELINE: [sys.executable, "-c", "pass"]}
    argvs.update({label: cli_argv() + args for label, args in cmds.items()})
    load_before = os.getloadavg()[0]
    for argv in argvs.values():  # warm-up: file cache and byte-compiled modules
        _run(argv)
    runs: dict[str, list[tuple[float, float]]] = {label: [] for label in argvs}
    for _ in range(rounds):
        for label, argv in argvs.items():
            runs[label].append(_run(argv))
    base = statistics.median(w for w, _ in runs[BASELINE])
    base_cpu = statistics.median(c for _, c in runs[BASELINE])
    results: dict = {}
    for label, vals in runs.items():
        wall = statistics.median(w for w, _ in vals)
        cpu = statistics.median(c for _, c in vals)
        best = min(w for w, _ in vals)
        row = {"ms": 1e3 * wall, "best_ms": 1e3 * best, "cpu_ms": 1e3 * cpu, "ratio": wall / base,
               "cpu_ratio": cpu / base_cpu if base_cpu > 0 else float("nan"),
               "meets_target": best < TARGET_S, "rounds_ms": [1e3 * w for w, _ in vals]}
        if label != BASELINE:
            rec = probe(cmds[label], importtime=True)
            top = sorted(rec["top_imports_us"].items(), key=lambda kv: -kv[1])[:3]
            row.update(exit_code=rec["code"], heavy=heavy_loaded(rec["modules"]),
                       top_imports_ms={m: us / 1e3 for m, us in top})
        results[label] = row
    load = (load_before, os.getloadavg()[0])
    results["loadavg_1min"] = {"before": load[0], "after": load[1], "cpus": os.cpu_count()}
    print(f"startup: child processes, median of {rounds} interleaved rounds; baseline `{BASELINE}` = "
          f"{1e3 * base:.0f} ms wall, {1e3 * base_cpu:.0f} ms CPU; target < {TARGET_S:g} s; load average "
          f"{load[0]:.1f} -> {load[1]:.1f} on {os.cpu_count()} CPUs")
    w = max(len(k) for k in runs)
    print(f"  {'command':<{w}} {'ms':>6} {'x base':>7} {'cpu ms':>7} {'x cpu':>6} {'best':>6}  "
          f"{'target':<6}  heavy loaded  | largest top-level imports (ms)")
    for label, r in results.items():
        if label == "loadavg_1min":
            continue
        heavy = ", ".join(r.get("heavy", [])) or ("-" if label == BASELINE else "none")
        top = ", ".join(f"{m} {ms:.0f}" for m, ms in r.get("top_imports_ms", {}).items())
        print(f"  {label:<{w}} {r['ms']:6.0f} {r['ratio']:7.1f} {r['cpu_ms']:7.0f} {r['cpu_ratio']:6.1f} "
              f"{r['best_ms']:6.0f}  {'ok' if r['meets_target'] else 'SLOW':<6}  {heavy:<12}  | {top}")
    return results


if __name__ == "__main__":
    main(quick="--quick" in sys.argv)
