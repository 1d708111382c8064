"""Writing a folder atomically: filled as a temporary sibling, then renamed into place.

A failed or interrupted export leaves no half-written folder at the target (only the temporary
sibling is removed). Replacing a previous export swaps it out by two renames; a folder that is not an
export (per ``is_ours``) or any other existing path is never replaced.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Callable
from pathlib import Path

from ..errors import ExportError


def _umask() -> int:
    m = os.umask(0)
    os.umask(m)
    return m


def write_folder_atomically(out: Path, fill: Callable[[Path], None], is_ours: Callable[[Path], bool], *,
                            label: str = "export", error: type[Exception] = ExportError) -> None:
    """Create ``out`` by ``fill(tmp)`` on a temporary sibling ``tmp`` and one rename.

    ``label`` names the folder's kind in messages ("export", "report"); ``error`` is the exception
    raised (``ocean-ref waves`` raises its I/O error with this same writer).

    Raises
    ------
    ExportError
        ``out`` exists and is not a folder, is a non-empty folder ``is_ours`` does not recognise, or
        its parent cannot be created or written.
    """
    out = Path(out)
    if out.exists() or out.is_symlink():
        if not out.is_dir() or out.is_symlink():
            raise error(f"{label} folder {out}: exists and is not a folder; give a new folder's path")
        if any(out.iterdir()) and not is_ours(out):
            raise error(f"{label} folder {out}: exists, is not empty and is not an ocean-ref "
                        f"{label}; not replacing it")
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", suffix=".tmp", dir=out.parent))
    except OSError as e:
        raise error(f"{label} folder {out}: cannot write here: {e.strerror or e}") from None
    try:
        fill(tmp)
        os.chmod(tmp, 0o777 & ~_umask())  # mkdtemp makes it 0700
        if out.exists():
            old = Path(tempfile.mkdtemp(prefix=f".{out.name}.", suffix=".old", dir=out.parent))
            os.replace(out, old / out.name)
            os.replace(tmp, out)
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.replace(tmp, out)
    except OSError as e:
        shutil.rmtree(tmp, ignore_errors=True)
        raise error(f"{label} folder {out}: cannot write: {e.strerror or e}") from None
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
