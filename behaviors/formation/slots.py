"""Slot geometry of both formations (reference 5.3.3, 5.4, 9).

Where the line abreast sits, how many lanes the field needs, how a formation wider than
the field becomes several ranks, and which robot gets which slot. Distances in metres,
camera quantities in image pixels along the UAV body axes.
"""

from __future__ import annotations

import math

import numpy as np

from commsim.physics.field import CELL, Field

__all__ = [
    "CENTRALIZED_SLOTS_PX_8", "SLOT_SPACING", "as_rows", "assign_by_columns",
    "assign_nearest_first", "columns_across", "detour", "formation_slots_px", "formation_width",
    "lane_centres", "line_abreast_offsets", "line_abreast_px", "rank_sizes", "slot_world",
    "start_box",
]

# Slot geometry (reference 5.4, 9)
CENTRALIZED_SLOTS_PX_8 = (9.0, -9.0, 25.0, -25.0, 42.0, -42.0, 60.0, -60.0)
"""Body-y slot offsets (px) of the 8-robot centralized gene, in branch order (ref. 5.4)."""
SLOT_SPACING = CELL
"""Generic slot spacing: one grid cell (reference 9)."""

def as_rows(a):
    """A sequence as a list (arrays through ``tolist``, lists as they are).

    Parameters
    ----------
    a : numpy.ndarray or sequence
        Rows of coordinates, e.g. (k, 2) pixels.

    Returns
    -------
    list or sequence
        ``a.tolist()`` for an array (nested Python lists), else ``a`` itself, not copied.

    Examples
    --------
    >>> as_rows(np.array([[1, 2]])), as_rows([(1, 2)])
    ([[1, 2]], [(1, 2)])
    """
    return a.tolist() if isinstance(a, np.ndarray) else a


def formation_width(n: int, field_width: float, spacing: float = SLOT_SPACING) -> float:
    """Width of a line abreast of ``n`` robots: n x one cell, capped at the field width.

    Parameters
    ----------
    n : int
        Robots in the line.
    field_width : float
        Field width (m).
    spacing : float, default SLOT_SPACING
        Slot spacing (m); one grid cell, 0.25 m.

    Returns
    -------
    float
        ``min(n * spacing, field_width)``, in metres.

    Examples
    --------
    >>> formation_width(8, 4.0), formation_width(16, 4.0), formation_width(32, 4.0)
    (2.0, 4.0, 4.0)
    """
    return min(n * spacing, field_width)


def lane_centres(n: int, fld: Field) -> np.ndarray:
    """x of the brain in each lane, east-most first; the last lane is clamped to the field.

    Parameters
    ----------
    n : int
        Robots in the formation (sets the lane width, :func:`formation_width`).
    fld : Field
        The field.

    Returns
    -------
    numpy.ndarray
        (passes,) world x (m) of each lane centre, one per pass of the sweep,
        ``ceil(field width / formation width)`` of them.

    Examples
    --------
    >>> lane_centres(8, Field()).tolist(), lane_centres(4, Field()).tolist()
    ([1.0, -1.0], [1.5, 0.5, -0.5, -1.5])
    >>> lane_centres(16, Field()).tolist()
    [0.0]
    """
    w = formation_width(n, fld.width)
    passes = math.ceil(fld.width / w - 1e-9)
    first = fld.half_w - w / 2
    last = -fld.half_w + w / 2
    return np.array([max(first - i * w, last) for i in range(passes)])

def line_abreast_offsets(n: int, spacing: float) -> np.ndarray:
    """Body-y offsets (m) of ``n`` slots centred on the parent, in gene branch order.

    The order alternates +, - from the inside out, as the original's gene (+9, -9, +25,
    ...); an odd ``n`` puts the centre slot first.

    Parameters
    ----------
    n : int
        Slots in the line.
    spacing : float
        Distance (m) between neighbouring slots.

    Returns
    -------
    numpy.ndarray
        (n,) body-y offsets in metres.

    Examples
    --------
    >>> line_abreast_offsets(4, 0.25).tolist()
    [0.125, -0.125, 0.375, -0.375]
    """
    half = (n - 1) / 2
    offs = sorted(((k - half) * spacing for k in range(n)), key=lambda o: (abs(o), -o))
    return np.array(offs)


def line_abreast_px(n: int, field_width: float, metres_per_px: float,
                    original_8: tuple[float, ...] | None = CENTRALIZED_SLOTS_PX_8) -> np.ndarray:
    """Body-y slot offsets (px) of an ``n``-robot line abreast, gene branch order.

    For ``n == len(original_8)`` (and a field of 4 m) the original gene's pixel table is
    used; otherwise slots sit at cell spacing (capped so the line fits the field).

    Parameters
    ----------
    n : int
        Robots in the line.
    field_width : float
        Field width (m).
    metres_per_px : float
        Ground distance of one image pixel at the parent's altitude (m/px).
    original_8 : tuple of float or None, default CENTRALIZED_SLOTS_PX_8
        The original gene's pixel table, used as is when ``n`` matches its length on the
        4 m field; ``None`` always computes the slots.

    Returns
    -------
    numpy.ndarray
        (n,) body-y offsets in pixels.

    Examples
    --------
    >>> line_abreast_px(8, 4.0, 0.014845)[:2].tolist()
    [9.0, -9.0]
    >>> [round(float(v), 2) for v in line_abreast_px(4, 4.0, 0.014845)[:2]]
    [8.42, -8.42]
    """
    if original_8 is not None and n == len(original_8) and abs(field_width - 4.0) < 1e-9:
        return np.array(original_8, dtype=float)
    spacing = formation_width(n, field_width) / n
    return line_abreast_offsets(n, spacing) / metres_per_px


def columns_across(field_width: float, spacing: float = SLOT_SPACING) -> int:
    """Slots of one cell that fit side by side across the field: floor(width / cell).

    Parameters
    ----------
    field_width : float
        Field width (m).
    spacing : float, default SLOT_SPACING
        Slot spacing (m).

    Returns
    -------
    int
        At least 1.

    Examples
    --------
    >>> columns_across(4.0), columns_across(11.5), columns_across(32.0)
    (16, 46, 128)
    """
    return max(1, math.floor(field_width / spacing + 1e-9))


def rank_sizes(n: int, field_width: float, spacing: float = SLOT_SPACING) -> list[int]:
    """Robots in each rank (row of line abreast) of an ``n``-robot formation, front first.

    One rank while the line abreast fits the field (n x cell <= width). Beyond, the line
    would have to squeeze below one cell, so the formation becomes several ranks one
    cell apart along the travel direction: every rank but the last holds one robot per
    column across the whole field width, the last holds the rest (reference 9, derived).

    Parameters
    ----------
    n : int
        Robots in the formation.
    field_width : float
        Field width (m).
    spacing : float, default SLOT_SPACING
        Slot spacing (m).

    Returns
    -------
    list of int
        Robots per rank, front rank first; they sum to ``n``.

    Examples
    --------
    >>> rank_sizes(8, 4.0), rank_sizes(16, 4.0), rank_sizes(40, 4.0)
    ([8], [16], [16, 16, 8])
    >>> rank_sizes(64, 11.5), rank_sizes(512, 32.0)
    ([46, 18], [128, 128, 128, 128])
    """
    cols = columns_across(field_width, spacing)
    if n <= cols:
        return [n]
    full, rest = divmod(n, cols)
    return [cols] * full + ([rest] if rest else [])


def formation_slots_px(n: int, field_width: float, metres_per_px: float,
                       original_8: tuple[float, ...] | None = CENTRALIZED_SLOTS_PX_8,
                       rank_gap: float = SLOT_SPACING) -> np.ndarray:
    """(n, 2) body (x, y) slot offsets (px) of an ``n``-robot formation, in branch order.

    A single rank is :func:`line_abreast_px` at body x = 0 (so 8 robots on the 4 m field
    keep the gene's table). Several ranks (:func:`rank_sizes`): the front rank is a line
    abreast of one robot per column across the field, at body x = 0; rank r sits
    ``r x rank_gap`` behind it along body -x (the first pass's travel is body +x, and a
    multi-rank formation is as wide as the field, so it makes a single pass and never
    reverses). A partial last rank of m robots takes m columns spread evenly across the
    field (column floor((i + 1/2) C / m) of C), so that slots are about as dense
    everywhere as the robots scattered in the start band, and the nearest-first
    assignment does not send robots across the field. Slots are ordered front rank
    first, each rank in gene order (inside out, + before -).

    Parameters
    ----------
    n : int
        Robots in the formation.
    field_width : float
        Field width (m).
    metres_per_px : float
        Ground distance of one image pixel at the parent's altitude (m/px).
    original_8 : tuple of float or None, default CENTRALIZED_SLOTS_PX_8
        Passed to :func:`line_abreast_px` for a single rank.
    rank_gap : float, default SLOT_SPACING
        Distance (m) between ranks along the travel direction.

    Returns
    -------
    numpy.ndarray
        (n, 2) body (x, y) offsets in pixels.

    Examples
    --------
    >>> formation_slots_px(8, 4.0, 0.014845)[:2].tolist()
    [[0.0, 9.0], [0.0, -9.0]]
    >>> xy = formation_slots_px(40, 4.0, 0.25)
    >>> xy.shape, sorted(set(xy[:, 0].tolist()))
    ((40, 2), [-2.0, -1.0, 0.0])
    """
    sizes = rank_sizes(n, field_width)
    if len(sizes) == 1:
        by = line_abreast_px(n, field_width, metres_per_px, original_8)
        return np.column_stack([np.zeros_like(by), by])
    cols = sizes[0]
    spacing = field_width / cols
    half = (cols - 1) / 2
    rows = []
    for r, m in enumerate(sizes):
        picked = range(cols) if m == cols else (math.floor((i + 0.5) * cols / m)
                                                for i in range(m))
        offs = sorted(((j - half) * spacing for j in picked), key=lambda o: (abs(o), -o))
        rows += [(-r * rank_gap / metres_per_px, o / metres_per_px) for o in offs]
    return np.array(rows, dtype=float)


def slot_world(ux: float, uy: float, uyaw: float, slots_px: np.ndarray,
               metres_per_px: float, slots_bx_px: np.ndarray | None = None) -> np.ndarray:
    """World positions of slots given as body offsets (px) of a parent at a pose.

    Parameters
    ----------
    ux, uy : float
        Parent position (m).
    uyaw : float
        Parent heading (radians); body +x points along it.
    slots_px : numpy.ndarray
        (k,) body-y offsets (px).
    metres_per_px : float
        Ground distance of one pixel (m/px).
    slots_bx_px : numpy.ndarray or None, default None
        (k,) body-x offsets (px); ``None`` puts every slot at body x = 0.

    Returns
    -------
    numpy.ndarray
        (k, 2) world (x, y) in metres.

    Examples
    --------
    >>> slot_world(1.0, 0.0, 0.0, np.array([10.0]), 0.01).tolist()
    [[1.0, 0.1]]
    """
    by = np.asarray(slots_px) * metres_per_px
    bx = np.zeros_like(by) if slots_bx_px is None else np.asarray(slots_bx_px) * metres_per_px
    c, s = math.cos(uyaw), math.sin(uyaw)
    return np.column_stack([ux + c * bx - s * by, uy + s * bx + c * by])


def assign_nearest_first(slots_xy: np.ndarray, robots_xy: np.ndarray,
                         free_slots: list[int] | None = None) -> dict[int, int]:
    """Slot index -> robot index, taking slots in branch order, each the nearest free robot.

    Parameters
    ----------
    slots_xy : numpy.ndarray
        (k, 2) slot positions, in the same units and frame as ``robots_xy``.
    robots_xy : numpy.ndarray
        (r, 2) robot positions.
    free_slots : list of int or None, default None
        The slots to fill, in the order to fill them; ``None`` takes all, in index order.

    Returns
    -------
    dict of int to int
        Slot index -> robot index (row of ``robots_xy``). Slots left over when the robots
        run out are absent; ties go to the lower robot index.

    Examples
    --------
    >>> assign_nearest_first(np.array([[0., 0.], [1., 0.]]), np.array([[0.9, 0.], [0.2, 0.]]))
    {0: 1, 1: 0}
    """
    order = range(len(slots_xy)) if free_slots is None else free_slots
    left = list(range(len(robots_xy)))
    out: dict[int, int] = {}
    for s in order:
        if not left:
            break
        d2 = ((robots_xy[left] - slots_xy[s]) ** 2).sum(axis=1)
        out[s] = left.pop(int(np.argmin(d2)))
    return out


def assign_by_columns(slots_px, robots_px) -> list[int]:
    """Slot of each robot for as many robots as slots: columns matched in lateral order.

    Slots and robots are given as body (x, y) pixels. Robots sorted by body y take the
    slots sorted by body y, a column (slots of equal body y, one per rank) at a time, and
    within a column the robot furthest along body +x takes the front rank. In one
    dimension the order-preserving matching minimises the total lateral travel, and no
    robot is left to cross the field to the last free slot, as the gene's nearest-first
    rule does with hundreds of robots (a scaling choice; the reference has 8). O(n log n).

    Parameters
    ----------
    slots_px : numpy.ndarray or sequence of (float, float)
        (k, 2) body (x, y) slot offsets (px).
    robots_px : numpy.ndarray or sequence of (float, float)
        (k, 2) body (x, y) robot positions (px), in the same frame.

    Returns
    -------
    list of int
        Per robot (in the order given), the index of its slot.

    Raises
    ------
    ValueError
        If there are not exactly as many robots as slots.

    Examples
    --------
    >>> assign_by_columns([(0, 1), (-1, 1), (0, -1)], [(0.0, -2.0), (0.5, 0.5), (-3.0, 3.0)])
    [2, 0, 1]
    """
    slots, robots = as_rows(slots_px), as_rows(robots_px)
    if len(slots) != len(robots):
        raise ValueError(f"{len(robots)} robots for {len(slots)} slots")
    s_order = sorted(range(len(slots)), key=lambda i: (slots[i][1], -slots[i][0]))
    r_order = sorted(range(len(robots)), key=lambda k: robots[k][1])
    out = [-1] * len(robots)
    i = 0
    while i < len(s_order):
        j = i
        while j < len(s_order) and slots[s_order[j]][1] == slots[s_order[i]][1]:
            j += 1
        column = sorted(s_order[i:j], key=lambda s: -slots[s][0])
        group = sorted(r_order[i:j], key=lambda k: -robots[k][0])
        for s, k in zip(column, group, strict=True):
            out[k] = s
        i = j
    return out


def start_box(fld: Field, lane_x: float, width: float, y_band: tuple[float, float],
              margin: float = 0.1) -> tuple[float, float, float, float]:
    """Robot start area ``(x0, x1, y0, y1)``: the first lane less a margin, south band.

    For 8 robots on the 4 m field this is x in [0.1, 1.9]; ``y_band`` is measured below
    the south edge (centralized (0.5, 0.0) gives y in [-2.5, -2.0]).

    Parameters
    ----------
    fld : Field
        The field.
    lane_x : float
        Centre x (m) of the first lane.
    width : float
        Lane width (m), clipped to the field.
    y_band : tuple of float
        (far, near) distances (m) below the south edge bounding the band.
    margin : float, default 0.1
        Inset (m) from each side of the lane.

    Returns
    -------
    tuple of float
        ``(x0, x1, y0, y1)`` world bounds in metres.

    Examples
    --------
    >>> start_box(Field(), 1.0, 2.0, (0.5, 0.0))
    (0.1, 1.9, -2.5, -2.0)
    """
    x0 = max(lane_x - width / 2, -fld.half_w) + margin
    x1 = min(lane_x + width / 2, fld.half_w) - margin
    return x0, x1, -fld.half_h - y_band[0], -fld.half_h - y_band[1]


def detour(robot: tuple[float, float], target: tuple[float, float], x_rear: float,
           x_front: float, direction: int, spacing: float = SLOT_SPACING
           ) -> tuple[float, float]:
    """Where a robot more than one slot away along the line heads first: one slot behind
    the formation's rearmost rank, level with its target, so that it passes behind the
    robots already in their slots instead of through them (a scaling choice; robots
    travelling along the line ran into slotted robots and were stopped there for good by
    the traffic rule, docs/model.md, "Formations at any size").

    Parameters
    ----------
    robot, target : tuple of float
        The robot and its target in the parent's body frame (m; x along the travel axis,
        y across it).
    x_rear, x_front : float
        The body x of the parent's rearmost and foremost robot slots (m), for travel along
        +x.
    direction : int
        +1 while the formation travels along body +x, -1 when reversed (then the rear is
        on the +x side).
    spacing : float, default SLOT_SPACING
        The slot pitch (m): one slot along y is near enough to head straight in, and the
        detour runs one pitch behind the rearmost rank.

    Returns
    -------
    tuple of float
        The target itself when the robot is within one pitch of it across the line, else
        the waypoint behind the formation at the target's y.

    Examples
    --------
    >>> detour((0.0, 0.1), (0.0, -0.5), 0.0, 0.0, 1), detour((0.0, 0.1), (0.0, 0.0), 0.0, 0.0, 1)
    ((-0.25, -0.5), (0.0, 0.0))
    >>> detour((0.0, 0.1), (0.0, -0.5), -0.25, 0.0, -1)
    (0.25, -0.5)
    """
    if abs(target[1] - robot[1]) <= spacing:
        return target
    x = x_rear - spacing if direction > 0 else x_front + spacing
    return x, target[1]
