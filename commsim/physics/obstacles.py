"""Obstacle layouts: load and save the reference CSV format, and generate new ones.

An obstacle is a static 4 x 4 cm square box with a yaw (reference 3.1). Layout files have
no header and one row ``x, y, qw, qx, qy, qz`` per obstacle (reference 3.3).

The generator follows the rules the study describes (reference 3.5); its one free
constant, what counts as "very close", is derived from the geometry rather than fitted:
two draws are snapped side by side when the boxes could touch or overlap for some yaws,
i.e. when their centre distance is below two half-diagonals (sqrt(2) x 4 cm = 5.7 cm).
The number of pairs this produces (about 7.5 per 100 obstacles) is an independent check
against the shipped layouts (7 to 8 pairs, reference 3.4).
"""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from commsim.atomic import write_text
from commsim.config.errors import ConfigError, LayoutError
from commsim.config.scenario import read_text

__all__ = ["CLUSTER_BUFFER", "EDGE_BUFFER", "HALF", "SIDE", "SNAP_DISTANCE", "UNIT_TOLERANCE",
           "Layout", "cheb_far", "check_on_field", "generate_layout", "load_layout",
           "most_obstacles", "save_layout", "shipped_layout"]

SIDE = 0.04
"""Obstacle box side (m)."""
HALF = SIDE / 2
"""Half the box side (m)."""
EDGE_BUFFER = 0.18
"""Obstacle centres stay this far inside the field edge (m)."""
CLUSTER_BUFFER = 0.20
"""Obstacles in different clusters are at least this far apart along one axis (m)."""
SNAP_DISTANCE = SIDE * math.sqrt(2)
"""Centre distance below which a new obstacle joins a cluster: the boxes could overlap."""
UNIT_TOLERANCE = 0.01
"""A layout's quaternions must have unit length within this (the shipped files: 1e-6)."""
DRAW_BLOCK = 256
"""Draws (three uniforms each) :func:`generate_layout` takes from its stream at a time."""


@dataclass
class Layout:
    """Obstacle centres ``xy`` (n, 2) in metres and yaws (n,) in radians."""

    xy: np.ndarray
    """Obstacle centres, shape (n, 2), in metres."""
    yaw: np.ndarray
    """Obstacle yaws, shape (n,), in radians."""
    cluster: np.ndarray | None = None
    """Cluster index of each obstacle (generated layouts only)."""
    lines: np.ndarray | None = None
    """Line of each obstacle in its file (loaded layouts only), for error messages."""

    def __len__(self) -> int:
        return len(self.yaw)

    def corners(self) -> np.ndarray:
        """Corner points (n, 4, 2) of every box, counter-clockwise.

        Returns
        -------
        numpy.ndarray, shape (n, 4, 2)
            World coordinates (m), starting at the box's local (+x, +y) corner.

        Examples
        --------
        >>> Layout(np.array([[1.0, 0.0]]), np.zeros(1)).corners()[0].tolist()
        [[1.02, 0.02], [0.98, 0.02], [0.98, -0.02], [1.02, -0.02]]
        """
        c, s = np.cos(self.yaw), np.sin(self.yaw)
        local = np.array([[HALF, HALF], [-HALF, HALF], [-HALF, -HALF], [HALF, -HALF]])
        rx = local[None, :, 0] * c[:, None] - local[None, :, 1] * s[:, None]
        ry = local[None, :, 0] * s[:, None] + local[None, :, 1] * c[:, None]
        return np.stack([rx + self.xy[:, None, 0], ry + self.xy[:, None, 1]], axis=-1)

    def polygon(self):
        """The union of all boxes as a shapely geometry (for validation and drawing).

        Returns
        -------
        shapely.geometry.base.BaseGeometry
            A Polygon, a MultiPolygon, or an empty geometry for no obstacles.
        """
        from shapely.geometry import Polygon
        from shapely.ops import unary_union

        return unary_union([Polygon(c) for c in self.corners()])


def _yaw_from_quaternion(qw, qx, qy, qz):
    # Yaw of a (nearly upright) quaternion; tilt <= 1.2 deg in the shipped files.
    return np.arctan2(2 * (qw * qz + qx * qy), 1 - 2 * (qy * qy + qz * qz))


def load_layout(path: str | Path, field_name: str = "layout", field=None) -> Layout:
    """Read a layout CSV: no header, six numbers per row (x, y, qw, qx, qy, qz).

    Parameters
    ----------
    path : str or Path
        The CSV file (UTF-8).
    field_name : str
        The input field named in errors.
    field : Field, optional
        If given, every obstacle centre must lie on it.

    Returns
    -------
    Layout
        Centres and yaws rounded through float32 as the original parses them, the yaw
        taken from each quaternion, and the file line of each obstacle.

    Raises
    ------
    LayoutError
        Naming the file and line: a row that is not six finite numbers, a quaternion
        that is not of unit length, an obstacle off the field, no obstacle at all, or a
        file that cannot be read or is not UTF-8.

    Examples
    --------
    >>> from commsim.physics.obstacles import shipped_layout
    >>> len(load_layout(shipped_layout("a")))
    100
    """
    path = Path(path)
    try:
        text = read_text(path, "layout CSV")
    except ConfigError as exc:
        raise LayoutError(field_name, f"{exc.field}: {exc.message}") from None
    rows, lines = [], []
    for lineno, row in enumerate(csv.reader(io.StringIO(text)), start=1):
        if not row or all(not c.strip() for c in row):
            continue
        if len(row) != 6:
            raise LayoutError(field_name,
                              f"{path}:{lineno}: expected 6 columns (x, y, qw, qx, qy, qz), "
                              f"got {len(row)}")
        try:
            vals = [float(c) for c in row]
        except ValueError:
            raise LayoutError(field_name, f"{path}:{lineno}: not a number in {row}") from None
        if not all(math.isfinite(v) for v in vals):
            raise LayoutError(field_name, f"{path}:{lineno}: non-finite value")
        norm = math.sqrt(sum(v * v for v in vals[2:]))
        if abs(norm - 1.0) > UNIT_TOLERANCE:
            raise LayoutError(field_name, f"{path}:{lineno}: the quaternion (qw, qx, qy, qz) = "
                                          f"({', '.join(f'{v:g}' for v in vals[2:])}) must have "
                                          f"unit length (its length is {norm:g})")
        rows.append(vals)
        lines.append(lineno)
    if not rows:
        raise LayoutError(field_name, f"{path}: no obstacles")
    a = np.array(rows, dtype=np.float64)
    # The original parses with float32 (stof); mirror that rounding.
    with np.errstate(over="ignore"):
        a = a.astype(np.float32).astype(np.float64)
    layout = Layout(xy=a[:, :2].copy(),
                    yaw=_yaw_from_quaternion(a[:, 2], a[:, 3], a[:, 4], a[:, 5]),
                    lines=np.array(lines))
    if field is not None:
        check_on_field(layout, field, f"{field_name}", str(path))
    return layout


def check_on_field(layout: Layout, field, field_name: str = "layout",
                   source: str = "layout") -> None:
    """Every obstacle centre must lie on ``field`` (edges included).

    Parameters
    ----------
    layout : Layout
        The obstacles.
    field : Field
        The field they must lie on.
    field_name : str, default ``"layout"``
        The input field named in the error.
    source : str, default ``"layout"``
        The file name shown before the line number.

    Raises
    ------
    LayoutError
        Naming ``source`` and the line (or index) of the first obstacle off the field.
    """
    x, y = layout.xy[:, 0], layout.xy[:, 1]
    off = np.flatnonzero(~((np.abs(x) <= field.half_w) & (np.abs(y) <= field.half_h)))
    if len(off):
        k = int(off[0])
        where = f"{source}:{layout.lines[k]}" if layout.lines is not None else \
            f"{source}: obstacle {k}"
        raise LayoutError(field_name, f"{where}: obstacle at ({x[k]:g}, {y[k]:g}) is outside "
                                      f"the {field.width:g} x {field.height:g} m field"
                                      + (f" ({len(off)} obstacles are)" if len(off) > 1 else ""))


def save_layout(layout: Layout, path: str | Path) -> None:
    """Write a layout in the reference format (atomically), runnable by the original.

    Parameters
    ----------
    layout : Layout
        The obstacles; each yaw becomes a rotation about z (8 decimals).
    path : str or Path
        The CSV file to write or replace.

    Raises
    ------
    OSError
        If the file cannot be written (nothing is left half-written).
    """
    path = Path(path)
    lines = []
    for (x, y), yaw in zip(layout.xy, layout.yaw, strict=True):
        qw, qz = math.cos(yaw / 2), math.sin(yaw / 2)
        lines.append(f"{x:.8f},{y:.8f},{qw:.8f},0.00000000,0.00000000,{qz:.8f}\n")
    write_text(path, "".join(lines))


def shipped_layout(name: str) -> Path:
    """Path of one of the original's shipped 100-obstacle layouts: a, hybrid, centralized.

    Parameters
    ----------
    name : str
        ``"a"``, ``"hybrid"`` or ``"centralized"``.

    Returns
    -------
    pathlib.Path
        The package's CSV file (not checked for existence).

    Examples
    --------
    >>> shipped_layout("hybrid").name
    'original_100_hybrid.csv'
    """
    return Path(__file__).parent / "layouts" / f"original_100_{name}.csv"


def cheb_far(a: np.ndarray, b: np.ndarray, buffer: float = CLUSTER_BUFFER) -> bool:
    """True when every point of ``a`` is at least ``buffer`` from every point of ``b``
    along at least one axis (the study's inter-cluster rule).

    Parameters
    ----------
    a, b : numpy.ndarray, shape (n, 2) and (m, 2)
        Point sets (m).
    buffer : float, default :data:`CLUSTER_BUFFER`
        The Chebyshev distance required (m).

    Returns
    -------
    bool
        Whether every pair is at Chebyshev distance >= ``buffer``.

    Examples
    --------
    >>> cheb_far(np.array([[0.0, 0.0]]), np.array([[0.1, 0.25]]))
    True
    """
    d = np.abs(a[:, None, :] - b[None, :, :])
    return bool(np.all(d.max(axis=-1) >= buffer))


def generate_layout(n: int, rng: np.random.Generator, half_w: float = 2.0, half_h: float = 2.0,
                    cluster_max: int = 2, max_attempts: int = 200_000) -> Layout:
    """Generate ``n`` obstacles with the study's rules (reference 3.5).

    Centres are drawn uniformly in the field shrunk by the 0.18 m edge buffer, yaws
    uniformly. A draw within :data:`SNAP_DISTANCE` of an obstacle whose cluster has room
    is snapped side by side to it (same yaw, touching along the box axis nearest to the
    draw). Any draw that would put obstacles of different clusters closer than 0.20 m on
    both axes, or a snapped box past the edge buffer, is redrawn.

    Parameters
    ----------
    n : int
        Number of obstacles (>= 0).
    rng : numpy.random.Generator
        The trial's ``"layout"`` stream, used for nothing else: the numbers are those of
        one ``rng.uniform`` per coordinate, but taken in blocks of :data:`DRAW_BLOCK`
        draws, so the stream ends further on than the draws used.
    half_w, half_h : float, default 2.0
        Half width and half height of the field (m).
    cluster_max : int, default 2
        Largest cluster (``Scenario.cluster_max``).
    max_attempts : int, default 200000
        Draws allowed before giving up.

    Returns
    -------
    Layout
        With ``cluster`` set, in placement order.

    Raises
    ------
    LayoutError
        Naming ``obstacles``: when the field is too small for the edge buffer, when
        ``n`` exceeds :func:`most_obstacles`, or when ``n`` obstacles cannot be placed
        within ``max_attempts`` draws.

    Examples
    --------
    >>> lay = generate_layout(10, np.random.default_rng(1))
    >>> len(lay), bool(np.all(np.abs(lay.xy) <= 2.0 - EDGE_BUFFER))
    (10, True)
    """
    if n == 0:
        return Layout(np.zeros((0, 2)), np.zeros(0), np.zeros(0, dtype=np.int64))
    lim_x, lim_y = half_w - EDGE_BUFFER, half_h - EDGE_BUFFER
    if lim_x <= 0 or lim_y <= 0:
        raise LayoutError("obstacles", "field too small for the 0.18 m edge buffer")
    most = most_obstacles(half_w, half_h, cluster_max)
    if n > most:
        raise LayoutError("obstacles", f"cannot place {n} obstacles on a {2 * half_w:g} x "
                                       f"{2 * half_h:g} m field: with clusters of at most "
                                       f"{cluster_max} at least {CLUSTER_BUFFER:g} m apart "
                                       f"and the {EDGE_BUFFER:g} m edge buffer, at most "
                                       f"{most} fit")
    # Spatial hash of placed obstacles, bucket side = CLUSTER_BUFFER.
    buckets: dict[tuple[int, int], list[int]] = {}
    xy: list[tuple[float, float]] = []
    yaw: list[float] = []
    cluster: list[int] = []
    members: list[list[int]] = []

    def key(x, y):
        return int(math.floor(x / CLUSTER_BUFFER)), int(math.floor(y / CLUSTER_BUFFER))

    def near(x, y) -> list[int]:
        kx, ky = key(x, y)
        out: list[int] = []
        for dx in (-1, 0, 1):
            for dy in (-1, 0, 1):
                got = buckets.get((kx + dx, ky + dy))
                if got:
                    out.extend(got)
        return out

    def conflicts(x, y, own_cluster, around=None):
        for k in near(x, y) if around is None else around:
            if cluster[k] == own_cluster:
                continue
            if abs(xy[k][0] - x) < CLUSTER_BUFFER and abs(xy[k][1] - y) < CLUSTER_BUFFER:
                return True
        return False

    def add(x, y, t, c):
        k = len(xy)
        xy.append((x, y))
        yaw.append(t)
        cluster.append(c)
        members[c].append(k)
        buckets.setdefault(key(x, y), []).append(k)

    # Each draw is three uniforms (x, y, yaw), taken from blocks of the stream: the same
    # numbers, in the same order, as rng.uniform(low, high) one at a time gives
    # (low + (high - low) * u), at a fraction of the per-call cost.
    block, used = [], 0
    attempts = 0
    while len(xy) < n:
        attempts += 1
        if attempts > max_attempts:
            raise LayoutError("obstacles",
                              f"cannot place {n} obstacles on a {2 * half_w:g} x {2 * half_h:g} m "
                              f"field with 0.20 m cluster and 0.18 m edge buffers "
                              f"(placed {len(xy)} in {max_attempts} draws)")
        if used == len(block):
            block, used = rng.random(3 * DRAW_BLOCK).tolist(), 0
        ux, uy, ut = block[used], block[used + 1], block[used + 2]
        used += 3
        x = -lim_x + (lim_x - -lim_x) * ux
        y = -lim_y + (lim_y - -lim_y) * uy
        t = 0.0 + (2 * math.pi - 0.0) * ut
        around = near(x, y)
        close = [k for k in around if math.hypot(xy[k][0] - x, xy[k][1] - y) < SNAP_DISTANCE]
        if close:
            k = min(close, key=lambda m: math.hypot(xy[m][0] - x, xy[m][1] - y))
            c = cluster[k]
            if len(members[c]) >= cluster_max:
                continue
            spot = _snap(k, x, y, xy, yaw, members[c])
            if spot is None:
                continue
            sx, sy = spot
            if abs(sx) > lim_x or abs(sy) > lim_y or conflicts(sx, sy, c):
                continue
            add(sx, sy, yaw[k], c)
        else:
            if conflicts(x, y, -1, around):
                continue
            members.append([])
            add(x, y, t, len(members) - 1)
    return Layout(np.array(xy), np.array(yaw), np.array(cluster, dtype=np.int64))


def most_obstacles(half_w: float, half_h: float, cluster_max: int) -> int:
    """An upper bound of the obstacles :func:`generate_layout` can place on a field.

    Parameters
    ----------
    half_w, half_h : float
        Half width and half height of the field (m).
    cluster_max : int
        Largest cluster.

    Returns
    -------
    int
        ``cluster_max`` times the number of 0.20 m-spaced points that fit in the field
        shrunk by the edge buffer.

    Obstacles of different clusters are at least :data:`CLUSTER_BUFFER` apart along one
    axis, so the clusters' first obstacles are points of the buffered field at pairwise
    Chebyshev distance >= 0.20 m: at most one per 0.20 m square.

    Examples
    --------
    >>> most_obstacles(2.0, 2.0, 2)
    722
    """
    lim_x, lim_y = half_w - EDGE_BUFFER, half_h - EDGE_BUFFER
    per_axis = [math.floor(2 * lim / CLUSTER_BUFFER + 1e-9) + 1 for lim in (lim_x, lim_y)]
    return cluster_max * per_axis[0] * per_axis[1]


def _snap(k, x, y, xy, yaw, cluster_members):
    """Free spot touching box ``k`` on the side facing (x, y), or None."""
    cx, cy = xy[k]
    c, s = math.cos(yaw[k]), math.sin(yaw[k])
    lx, ly = c * (x - cx) + s * (y - cy), -s * (x - cx) + c * (y - cy)
    sides = sorted([(1, 0), (-1, 0), (0, 1), (0, -1)], key=lambda d: -(d[0] * lx + d[1] * ly))
    for ax, ay in sides:
        px = cx + SIDE * (ax * c - ay * s)
        py = cy + SIDE * (ax * s + ay * c)
        if all(math.hypot(xy[m][0] - px, xy[m][1] - py) > SIDE * 0.99 for m in cluster_members):
            return px, py
    return None
