"""The Mitsuba 3 twin of OceanApp: the same Frame rendered in *matched* mode (the real-time shading
contract at exact pixel centres, exact terms) or *physical* mode (path tracing, no shortcut).

Import :func:`render_reference` and :class:`Reference` from here; :mod:`ocean_ref.twin.shading` is the
numpy shading contract (usable without Mitsuba).
"""

from __future__ import annotations

from .. import variant as _variant  # noqa: F401  (sets DRJIT_LIBLLVM_PATH before drjit is imported)
from .render import MODES, Reference, Twin, combine_passes, pass_plan, render_reference

__all__ = ["MODES", "Reference", "Twin", "combine_passes", "pass_plan", "render_reference"]
