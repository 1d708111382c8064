"""Sea states: oceanographic relations and the statistics of simulated surfaces against them.

* :mod:`.relations` - Pierson-Moskowitz, JONSWAP growth, Cox & Munk slopes, Monahan whitecaps,
  wind-profile conversions, dispersion (published relations with their constants and sources).
* :mod:`.stats` - Hs, peak period, wavenumber spectra, slope variances, whitecap coverage and phase
  speeds of any wave strategy over N frames, each with its interval.
* :mod:`.glint` - the physical twin's sun-glint roughness from the slope variance the surface does
  not resolve (Cox-Munk minus resolved, Bruneton, Neyret & Holzschuch 2010).
* :mod:`.report` - plots and the Markdown/JSON report of ``ocean-ref waves``.

Nothing here imports Mitsuba or GL.
"""
