"""A floating box on the sea of a scene: heave and pitch over time from height queries at its corners.

Model (docs/buoyancy.md): a rigid box of length L, beam W and draft d, moored (its horizontal position
fixed), free to heave (z) and pitch (theta, about its transverse axis). Each of the four corners i at
(x_i, z_i) along the box's axis s_i = +-L/2 carries a quarter of the waterplane area A = L W as a
linear hydrostatic spring on the local immersion, the water height eta_i from
:func:`realtime.query.query` minus the corner's height ``z + s_i theta``::

    m z''     = rho g A/4 sum_i (eta_i - z - s_i theta) - c_z z'
    I theta'' = rho g A/4 sum_i s_i (eta_i - z - s_i theta) - c_t theta'

with m = rho A d (equilibrium), I = m L^2 / 12, and linear damping c_z = 2 zeta m w_z,
c_t = 2 zeta I w_t at the natural frequencies w_z = w_t = sqrt(g / d), zeta = 0.2 (a stated stand-in
for radiation damping). Integrated with semi-implicit (symplectic) Euler at dt, starting at rest in
the equilibrium of the initial water heights (no start-up transient).

Run:  .venv/bin/python examples/buoyancy.py [--scene scenes/fft_8ms.toml] [--duration 60] [--dt 0.05]
      [--out docs/img/buoyancy.png]
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

RHO, G = 1025.0, 9.81  # sea water (kg/m^3), gravity (m/s^2)


def simulate(scene_path: Path, *, duration: float, dt: float, length: float = 12.0, beam: float = 4.0,
             draft: float = 1.0, heading_deg: float | None = None, zeta: float = 0.2):
    """Time series (t, heave, pitch, eta at bow, eta at stern) of the box at the origin."""
    from realtime.envmap import constant_env
    from realtime.ocean import Ocean, run_to
    from realtime.scene import load_scene

    sc = load_scene(scene_path)
    ocean = run_to(Ocean(sc, environment=constant_env()), 0.0)
    heading = math.radians(sc.waves.wind_direction if heading_deg is None else heading_deg)
    ax = np.array([math.cos(heading), math.sin(heading)])  # the box's long axis in (x, z)
    side = np.array([-ax[1], ax[0]])
    s = np.array([0.5, 0.5, -0.5, -0.5]) * length  # along the axis: bow, bow, stern, stern
    b = np.array([0.5, -0.5, 0.5, -0.5]) * beam
    corners = s[:, None] * ax + b[:, None] * side  # (4, 2) horizontal points
    A = length * beam
    m = RHO * A * draft
    inertia = m * length ** 2 / 12
    k = RHO * G * A / 4  # per corner
    w = math.sqrt(G / draft)
    cz, ct = 2 * zeta * m * w, 2 * zeta * inertia * w
    n = int(round(duration / dt))
    out = np.zeros((n + 1, 5))
    def water(t):
        ocean.advance(t)  # life-cycle strategies move on; the spectrum is closed form in t
        # the float32 surface the renderer draws (exact=False: the FFT in complex64, ~2x faster)
        return ocean.query(corners, t, with_velocity=False, exact=False).height

    eta = water(0.0)
    z, theta = eta.mean(), float(s @ eta / (s @ s))  # start at rest in the hydrostatic equilibrium
    vz = vt = 0.0
    for i in range(n + 1):
        t = i * dt
        eta = water(t) if i else eta
        imm = eta - z - s * theta  # immersion of each corner beyond equilibrium
        out[i] = (t, z, theta, eta[:2].mean(), eta[2:].mean())
        az = (k * imm.sum() - cz * vz) / m
        at = (k * (s * imm).sum() - ct * vt) / inertia
        vz += az * dt
        vt += at * dt
        z += vz * dt
        theta += vt * dt
    return out, dict(length=length, beam=beam, draft=draft, zeta=zeta, strategy=ocean.strategy.name,
                     scene=sc.name, natural_period=2 * math.pi / w)


def plot(series: np.ndarray, info: dict, out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t, z, th, bow, stern = series.T
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 5), sharex=True, dpi=100)
    a1.plot(t, 0.5 * (bow + stern), color="0.6", lw=1, label="water at the box (mean of the corners)")
    a1.plot(t, z, color="C0", lw=1.5, label="heave z")
    a1.set_ylabel("height (m)")
    a1.legend(loc="upper right", fontsize=8)
    a2.plot(t, np.degrees((bow - stern) / info["length"]), color="0.6", lw=1,
            label="water slope bow - stern")
    a2.plot(t, np.degrees(th), color="C3", lw=1.5, label="pitch theta")
    a2.set_ylabel("angle (degrees)")
    a2.set_xlabel("time (s)")
    a2.legend(loc="upper right", fontsize=8)
    fig.suptitle(f"{info['length']:g} x {info['beam']:g} m box, draft {info['draft']:g} m, on "
                 f"'{info['scene']}' ({info['strategy']}); natural period {info['natural_period']:.2f} s",
                 fontsize=10)
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--scene", type=Path, default=ROOT / "scenes" / "fft_8ms.toml")
    p.add_argument("--duration", type=float, default=60.0)
    p.add_argument("--dt", type=float, default=0.05)
    p.add_argument("--out", type=Path, default=ROOT / "docs" / "img" / "buoyancy.png")
    a = p.parse_args(argv)
    series, info = simulate(a.scene, duration=a.duration, dt=a.dt)
    plot(series, info, a.out)
    t, z, th, bow, stern = series.T
    print(f"{a.out}: heave std {z.std():.3f} m (water {(0.5 * (bow + stern)).std():.3f} m), "
          f"pitch std {np.degrees(th).std():.2f} deg")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
