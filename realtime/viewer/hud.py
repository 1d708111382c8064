"""The viewer's heads-up display: the status text and its raster (PIL), rebuilt only when it changes.

The raster is an RGBA8 image, row 0 at the top, white text on a translucent dark box; the GL side
(:mod:`realtime.viewer.display`) uploads it as a texture and blends it over the tone-mapped frame.
"""

from __future__ import annotations

import numpy as np

HUD_FONT_SIZE = 13  # px
HUD_PAD = 4  # px around the text
HUD_BACKGROUND = (0, 0, 0, 150)  # RGBA8 of the box
HUD_TEXT = (255, 255, 255, 255)


def hud_lines(*, fps: float, strategy: str, scene, eye, exposure: float, paused: bool, t: float,
              note: str | None = None, drawn: str = "") -> list[str]:
    """The HUD text: fps, strategy, time, camera position, every parameter the keys change and the
    amplitudes actually drawn (``drawn``, after a steepness cap or breaking)."""
    from .keys import elevation_azimuth

    w, sh = scene.waves, scene.shading
    el, az = elevation_azimuth(scene.sun.direction)
    lines = [
        f"{fps:5.1f} fps  strategy {strategy}  t {t:7.2f} s x{scene.time.scale:g}"
        + ("  PAUSED" if paused else ""),
        f"wind {w.wind_direction:+.0f} deg {w.wind_speed:.0f} m/s  sea {w.sea_state}"
        + (f"  amplitude {w.amplitude:.3g} m" if w.sea_state == "scene" else "")
        + f"  wavelength {w.wavelength:.3g} m  {w.wave_count} waves  {w.steepness_mode}",
        f"fresnel {sh.fresnel}" + (f" p={sh.fresnel_power:g}" if sh.fresnel == "power" else "")
        + f"  fog {sh.fog}" + (f" {sh.fog_density:.2g}/m" if sh.fog != "off" else "")
        + f"  bumpyness {sh.bumpyness:.2g}  exposure {exposure:+.1f}",
        f"sun elevation {el:.0f} deg azimuth {az:.0f} deg  mesh {scene.mesh.resolution}^2  "
        f"eye ({eye[0]:.1f}, {eye[1]:.1f}, {eye[2]:.1f})  h: keys",
    ]
    if drawn:
        lines.insert(2, drawn)
    if note:
        lines.append(note[:120])
    return lines


class HudRaster:
    """Renders HUD lines to an RGBA8 array; :meth:`update` returns a new image only on a change."""

    def __init__(self, font_size: int = HUD_FONT_SIZE):
        from PIL import ImageFont

        self.font = ImageFont.load_default(size=font_size)
        self._text: str | None = None
        self.image: np.ndarray | None = None
        self.renders = 0  # how many times the text was rasterised (the HUD must not redraw per frame)

    def update(self, lines: list[str]) -> np.ndarray | None:
        """Rasterise ``lines`` if they differ from the last call; return the new image or None."""
        text = "\n".join(lines)
        if text == self._text:
            return None
        from PIL import Image, ImageDraw

        probe = ImageDraw.Draw(Image.new("RGBA", (1, 1)))
        x0, y0, x1, y1 = probe.multiline_textbbox((0, 0), text, font=self.font, spacing=2)
        W, H = int(x1) + 2 * HUD_PAD, int(y1) + 2 * HUD_PAD
        img = Image.new("RGBA", (W, H), HUD_BACKGROUND)
        ImageDraw.Draw(img).multiline_text((HUD_PAD, HUD_PAD), text, font=self.font, fill=HUD_TEXT,
                                           spacing=2)
        self._text = text
        self.image = np.asarray(img, np.uint8)
        self.renders += 1
        return self.image
