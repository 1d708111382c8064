"""``ocean-ref view``: OceanApp's interactive window, in two layers.

Window-free (numpy and the scene model only; testable and scriptable without a display or GL):

* :mod:`.keys` -- key names, the key map, the parameter steps (schema-clamped) and key scripts;
* :mod:`.nav` -- the fly camera and the allowed height band;
* :mod:`.hud` -- the HUD text and its raster (PIL);
* :mod:`.control` -- :class:`~.control.ViewerControl`, the state the keys and the mouse change.

Window and GL (glfw, ModernGL; imported only when a viewer opens):

* :mod:`.display` -- the tone-map and HUD passes on any ModernGL context;
* :mod:`.window` -- the glfw window, the render loop, screenshots, :func:`~.window.run_viewer`.

The window-free modules never import the window or GL ones (``tests/test_layering.py``). This
package imports nothing at load time, so importing one layer does not load the other.
"""
