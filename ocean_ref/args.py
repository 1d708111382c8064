"""Argument values shared by the library entry points and the CLI (one parser per kind of value)."""

from __future__ import annotations

import re

from realtime.scene import SCHEMA

from .errors import UsageError

_SIZE = re.compile(r"\s*(\d+)\s*[xX]\s*(\d+)\s*")
# the same bounds as the scene's camera.resolution, so --size accepts exactly what a scene file may hold
SIZE_RANGE = (int(SCHEMA["camera"]["resolution"].lo), int(SCHEMA["camera"]["resolution"].hi))


def parse_size(size) -> tuple[int, int] | None:
    """``"WxH"`` or ``(W, H)`` -> (W, H), each within :data:`SIZE_RANGE`; None stays None.

    Raises
    ------
    UsageError
        Text that is not WIDTHxHEIGHT, or a width or height out of range.
    """
    if size is None:
        return None
    if isinstance(size, str):
        m = _SIZE.fullmatch(size)
        if not m:
            raise UsageError(f"--size must look like WIDTHxHEIGHT, e.g. 640x360 (got {size!r})")
        size = (int(m.group(1)), int(m.group(2)))
    w, h = (int(x) for x in size)
    lo, hi = SIZE_RANGE
    if not (lo <= w <= hi and lo <= h <= hi):
        raise UsageError(f"--size {w}x{h} is out of range; width and height must be in [{lo}, {hi}]")
    return w, h
