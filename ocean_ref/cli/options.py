"""Options several subcommands share, declared once so their spelling and help stay the same."""

from __future__ import annotations

from typing import Annotated

import typer

SetOption = Annotated[list[str] | None, typer.Option(
    "--set", help="override a scene key, section.key=value (repeatable; validated like the file)")]
SizeOption = Annotated[str | None, typer.Option(
    "--size", help="image size WIDTHxHEIGHT (default: the scene's camera.resolution)")]
TimeOption = Annotated[float | None, typer.Option(
    "--time", "-t", help="simulation time (s); default the scene's time.t")]
StrictOption = Annotated[bool, typer.Option(
    "--strict", help="a hand-set sun.direction more than 1 deg off the sky's sun is an error (exit 2), "
    "not a warning")]


def check_sun(scene, strict: bool) -> None:
    """``--strict``: a hand-set sun direction off its sky's sun (:mod:`realtime.sun`) is a usage error."""
    if not strict:
        return
    from realtime.ocean import load_environment
    from realtime.sun import scene_sun

    from ..errors import UsageError

    choice = scene_sun(scene, load_environment(scene))
    if choice.mismatch:
        raise UsageError(f"{scene.source or scene.name}: {choice.mismatch} (--strict)")


def print_notes(command: str, notes) -> None:
    """The Frame's notes (sky clipping, the sun check, capped amplitudes) on stderr, one line each."""
    import sys

    for n in notes:
        print(f"ocean-ref {command}: note: {n}", file=sys.stderr)


def strategy_override(strategy: str | None) -> list[str]:
    """The ``--strategy`` option as a scene override (none when not given), validated by name."""
    if strategy is None:
        return []
    from realtime.scene import STRATEGIES

    from ..errors import UsageError

    if strategy not in STRATEGIES:
        raise UsageError(f"--strategy {strategy!r} is unknown; allowed: {' | '.join(STRATEGIES)}")
    return [f'waves.strategy="{strategy}"']
