"""The sea-state relation that lets the wind drive the wave set (``waves.sea_state = "wind"``).

The thesis draws each wave's parameters "with some variance around base values" of its parameter
container: wind direction, wind force, base wavelength and wave speed (docs/design.md §2.3). It does
not say how wind force turns into amplitude; this port uses the fully developed sea of Pierson &
Moskowitz (1964) in the form of Stewart (2008, eqs. 16.28-16.33):

    S(omega) = alpha g^2 omega^-5 exp(-beta (g / (U19.5 omega))^4),   alpha = 8.1e-3, beta = 0.74
    m0 = int S domega = alpha U19.5^4 / (4 beta g^2),   Hs = 4 sqrt(m0) ~ 0.21 U19.5^2 / g
    U19.5 = 1.026 U10                                              (Stewart eq. 16.29)

and gives the n drawn waves that variance: a sum of n sines of amplitudes a_i has ``m0 = sum a_i^2 /
2``; with ``a_i = a0 (1 + s u_i)``, ``u_i ~ U(-1, 1)`` (``s = waves.amplitude_spread``),
``E[a_i^2] = a0^2 (1 + s^2 / 3)``, so

    a0 = Hs / sqrt(8 n (1 + s^2 / 3))                                                  (wind_amplitude)

makes the expected Hs of the sea equal to the PM Hs of the wind, whatever the wavelengths (they stay
the thesis' base wavelength with its spread). Consequences the tests check: wind 1 m/s gives
Hs = 0.022 m, 20 m/s 8.9 m (400 times higher, all else equal); at a fixed base wavelength a higher
wind makes steeper waves, so a storm folds Gerstner crests and the breaking of
:mod:`realtime.waves.lifecycle` starts (the thesis' "towering waves").

``ocean_ref.seastate.relations`` (the judge's oceanography) imports the constants from here, so they
are declared once.

References
----------
W. J. Pierson, L. Moskowitz, J. Geophys. Res. 69(24), 5181-5190, 1964. R. H. Stewart, *Introduction
to Physical Oceanography*, Texas A&M University, 2008, ch. 16.
"""

from __future__ import annotations

import math

from .base import G

PM_ALPHA = 8.1e-3  # Phillips' constant of the PM spectrum
PM_BETA = 0.74
U19P5_PER_U10 = 1.026  # Stewart eq. 16.29 (neutral stability, drag coefficient 1.3e-3)


def pm_hs_u10(u10: float) -> float:
    """Significant wave height (m) of the PM sea of a wind ``u10`` (m/s at 10 m): ``4 sqrt(m0)``."""
    u = U19P5_PER_U10 * float(u10)
    return 4.0 * math.sqrt(PM_ALPHA * u ** 4 / (4.0 * PM_BETA * G * G))


def wind_amplitude(u10: float, wave_count: int, amplitude_spread: float) -> float:
    """Base amplitude a0 (m) of ``wave_count`` waves carrying the PM Hs of ``u10`` (module docs)."""
    s = float(amplitude_spread)
    return pm_hs_u10(u10) / math.sqrt(8.0 * int(wave_count) * (1.0 + s * s / 3.0))
