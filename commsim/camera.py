"""The UAVs' downward camera: tag detection with the original's geometry (reference 5.0).

A robot's 2 cm AprilTag (centre 0.021 m above the floor) is detected iff

1. the tag normal is within 75 deg of the line to the camera, i.e. the horizontal
   distance is at most tan(75 deg) x depth;
2. all four tag corners are inside the frustum: |body x| <= depth x 320 / f and
   |body y| <= depth x 240 / f, with the depth within the camera's range;
3. no obstacle box occludes the line from the tag centre to the camera (obstacles are
   4 cm tall; robots, at 2 cm, cannot occlude). The original tests the four corners;
   testing the centre is the documented simplification.

Pixel coordinates are the body-frame offsets scaled by f / depth (image-centred,
code-x along body +x, code-y along body +y).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .obstacles import HALF
from .spatial import ObstacleIndex

TAG_Z = 0.021
TAG_HALF = 0.01
OBSTACLE_HEIGHT = 0.04
MAX_TAG_ANGLE = math.radians(75.0)
IMAGE_HALF_U = 320
IMAGE_HALF_V = 240


@dataclass(frozen=True)
class Camera:
    """Camera parameters of one UAV type."""

    focal: float = 75.0
    near: float = 0.01
    far: float = 0.27
    mount: float = 0.01
    """Camera below the body origin (m)."""

    def depth(self, body_z: float) -> float:
        """Depth from the camera to the tag plane (m)."""
        return body_z - self.mount - TAG_Z

    def metres_per_pixel(self, body_z: float) -> float:
        """Metres per pixel at the tag plane."""
        return self.depth(body_z) / self.focal

    def footprint(self, body_z: float) -> tuple[float, float, float]:
        """Half extents along body x and body y, and the 75 deg disc radius (m)."""
        d = self.depth(body_z)
        return d * IMAGE_HALF_U / self.focal, d * IMAGE_HALF_V / self.focal, \
            math.tan(MAX_TAG_ANGLE) * d


BEACON_CAMERA = Camera(focal=75.0, near=0.01, far=0.27)
HIGH_CAMERA = Camera(focal=200.0, near=0.01, far=4.2)
PREDETERMINED_CAMERA = Camera(focal=200.0, near=0.01, far=2.2)


def to_body(ux: float, uy: float, yaw: float, px: np.ndarray, py: np.ndarray):
    """World points into a UAV's body frame (x forward, y left)."""
    c, s = math.cos(yaw), math.sin(yaw)
    dx, dy = px - ux, py - uy
    return c * dx + s * dy, -s * dx + c * dy


def detect(camera: Camera, ux: float, uy: float, uz: float, uyaw: float, pos: np.ndarray,
           yaw: np.ndarray, obstacles: ObstacleIndex | None = None,
           candidates: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Robots whose tags the camera detects.

    Returns the detected robot indices and their body-frame offsets (bx, by) in metres.
    ``candidates`` restricts the test to some robot indices (all by default).
    """
    idx = np.arange(len(pos)) if candidates is None else np.asarray(candidates)
    if len(idx) == 0:
        return idx, np.zeros(0), np.zeros(0)
    d = camera.depth(uz)
    half_x, half_y, disc = camera.footprint(uz)
    bx, by = to_body(ux, uy, uyaw, pos[idx, 0], pos[idx, 1])
    ok = (bx * bx + by * by <= disc * disc) & (camera.near <= d) & (d <= camera.far)
    # the four tag corners: the tag rotates with the robot
    rel = yaw[idx] - uyaw
    ext = TAG_HALF * (np.abs(np.cos(rel)) + np.abs(np.sin(rel)))
    ok &= (np.abs(bx) + ext <= half_x) & (np.abs(by) + ext <= half_y)
    if obstacles is not None and len(obstacles.x) and ok.any():
        for q in np.flatnonzero(ok).tolist():
            k = idx[q]
            if occluded(obstacles, pos[k, 0], pos[k, 1], ux, uy, d):
                ok[q] = False
    return idx[ok], bx[ok], by[ok]


def occluded(obstacles: ObstacleIndex, tx: float, ty: float, ux: float, uy: float,
             depth: float) -> bool:
    """Whether a box hides the tag at (tx, ty) from a camera above (ux, uy)."""
    hx, hy = ux - tx, uy - ty
    horiz = math.hypot(hx, hy)
    if horiz < 1e-9:
        return False
    # The sight line is below the box tops only for this horizontal run from the tag.
    run = horiz * (OBSTACLE_HEIGHT - TAG_Z) / depth
    dx, dy = hx / horiz, hy / horiz
    for k in obstacles.candidates(tx, ty).tolist():
        c, s = obstacles.cos[k], obstacles.sin[k]
        rx, ry = tx - obstacles.x[k], ty - obstacles.y[k]
        lx, ly = c * rx + s * ry, -s * rx + c * ry
        ldx, ldy = c * dx + s * dy, -s * dx + c * dy
        t0, t1 = 0.0, min(run, horiz)
        hit = True
        for p, v in ((lx, ldx), (ly, ldy)):
            if abs(v) < 1e-15:
                if abs(p) > HALF:
                    hit = False
                    break
                continue
            a, b = (-HALF - p) / v, (HALF - p) / v
            if a > b:
                a, b = b, a
            t0, t1 = max(t0, a), min(t1, b)
            if t0 > t1:
                hit = False
                break
        if hit:
            return True
    return False


def to_pixels(camera: Camera, uz: float, bx, by):
    """Body-frame offsets (m) to image-centred pixel offsets."""
    scale = camera.focal / camera.depth(uz)
    return np.asarray(bx) * scale, np.asarray(by) * scale
