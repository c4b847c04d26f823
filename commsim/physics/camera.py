"""The UAVs' downward camera: tag detection with the original's geometry (reference 5.0).

A robot's 2 cm AprilTag (centre 0.021 m above the floor) is detected iff

1. the tag normal is within 75 deg of the line to the camera, i.e. the horizontal
   distance is at most tan(75 deg) x depth;
2. all four tag corners are inside the frustum: |body x| <= depth x 320 / f and
   |body y| <= depth x 240 / f, with the depth within the camera's range;
3. no obstacle box occludes the line from the tag centre to the camera (obstacles are
   4 cm tall; robots, at 2 cm, cannot occlude). The original tests the lines to the four
   corners, as :func:`detect_all` and :class:`TagDetector` do by default (one compiled
   call for every UAV and robot); :func:`detect` tests the centre only, a simplification.

Pixel coordinates are the body-frame offsets scaled by f / depth (image-centred,
code-x along body +x, code-y along body +y).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from commsim.physics.jit import kernel
from commsim.physics.obstacles import HALF
from commsim.physics.spatial import ObstacleIndex, grid_cell

__all__ = ["BEACON_CAMERA", "HIGH_CAMERA", "IMAGE_HALF_U", "IMAGE_HALF_V", "MAX_TAG_ANGLE",
           "OBSTACLE_HEIGHT", "PREDETERMINED_CAMERA", "TAG_HALF", "TAG_Z", "Camera",
           "TagDetector", "detect", "detect_all", "occluded", "to_body", "to_pixels"]

TAG_Z = 0.021
"""Height of a ground robot's tag centre above the floor (m)."""
TAG_HALF = 0.01
"""Half side of the 2 cm tag (m)."""
OBSTACLE_HEIGHT = 0.04
"""Height of an obstacle box (m): a sight line below it may be occluded."""
MAX_TAG_ANGLE = math.radians(75.0)
"""Largest angle between the tag normal and the line to the camera (radians)."""
IMAGE_HALF_U = 320
"""Half image width (pixels), along body x."""
IMAGE_HALF_V = 240
"""Half image height (pixels), along body y."""


@dataclass(frozen=True)
class Camera:
    """Camera parameters of one UAV type."""

    focal: float = 75.0
    """Focal length (pixels)."""
    near: float = 0.01
    """Nearest depth at which tags are detected (m)."""
    far: float = 0.27
    """Farthest depth at which tags are detected (m)."""
    mount: float = 0.01
    """Camera below the body origin (m)."""

    def depth(self, body_z: float) -> float:
        """Depth from the camera to the tag plane (m).

        Parameters
        ----------
        body_z : float
            Altitude of the UAV's body origin above the floor (m).

        Returns
        -------
        float
            ``body_z - mount - TAG_Z``; may be below ``near`` or above ``far``.

        Examples
        --------
        >>> round(BEACON_CAMERA.depth(0.3), 3)
        0.269
        """
        return body_z - self.mount - TAG_Z

    def metres_per_pixel(self, body_z: float) -> float:
        """Metres per pixel at the tag plane.

        Parameters
        ----------
        body_z : float
            Altitude of the UAV's body origin (m).

        Returns
        -------
        float
            ``depth(body_z) / focal``.
        """
        return self.depth(body_z) / self.focal

    def footprint(self, body_z: float) -> tuple[float, float, float]:
        """Half extents along body x and body y, and the 75 deg disc radius (m).

        Parameters
        ----------
        body_z : float
            Altitude of the UAV's body origin (m).

        Returns
        -------
        half_x, half_y, disc : float
            A tag centre is seen only within ``|bx| <= half_x``, ``|by| <= half_y``
            (less the tag's own extent) and a horizontal distance ``<= disc``.
        """
        d = self.depth(body_z)
        return d * IMAGE_HALF_U / self.focal, d * IMAGE_HALF_V / self.focal, \
            math.tan(MAX_TAG_ANGLE) * d


BEACON_CAMERA = Camera(focal=75.0, near=0.01, far=0.27)
"""The beacon UAVs' short-range camera."""
HIGH_CAMERA = Camera(focal=200.0, near=0.01, far=4.2)
"""The formation UAVs' camera (hybrid and centralized formation)."""
PREDETERMINED_CAMERA = Camera(focal=200.0, near=0.01, far=2.2)
"""The predetermined-lanes UAVs' camera."""


def to_body(ux: float, uy: float, yaw: float, px: np.ndarray, py: np.ndarray):
    """World points into a UAV's body frame (x forward, y left).

    Parameters
    ----------
    ux, uy : float
        The UAV's planar position (m).
    yaw : float
        The UAV's yaw (radians, counter-clockwise from world +x).
    px, py : numpy.ndarray
        World coordinates of the points (m).

    Returns
    -------
    bx, by : numpy.ndarray
        The points' offsets along body x and body y (m).

    Examples
    --------
    >>> bx, by = to_body(0.0, 0.0, math.pi / 2, np.array([0.0]), np.array([1.0]))
    >>> round(float(bx[0]), 9), round(float(by[0]), 9)
    (1.0, 0.0)
    """
    c, s = math.cos(yaw), math.sin(yaw)
    dx, dy = px - ux, py - uy
    return c * dx + s * dy, -s * dx + c * dy


def detect(camera: Camera, ux: float, uy: float, uz: float, uyaw: float, pos: np.ndarray,
           yaw: np.ndarray, obstacles: ObstacleIndex | None = None,
           candidates: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Robots whose tags the camera detects (occlusion tested at the tag centre only).

    Parameters
    ----------
    camera : Camera
        The UAV's camera.
    ux, uy, uz : float
        The UAV's position and body altitude (m).
    uyaw : float
        The UAV's yaw (radians).
    pos : numpy.ndarray, shape (N, 2)
        Robot positions (m).
    yaw : numpy.ndarray, shape (N,)
        Robot yaws (radians); the tag turns with the robot.
    obstacles : ObstacleIndex, optional
        Boxes that may occlude tags; None means no occlusion test.
    candidates : numpy.ndarray of int, optional
        Restrict the test to these robot indices (all by default).

    Returns
    -------
    idx : numpy.ndarray of int
        The detected robot indices, in the order of ``candidates``.
    bx, by : numpy.ndarray
        Their body-frame offsets (m).

    Examples
    --------
    >>> idx, bx, by = detect(BEACON_CAMERA, 0.0, 0.0, 0.3, 0.0,
    ...                      np.array([[0.05, 0.0], [1.2, 0.0]]), np.zeros(2))
    >>> idx.tolist(), bx.tolist()
    ([0], [0.05])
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
    """Whether a box hides the tag at (tx, ty) from a camera above (ux, uy).

    Parameters
    ----------
    obstacles : ObstacleIndex
        The obstacle boxes.
    tx, ty : float
        The point at tag height (m).
    ux, uy : float
        The camera's planar position (m).
    depth : float
        Depth from the camera to the tag plane (m), as :meth:`Camera.depth`.

    Returns
    -------
    bool
        True if the sight line passes through a box below its 4 cm top; a point right
        under the camera is never hidden.
    """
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
    """Body-frame offsets (m) to image-centred pixel offsets.

    Parameters
    ----------
    camera : Camera
        The UAV's camera.
    uz : float
        The UAV's body altitude (m).
    bx, by : array_like
        Body-frame offsets at the tag plane (m).

    Returns
    -------
    u, v : numpy.ndarray
        Pixel offsets (code-x along body +x, code-y along body +y).

    Examples
    --------
    >>> u, v = to_pixels(HIGH_CAMERA, 2.031, [0.1], [-0.05])
    >>> u.round(6).tolist(), v.round(6).tolist()
    ([10.0], [-5.0])
    """
    scale = camera.focal / camera.depth(uz)
    return np.asarray(bx) * scale, np.asarray(by) * scale


# ----------------------------------------------------------------------------------------
# All UAVs at once: one compiled call per tick (used by the beacon approach, open to all).
# The occlusion test queries the obstacle grid at each tag corner. That is enough because
# condition 1 bounds the horizontal run along which a sight line is below the 4 cm box
# tops: run = horiz x (0.04 - 0.021) / depth <= tan(75 deg) x 0.019 = 0.071 m, within the
# grid's QUERY_REACH (0.076 m) of the query point.

@kernel
def _segment_hits_box(px, py, dx, dy, run, ox, oy, c, s, half):
    """Whether the planar segment p + t d, t in [0, run], meets an oriented box."""
    rx, ry = px - ox, py - oy
    lx, ly = c * rx + s * ry, -s * rx + c * ry
    ldx, ldy = c * dx + s * dy, -s * dx + c * dy
    t0, t1 = 0.0, run
    for axis in range(2):
        p = lx if axis == 0 else ly
        v = ldx if axis == 0 else ldy
        if abs(v) < 1e-15:
            if abs(p) > half:
                return False
            continue
        a, b = (-half - p) / v, (half - p) / v
        if a > b:
            a, b = b, a
        t0, t1 = max(t0, a), min(t1, b)
        if t0 > t1:
            return False
    return True


@kernel
def _sight_line(tx, ty, ux, uy, depth):
    """The horizontal sight line from a point at tag height toward a camera over (ux, uy):
    (seen at all, unit x, unit y, run along which it is below the box tops). A point right
    under the camera is never hidden."""
    hx, hy = ux - tx, uy - ty
    horiz = math.sqrt(hx * hx + hy * hy)
    if horiz < 1e-9:
        return False, 0.0, 0.0, 0.0
    run = min(horiz * (OBSTACLE_HEIGHT - TAG_Z) / depth, horiz)
    return True, hx / horiz, hy / horiz, run


@kernel
def _detect_all(focal, near, far, upos, uyaw, uz, offset, ufailed, pos, yaw, corners, ox, oy,
                oc, os_, x0, y0, nx, ny, cell, start, items, half, seen, bxs, bys, counts):
    m, n = upos.shape[0], pos.shape[0]
    tan_max = math.tan(MAX_TAG_ANGLE)
    for a in range(m):
        counts[a] = 0
        for k in range(n):
            seen[a, k] = False
        if ufailed[a]:
            continue
        d = uz[a] - offset  # depth from the camera to the tag plane
        if d < near or d > far:
            continue
        half_x, half_y, disc = d * IMAGE_HALF_U / focal, d * IMAGE_HALF_V / focal, tan_max * d
        ca, sa = math.cos(uyaw[a]), math.sin(uyaw[a])
        ux, uy = upos[a, 0], upos[a, 1]
        disc2 = disc * disc
        for k in range(n):
            dx, dy = pos[k, 0] - ux, pos[k, 1] - uy
            if dx * dx + dy * dy > disc2:  # condition 1 is rotation-invariant: test it first
                continue
            bx, by = ca * dx + sa * dy, -sa * dx + ca * dy
            bxs[a, k], bys[a, k] = bx, by
            rel = yaw[k] - uyaw[a]
            cr, sr = math.cos(rel), math.sin(rel)
            ext = TAG_HALF * (abs(cr) + abs(sr))
            if abs(bx) + ext > half_x or abs(by) + ext > half_y:
                continue
            hidden = False
            if ox.shape[0] > 0:
                # the sight lines to the four corners (or the centre); the loop over each
                # point's grid cell is inline, as a call passing arrays costs more
                cw, sw = math.cos(yaw[k]), math.sin(yaw[k])
                for q in range(4 if corners else 1):
                    if corners:
                        lx = TAG_HALF if q == 0 or q == 3 else -TAG_HALF
                        ly = TAG_HALF if q < 2 else -TAG_HALF
                        tx = pos[k, 0] + cw * lx - sw * ly
                        ty = pos[k, 1] + sw * lx + cw * ly
                    else:
                        tx, ty = pos[k, 0], pos[k, 1]
                    slanted, sx, sy, run = _sight_line(tx, ty, ux, uy, d)
                    c = grid_cell(tx, ty, x0, y0, nx, ny, cell) if slanted else -1
                    if c < 0:
                        continue
                    for g in range(start[c], start[c + 1]):
                        m = items[g]
                        if _segment_hits_box(tx, ty, sx, sy, run, ox[m], oy[m], oc[m], os_[m],
                                             half):
                            hidden = True
                            break
                    if hidden:
                        break
            if not hidden:
                seen[a, k] = True
                counts[a] += 1


def detect_all(camera: Camera, upos: np.ndarray, uyaw: np.ndarray, uz: np.ndarray,
               pos: np.ndarray, yaw: np.ndarray, obstacles: ObstacleIndex | None = None,
               live: np.ndarray | None = None, corners: bool = True):
    """Tag detection of every UAV against every robot in one compiled call.

    Parameters
    ----------
    camera : Camera
        The camera type, shared by all UAVs given.
    upos, uyaw, uz : numpy.ndarray
        UAV planar positions (M, 2), yaws (M,) and body altitudes (M,).
    pos, yaw : numpy.ndarray
        Robot positions (N, 2) and yaws (N,).
    obstacles : ObstacleIndex, optional
        Boxes that may occlude tags; None means no occlusion test.
    live : numpy.ndarray of bool, optional
        UAVs whose camera works (all by default); dead UAVs see nothing.
    corners : bool
        Test the sight lines to the four tag corners, as the original does (any hidden
        corner hides the tag); False tests the tag centre only, like :func:`detect`.

    Returns
    -------
    seen : numpy.ndarray of bool, shape (M, N)
        Whether UAV a detects robot k.
    bx, by : numpy.ndarray, shape (M, N)
        Robot offsets in each UAV's body frame (m); meaningful where ``seen``.

    See Also
    --------
    TagDetector : the same with reused buffers, for per-tick use.

    Examples
    --------
    >>> seen, bx, by = detect_all(BEACON_CAMERA, np.zeros((1, 2)), np.zeros(1),
    ...                           np.array([0.3]), np.array([[0.5, 0.0], [1.2, 0.0]]),
    ...                           np.zeros(2))
    >>> seen.tolist()
    [[True, False]]
    """
    m, n = len(uyaw), len(yaw)
    seen = np.zeros((m, n), dtype=np.bool_)
    bx, by = np.zeros((m, n)), np.zeros((m, n))
    if m and n:
        ob = _NO_OBSTACLES if obstacles is None else obstacles.args()
        failed = _dead(m, live)
        _detect_all(float(camera.focal), float(camera.near), float(camera.far), _f64(upos),
                    _f64(uyaw), _f64(uz), camera.mount + TAG_Z, failed, _f64(pos), _f64(yaw),
                    bool(corners), *ob, HALF, seen, bx, by, np.zeros(m, dtype=np.int64))
    return seen, bx, by


class TagDetector:
    """:func:`detect_all` for a fixed number of UAVs and robots, with reused buffers.

    Calling it returns ``(seen, bx, by, counts)``, where ``counts[a]`` is the number of
    tags UAV a detects. The arrays are overwritten by the next call: copy what must
    outlive the tick.

    Parameters
    ----------
    camera : Camera
        The camera type shared by the UAVs.
    n_uavs, n_robots : int
        The array sizes every call must match.
    obstacles : ObstacleIndex, optional
        Boxes that may occlude tags; None means no occlusion test.
    corners : bool, default True
        Test the sight lines to the four tag corners (the original), else the centre.

    Examples
    --------
    >>> det = TagDetector(BEACON_CAMERA, 1, 2)
    >>> seen, bx, by, counts = det(np.zeros((1, 2)), np.zeros(1), np.array([0.3]),
    ...                            np.array([[0.5, 0.0], [0.0, -0.5]]), np.zeros(2))
    >>> counts.tolist(), by[0].tolist()
    ([2], [0.0, -0.5])
    """

    def __init__(self, camera: Camera, n_uavs: int, n_robots: int,
                 obstacles: ObstacleIndex | None = None, corners: bool = True):
        self.camera = camera
        self.corners = bool(corners)
        self.seen = np.zeros((n_uavs, n_robots), dtype=np.bool_)
        self.bx = np.zeros((n_uavs, n_robots))
        self.by = np.zeros((n_uavs, n_robots))
        self.counts = np.zeros(n_uavs, dtype=np.int64)
        self._none_failed = np.zeros(n_uavs, dtype=np.bool_)
        self._ob = _NO_OBSTACLES if obstacles is None else obstacles.args()
        self._cam = (float(camera.focal), float(camera.near), float(camera.far))
        self._offset = camera.mount + TAG_Z
        self._flat = None  # the flat buffers of sightings(), made at its first call

    def __call__(self, upos: np.ndarray, uyaw: np.ndarray, uz: np.ndarray, pos: np.ndarray,
                 yaw: np.ndarray, live: np.ndarray | None = None):
        """Detect; returns ``(seen, bx, by, counts)`` (buffers reused on the next call).

        Parameters
        ----------
        upos, uyaw, uz, pos, yaw : numpy.ndarray
            As for :func:`detect_all`, sized as the detector.
        live : numpy.ndarray of bool, optional
            UAVs whose camera works (all by default).

        Returns
        -------
        seen, bx, by, counts : numpy.ndarray
            As for :func:`detect_all`, plus the number of tags each UAV sees.
        """
        failed = self._none_failed if live is None else _dead(len(self.counts), live)
        return self._run((*self._cam, _f64(upos), _f64(uyaw), _f64(uz), self._offset, failed,
                          _f64(pos), _f64(yaw), self.corners, *self._ob, HALF, self.seen,
                          self.bx, self.by, self.counts))

    def bind(self, upos: np.ndarray, uyaw: np.ndarray, uz: np.ndarray, pos: np.ndarray,
             yaw: np.ndarray, failed: np.ndarray):
        """A function of no arguments that detects with these arrays as they are when it
        is called (the world's arrays, changed in place): the per-tick form.

        ``failed[a]`` marks a UAV whose camera is dead. The arrays must be float64 (bool
        for ``failed``) and C-contiguous.

        Parameters
        ----------
        upos, uyaw, uz, pos, yaw : numpy.ndarray
            As for :func:`detect_all`; read at each call, never copied.
        failed : numpy.ndarray of bool, shape (M,)
            Dead cameras.

        Returns
        -------
        callable
            ``detect()`` returning ``(seen, bx, by, counts)`` as :meth:`__call__` does.

        Examples
        --------
        >>> upos, pos = np.zeros((1, 2)), np.array([[0.5, 0.0]])
        >>> detect = TagDetector(BEACON_CAMERA, 1, 1).bind(
        ...     upos, np.zeros(1), np.array([0.3]), pos, np.zeros(1), np.zeros(1, bool))
        >>> detect()[3].tolist()
        [1]
        >>> pos[0, 0] = 1.5; detect()[3].tolist()
        [0]
        """
        args = (*self._cam, upos, uyaw, uz, self._offset, failed, pos, yaw, self.corners,
                *self._ob, HALF, self.seen, self.bx, self.by, self.counts)
        return lambda: self._run(args)

    def sightings(self, uyaw: np.ndarray, yaw: np.ndarray):
        """The detections of the last call as flat lists, UAV by UAV (one compiled pass).

        Parameters
        ----------
        uyaw, yaw : numpy.ndarray
            The UAV and robot yaws of that call (radians).

        Returns
        -------
        robots : list of int
            The robot index of each detection: UAV 0's in robot order, then UAV 1's, ...
        bx, by : list of float
            The robot's offset in the UAV's body frame (m).
        rel_yaw : list of float
            The robot's yaw less the UAV's (radians).
        counts : list of int
            Detections per UAV (the lists' runs).

        Examples
        --------
        >>> det = TagDetector(BEACON_CAMERA, 2, 2)
        >>> _ = det(np.array([[0.0, 0.0], [1.0, 0.0]]), np.zeros(2), np.full(2, 0.3),
        ...         np.array([[0.5, 0.0], [1.2, 0.0]]), np.array([0.0, 0.5]))
        >>> ks, bx, by, rel, counts = det.sightings(np.zeros(2), np.array([0.0, 0.5]))
        >>> ks, [round(x, 2) for x in bx], rel, counts
        ([0, 0, 1], [0.5, -0.5, 0.2], [0.0, 0.0, 0.5], [1, 2])
        """
        if self._flat is None:
            size = self.seen.size
            self._flat = (np.zeros(size, dtype=np.int64), np.zeros(size), np.zeros(size),
                          np.zeros(size))
        ks, xs, ys, rs = self._flat
        j = _compact(self.seen, self.bx, self.by, _f64(uyaw), _f64(yaw), ks, xs, ys, rs,
                     self.counts)
        return (ks[:j].tolist(), xs[:j].tolist(), ys[:j].tolist(), rs[:j].tolist(),
                self.counts.tolist())

    def _run(self, args):
        if self.seen.size:
            _detect_all(*args)
        else:
            self.seen[:] = False
            self.counts[:] = 0
        return self.seen, self.bx, self.by, self.counts


@kernel
def _compact(seen, bx, by, uyaw, yaw, ks, xs, ys, rs, counts):
    """The detections of ``seen`` into flat arrays, UAV by UAV; returns how many."""
    m, n = seen.shape
    j = 0
    for a in range(m):
        c = 0
        for k in range(n):
            if seen[a, k]:
                ks[j], xs[j], ys[j], rs[j] = k, bx[a, k], by[a, k], yaw[k] - uyaw[a]
                j += 1
                c += 1
        counts[a] = c
    return j


def _dead(m: int, live) -> np.ndarray:
    """Failed-camera flags of ``m`` UAVs from their ``live`` flags (None: all live)."""
    if live is None:
        return np.zeros(m, dtype=np.bool_)
    return ~np.asarray(live, dtype=np.bool_)


def _f64(a: np.ndarray) -> np.ndarray:
    """``a`` as a C-contiguous float64 array, without a copy when it already is one."""
    if a.dtype == np.float64 and a.flags.c_contiguous:
        return a
    return np.ascontiguousarray(a, dtype=np.float64)


_NO_F = np.zeros(0)
_NO_I = np.zeros(0, dtype=np.int64)
_NO_START = np.zeros(1, dtype=np.int64)
_NO_OBSTACLES = (_NO_F, _NO_F, _NO_F, _NO_F, 0.0, 0.0, 0, 0, 1.0, _NO_START, _NO_I)
