"""The ``ocean-ref`` command line: subcommands, exit codes, errors as one line on stderr.

Exit codes (documented in the README and in ``--help``):

* 0 - success; for ``compare``: every metric within its tolerance
* 1 - ``compare``: a metric outside its tolerance
* 2 - usage error: bad option, unknown experiment, malformed scene file or ``--set``
* 3 - incompatible images (size or channels differ)
* 4 - render or I/O error (missing/corrupt file, unwritable output, no GL context, no Mitsuba variant)
"""

from __future__ import annotations

import functools
import sys

import typer

from realtime.errors import EnvMapError, GLContextError, ImageIOError, OceanError, SceneError, ShaderError

from ..errors import IncompatibleImagesError, RenderError, UsageError, VariantError

EXIT_OK, EXIT_TOLERANCE, EXIT_USAGE, EXIT_INCOMPATIBLE, EXIT_RENDER = 0, 1, 2, 3, 4

EXIT_CODES_HELP = ("Exit codes: 0 success (compare: within tolerance), 1 outside tolerance, 2 usage error "
                   "or bad scene, 3 incompatible images, 4 render or I/O error.")

app = typer.Typer(
    name="ocean-ref",
    help="OceanApp real-time ocean (ModernGL) vs its Mitsuba 3 physically based twin. " + EXIT_CODES_HELP,
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)


def exit_code_for(err: BaseException) -> int:
    if isinstance(err, (SceneError, UsageError)):
        return EXIT_USAGE
    if isinstance(err, IncompatibleImagesError):
        return EXIT_INCOMPATIBLE
    if isinstance(err, (ImageIOError, EnvMapError, GLContextError, ShaderError, RenderError, VariantError,
                        OSError)):
        return EXIT_RENDER
    return EXIT_RENDER


def fail(err: BaseException) -> None:
    """Print a one-line reason on stderr and exit with the mapped code."""
    msg = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
    print(f"ocean-ref: error: {msg}", file=sys.stderr)
    raise typer.Exit(exit_code_for(err))


def guarded(fn):
    """Decorator for subcommands: typed errors become one line on stderr and an exit code."""

    @functools.wraps(fn)
    def wrapper(*a, **kw):
        try:
            return fn(*a, **kw)
        except typer.Exit:
            raise
        except OceanError as e:
            fail(e)
        except (OSError, MemoryError) as e:
            fail(e)
        except KeyboardInterrupt:
            print("ocean-ref: interrupted", file=sys.stderr)
            raise typer.Exit(130) from None

    return wrapper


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
    try:
        app()
    except SystemExit as e:
        code = e.code
        # click reports usage errors with 2 already; keep it.
        raise SystemExit(code) from None
