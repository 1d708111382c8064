"""Fly navigation for the viewer: yaw/pitch look and WASD motion inside the allowed height band.

The thesis navigated with OpenSG's fly navigator and capped the camera height so that the camera
never nears the skybox's top face (spec §1); it must also stay above the water, i.e. above the
strategy's amplitude band ``|y| <= max_amp`` (spec §4) plus a clearance, or it would look at the
sea from inside the mesh.

Angles: ``yaw`` is the heading in the x/z plane in degrees from +x towards +z (the convention of
``waves.wind_direction``), ``pitch`` the elevation above the horizon in degrees.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

PITCH_LIMIT = 89.0  # degrees; keeps the view direction off the world up axis (look_at needs that)
CLEARANCE = 0.5  # m kept between the camera and the top of the wave band


def forward_of(yaw: float, pitch: float) -> np.ndarray:
    """Unit view direction of heading ``yaw`` and elevation ``pitch`` (degrees)."""
    y, p = math.radians(yaw), math.radians(pitch)
    return np.array([math.cos(p) * math.cos(y), math.sin(p), math.cos(p) * math.sin(y)])


def right_of(yaw: float) -> np.ndarray:
    """Horizontal camera right, ``forward x up`` normalised (as :func:`realtime.camera.look_at`)."""
    y = math.radians(yaw)
    return np.array([-math.sin(y), 0.0, math.cos(y)])


@dataclass(frozen=True)
class FlyCamera:
    """Camera position and orientation of the viewer (immutable; every move returns a new one)."""

    eye: tuple[float, float, float]
    yaw: float
    pitch: float
    distance: float  # |target - eye| of the scene camera, kept so the target stays at scene scale

    @classmethod
    def from_scene(cls, cam) -> FlyCamera:
        """Yaw, pitch and target distance of a scene's ``[camera]`` section."""
        e = np.asarray(cam.eye, np.float64)
        f = np.asarray(cam.target, np.float64) - e
        d = float(np.linalg.norm(f))
        f /= d
        yaw = math.degrees(math.atan2(f[2], f[0]))
        pitch = math.degrees(math.asin(max(-1.0, min(1.0, f[1]))))
        return cls(tuple(map(float, e)), yaw, max(-PITCH_LIMIT, min(PITCH_LIMIT, pitch)), d)

    @property
    def forward(self) -> np.ndarray:
        return forward_of(self.yaw, self.pitch)

    @property
    def target(self) -> tuple[float, float, float]:
        return tuple(map(float, np.asarray(self.eye) + self.forward * self.distance))

    def look(self, dyaw: float, dpitch: float) -> FlyCamera:
        """Turn right by ``dyaw`` and up by ``dpitch`` degrees (pitch stays within +-89 degrees)."""
        yaw = (self.yaw + dyaw + 180.0) % 360.0 - 180.0
        pitch = max(-PITCH_LIMIT, min(PITCH_LIMIT, self.pitch + dpitch))
        return replace(self, yaw=yaw, pitch=pitch)

    def move(self, forward: float, right: float, up: float, lo: float, hi: float) -> FlyCamera:
        """Fly ``forward`` metres along the view, ``right`` along the horizontal right, ``up`` along +y,
        then keep the height in ``[lo, hi]`` (``hi`` wins if the band is empty)."""
        e = np.asarray(self.eye) + forward * self.forward + right * right_of(self.yaw)
        e[1] += up
        return replace(self, eye=tuple(map(float, e))).clamped(lo, hi)

    def clamped(self, lo: float, hi: float) -> FlyCamera:
        """The camera with its height clamped into ``[lo, hi]``."""
        y = min(max(self.eye[1], lo), hi)
        if y == self.eye[1]:
            return self
        return replace(self, eye=(self.eye[0], y, self.eye[2]))

    def scene_values(self) -> dict:
        """``camera__eye`` and ``camera__target`` for :meth:`realtime.scene.Scene.with_values`."""
        return {"camera__eye": list(self.eye), "camera__target": list(self.target),
                "camera__up": [0.0, 1.0, 0.0]}


def height_band(max_amp: float, max_height: float, near: float = 0.0) -> tuple[float, float]:
    """Allowed camera heights: above the wave band ``max_amp`` by the clearance (and the near plane),
    at most the scene's ``camera.max_height``."""
    lo = max_amp + CLEARANCE + near
    return min(lo, max_height), max_height
