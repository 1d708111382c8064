"""The error boundary of every command: one line on stderr, the documented exit code, stdout kept clean.

Exit codes (the README's table is this list):

* 0 - success; ``compare``: every bounded metric within its tolerance
* 1 - ``compare``: some metric outside its tolerance (never anything else)
* 2 - usage error: bad option or value out of range, unknown name, malformed scene or tolerance file
* 3 - incompatible images: size or colour channels differ
* 4 - I/O, render or resource error: missing, unreadable or oversized input, unwritable output, no GL
  context or display, no Mitsuba variant, not enough memory; and an internal error (a bug: the line
  says so, ``--debug`` shows the traceback)
* 130 / 143 - interrupted by SIGINT / SIGTERM (temporary files removed, earlier outputs intact)

Library output never reaches stdout: while a command runs, file descriptor 1 points at stderr, so a C
library that prints (HDR-FLIP does) cannot corrupt ``--json``; only the command's own ``print`` goes to
the real stdout (:func:`stdout_guard`).
"""

from __future__ import annotations

import contextlib
import functools
import io
import os
import signal
import sys
import traceback

import typer

from realtime.errors import OceanError, SceneError

from ..errors import IncompatibleImagesError, UsageError

EXIT_OK, EXIT_TOLERANCE, EXIT_USAGE, EXIT_INCOMPATIBLE, EXIT_RENDER = 0, 1, 2, 3, 4
EXIT_INTERNAL = EXIT_RENDER  # an unexpected exception: never 1, which means "out of tolerance"
EXIT_SIGINT, EXIT_SIGTERM = 128 + signal.SIGINT, 128 + signal.SIGTERM

EXIT_CODES_HELP = ("Exit codes: 0 success (compare: within tolerance), 1 outside tolerance, 2 usage error "
                   "or bad scene, 3 incompatible images, 4 I/O, render, memory or internal error, "
                   "130/143 interrupted.")

DEBUG_ENV = "OCEAN_REF_DEBUG"
_debug = False


def set_debug(on: bool) -> None:
    """``--debug``: an internal error also prints its traceback (on stderr)."""
    global _debug
    _debug = bool(on)


def debugging() -> bool:
    return _debug or os.environ.get(DEBUG_ENV, "") not in ("", "0")


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised like Ctrl-C so that every ``finally`` and cleanup runs."""


_received: list[int] = []  # the signals that interrupted this process, first first


def _on_sigterm(signum, frame):  # noqa: ARG001
    _received.append(signum)
    raise Terminated()


def _on_sigint(signum, frame):  # noqa: ARG001
    _received.append(signum)
    raise KeyboardInterrupt()


def install_signal_handlers() -> None:
    """SIGTERM unwinds like SIGINT (the atomic writers then remove their temporary files); both are
    recorded, so that an interrupt which lands before a command's own boundary (while click parses, or a
    command module imports) still exits 130/143 and not with click's "Aborted!" 1."""
    with contextlib.suppress(ValueError):  # not the main thread
        signal.signal(signal.SIGTERM, _on_sigterm)
        signal.signal(signal.SIGINT, _on_sigint)


def interrupted_exit_code() -> int | None:
    """128 + the first signal that interrupted the process, or None."""
    return 128 + _received[0] if _received else None


def exit_code_for(err: BaseException) -> int:
    if isinstance(err, SceneError | UsageError):
        return EXIT_USAGE
    if isinstance(err, IncompatibleImagesError):
        return EXIT_INCOMPATIBLE
    return EXIT_RENDER  # every other OceanError, OSError and MemoryError is an I/O or resource error


def one_line(err: BaseException) -> str:
    text = str(err).strip()
    return text.splitlines()[0] if text else type(err).__name__


def fail(err: BaseException) -> None:
    """Print a one-line reason on stderr and exit with the mapped code."""
    print(f"ocean-ref: error: {one_line(err)}", file=sys.stderr)
    raise typer.Exit(exit_code_for(err))


def internal(err: BaseException) -> None:
    """An exception no library raised on purpose: exit 4 with one line (the traceback under --debug)."""
    if debugging():
        traceback.print_exception(err, file=sys.stderr)
    print(f"ocean-ref: internal error: {type(err).__name__}: {one_line(err)} (a bug; run with --debug "
          "for the traceback)", file=sys.stderr)
    raise typer.Exit(EXIT_INTERNAL)


@contextlib.contextmanager
def stdout_guard():
    """While the command runs, fd 1 is stderr; ``sys.stdout`` (the command's results) keeps the real
    stdout. Where ``sys.stdout`` is not fd 1 (a test runner's capture) it is left alone."""
    try:
        sys.stdout.flush()
        real = sys.stdout.fileno() == 1
    except (AttributeError, OSError, ValueError, io.UnsupportedOperation):
        real = False
    try:
        saved = os.dup(1)
    except OSError:  # no fd 1 at all: nothing to guard
        yield
        return
    try:
        sys.stderr.flush()
    except (AttributeError, OSError, ValueError):
        pass
    os.dup2(2, 1)
    old = sys.stdout
    if real:
        sys.stdout = io.TextIOWrapper(io.FileIO(saved, "w", closefd=False),
                                      encoding=getattr(old, "encoding", None) or "utf-8",
                                      errors=getattr(old, "errors", None) or "strict", write_through=True)
    try:
        yield
    finally:
        with contextlib.suppress(OSError, ValueError):
            sys.stdout.flush()
        if real:
            with contextlib.suppress(OSError, ValueError):
                sys.stdout.detach()
            sys.stdout = old
        os.dup2(saved, 1)
        os.close(saved)


def guarded(fn):
    """Decorator for subcommands: every failure becomes one line on stderr and its exit code."""

    @functools.wraps(fn)
    def wrapper(*a, **kw):
        try:
            with stdout_guard():
                return fn(*a, **kw)
        except (typer.Exit, typer.Abort, SystemExit):
            raise
        except KeyboardInterrupt:  # Ctrl-C, or SIGTERM raised as Terminated
            # the code follows the first signal received: a library that re-raises a SIGTERM's
            # Terminated as a plain KeyboardInterrupt (measured once under load: 130 for a SIGTERM)
            # must not turn it into Ctrl-C
            code = interrupted_exit_code() or EXIT_SIGINT
            what = "terminated (SIGTERM)" if code == EXIT_SIGTERM else "interrupted"
            print(f"ocean-ref: {what}; temporary files removed", file=sys.stderr)
            raise typer.Exit(code) from None
        except (OceanError, OSError) as e:
            fail(e)
        except MemoryError:
            fail(MemoryError("out of memory; give a smaller --size (or --spp, --frames, --grid) or a "
                             "larger --max-memory if the machine has it"))
        except Exception as e:  # noqa: BLE001 - the boundary: a bug still gets one line and exit 4
            internal(e)

    return wrapper
