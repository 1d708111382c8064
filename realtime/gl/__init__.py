"""The ModernGL renderer: contexts (headless EGL or a window's), GLSL program loading, the Renderer.

See :mod:`realtime.gl.renderer` for how to use it with a window's context and any framebuffer.
"""

from .context import headless_context, renderer_string, wrap_context
from .program import build_program, expand
from .renderer import LAYER_NAMES, DrawError, Renderer, RenderResult

__all__ = ["LAYER_NAMES", "DrawError", "RenderResult", "Renderer", "build_program", "expand",
           "headless_context", "renderer_string", "wrap_context"]
