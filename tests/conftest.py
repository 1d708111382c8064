"""Shared test fixtures. Keep additions small; each part's fixtures live in its own test files."""

from __future__ import annotations

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="session")
def repo_root() -> Path:
    return ROOT


@pytest.fixture(scope="module")
def gl_ctx():
    """A headless OpenGL (EGL) context for one test module; the module is skipped without one."""
    from realtime.errors import GLContextError
    from realtime.gl import headless_context

    try:
        ctx = headless_context()
    except GLContextError as e:
        pytest.skip(f"no headless OpenGL context: {e}")
    yield ctx
    ctx.release()


@pytest.fixture(scope="module")
def renderer(gl_ctx):
    """A :class:`realtime.gl.Renderer` on :func:`gl_ctx`."""
    from realtime.gl import Renderer

    r = Renderer(gl_ctx)
    yield r
    r.release()


@pytest.fixture(scope="module")
def shared_gl():
    """The process-wide renderer of :func:`realtime.capture.shared_renderer` (what capture uses)."""
    from realtime.capture import shared_renderer
    from realtime.errors import GLContextError

    try:
        return shared_renderer()
    except GLContextError as e:
        pytest.skip(f"no headless OpenGL context: {e}")
