"""The ``ocean-ref`` command line: subcommands, exit codes, errors as one line on stderr.

Exit codes (documented in the README and in ``--help``):

* 0 - success; for ``compare``: every metric within its tolerance
* 1 - ``compare``: a metric outside its tolerance
* 2 - usage error: bad option, unknown experiment, malformed scene file or ``--set``
* 3 - incompatible images (size or channels differ)
* 4 - I/O, render, memory or internal error (see :mod:`.boundary`, which maps every failure)
"""

from __future__ import annotations

from typing import Annotated

import typer

from .boundary import (  # noqa: F401 - the commands import these from here
    EXIT_CODES_HELP,
    EXIT_INCOMPATIBLE,
    EXIT_INTERNAL,
    EXIT_OK,
    EXIT_RENDER,
    EXIT_SIGINT,
    EXIT_SIGTERM,
    EXIT_TOLERANCE,
    EXIT_USAGE,
    exit_code_for,
    fail,
    guarded,
    install_signal_handlers,
    interrupted_exit_code,
    set_debug,
)

app = typer.Typer(
    name="ocean-ref",
    help="OceanApp real-time ocean (ModernGL) vs its Mitsuba 3 physically based twin. " + EXIT_CODES_HELP,
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)


@app.callback()
def _root(debug: Annotated[bool, typer.Option(
        "--debug", help="an internal error also prints its traceback (env OCEAN_REF_DEBUG=1 too)")] = False,
) -> None:
    set_debug(debug)


def _register() -> None:
    # Each subcommand lives in its own module and registers itself on ``app``.
    import importlib

    for mod in ("scene_cmd", "capture", "view", "render", "compare", "bench", "export", "waves", "query"):
        try:
            importlib.import_module(f"{__name__}.{mod}")
        except ModuleNotFoundError as e:
            if e.name != f"{__name__}.{mod}":
                raise


_register()


def main() -> None:
    install_signal_handlers()
    try:
        app()
    except KeyboardInterrupt:  # an interrupt outside every boundary (click let it through)
        raise SystemExit(interrupted_exit_code() or EXIT_SIGINT) from None
    except SystemExit as e:
        code = e.code
        # click reports usage errors with 2 already; keep it. An interrupt that click caught itself
        # before a command's boundary ("Aborted!": exit 1, or 130 since click 8.2 whatever the signal)
        # is still the interrupt that came: 130 / 143 by the first signal received.
        if code in (1, EXIT_SIGINT, EXIT_SIGTERM) and interrupted_exit_code() is not None:
            code = interrupted_exit_code()
        raise SystemExit(code) from None
