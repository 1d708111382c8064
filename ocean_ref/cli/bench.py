"""``ocean-ref bench NAME``: run one of the benchmarks in :mod:`ocean_ref.bench` (or ``all``)."""

from __future__ import annotations

import importlib
import json
import pkgutil
import sys
from typing import Annotated

import typer

from . import app, guarded


def available() -> list[str]:
    """The benchmark modules of :mod:`ocean_ref.bench` (a new module is a new benchmark; listing
    them imports none)."""
    import ocean_ref.bench as b

    return sorted(m.name for m in pkgutil.iter_modules(b.__path__) if not m.name.startswith("_"))


@app.command("bench")
@guarded
def bench_cmd(
    name: Annotated[str, typer.Argument(help="benchmark: " + " | ".join([*available(), "all"]))],
    quick: Annotated[bool, typer.Option("--quick", help="fewer repetitions and sizes")] = False,
    as_json: Annotated[bool, typer.Option("--json", help="print the results as JSON on stdout")] = False,
) -> None:
    """Measure speed (ratios against a baseline measured in the same run); tables on stdout."""
    names = available()
    todo = names if name == "all" else [name]
    for n in todo:
        if n not in names:
            print(f"ocean-ref: error: unknown benchmark {n!r}; available: {', '.join(names) or 'none'}, all",
                  file=sys.stderr)
            raise typer.Exit(2)
    results = {}
    for n in todo:
        print(f"== bench {n} ==", file=sys.stderr)
        results[n] = importlib.import_module(f"ocean_ref.bench.{n}").main(quick=quick)
    if as_json:
        print(json.dumps(results, indent=2, default=float))
