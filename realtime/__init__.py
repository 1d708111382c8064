"""OceanApp rebuilt: scene model, wave strategies, projected mesh, the Frame, and the ModernGL renderer.

This package never imports :mod:`ocean_ref` (the physically based twin and the judge build on it).
"""

__version__ = "0.1.0"
