"""Parent side of both formations: drive children to their slots (reference 5.3.4, 5.4).

:class:`SlotDriver` turns a parent's camera sightings of its children into the per-tick
"drive" unit vectors (with the 2 px deadband), the "adjust_left"/"adjust_right"
lane-keeping nudges and the robot-robot traffic rule ("avoid" to the follower, "avoid2"
to the robot ahead). Camera quantities are image pixels measured from the image centre
along the UAV body axes (reference 0).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from commsim.physics.jit import kernel

from .constants import SMALL_N
from .slots import as_rows

__all__ = [
    "ADJUST_PX", "ROBOT_DEADBAND_PX", "TRAFFIC_PX_CENTRALIZED", "TRAFFIC_PX_HYBRID",
    "UAV_DEADBAND_PX", "DriveOrders", "SlotDriver", "any_close_pair", "any_pair_within",
    "close_pairs", "send_drives", "sweep_pairs",
]

# Drive messages (reference 5.3.4, 5.4)
ROBOT_DEADBAND_PX = 2.0
"""A child robot within 2 px of its slot gets a zero vector (reference 5.3.4)."""
UAV_DEADBAND_PX = 1.0
"""A child UAV within 1 px of its slot gets a zero vector (reference 5.3.4)."""
ADJUST_PX = 5.0
"""Slot distance and lateral error beyond which a nudge is sent (reference 5.3.4)."""
TRAFFIC_PX_HYBRID = 24.0
"""Traffic-rule distance in the hybrid's pixels, 8.6 cm (reference 5.3.4)."""
TRAFFIC_PX_CENTRALIZED = 5.7
"""Traffic-rule distance in the centralized UAV's pixels, 8.5 cm (reference 5.4)."""
PLAIN_SWEEP_N = 16
"""Below this many robots the traffic sweep runs as plain Python: the compiled one's
fixed cost (two arrays in, two out, a dispatch) is larger there (measured at 8 robots:
about 3 against 6 microseconds)."""


# ------------------------------------------------------------------------ parent side
@dataclass
class DriveOrders:
    """One tick of a parent's orders to its children (arrays aligned with ``children``)."""

    children: np.ndarray
    vectors: np.ndarray
    """(k, 2) unit or zero vectors to the slot, in each child's own frame."""
    nudge: np.ndarray
    """(k,) +1 adjust_left, -1 adjust_right, 0 none."""
    error_px: np.ndarray
    """(k,) distance to the slot (px)."""


class SlotDriver:
    """Parent-side controller: drive children to slots given in the parent's body pixels.

    Parameters
    ----------
    deadband_px : float
        Zero vector within this distance of the slot (2 px robots, 1 px UAVs).
    adjust_px : float
        Nudge threshold (5 px).
    traffic_px : float
        Robot-robot traffic-rule distance (24 px hybrid, 5.7 px centralized).
    """

    def __init__(self, deadband_px: float = ROBOT_DEADBAND_PX, adjust_px: float = ADJUST_PX,
                 traffic_px: float = TRAFFIC_PX_CENTRALIZED):
        self.deadband_px = deadband_px
        self.adjust_px = adjust_px
        self.traffic_px = traffic_px

    def drive(self, children: np.ndarray, child_px: np.ndarray, child_rel_yaw: np.ndarray,
              slot_px: np.ndarray, direction: int, nudges: bool) -> DriveOrders:
        """Drive vectors and nudges for children at body-pixel positions ``child_px``.

        Parameters
        ----------
        children : numpy.ndarray or list of str
            (k,) child node ids, kept as given in the result.
        child_px : numpy.ndarray or list
            (k, 2) body (x, y) pixels of each child, as the parent's camera sees it.
        child_rel_yaw : numpy.ndarray or list
            (k,) each child's heading relative to the parent's (radians).
        slot_px : numpy.ndarray or list
            (k, 2) body (x, y) pixels of each child's slot.
        direction : int
            +1 while travelling along body +x, -1 when reversed.
        nudges : bool
            Whether lane-keeping nudges may be sent this tick.

        Returns
        -------
        DriveOrders
            Unit vectors to the slot in each child's frame (zero within ``deadband_px``), the
            nudge (+1 adjust_left, -1 adjust_right, 0 none: sent when both the distance and
            the lateral error exceed ``adjust_px``) and the distance to the slot (px).

        Examples
        --------
        >>> o = SlotDriver().drive(["r0", "r1"], [(0.0, 0.0), (0.0, 0.0)], [0.0, 0.0],
        ...                        [(10.0, 0.0), (1.0, 0.0)], 1, True)
        >>> o.vectors.tolist(), o.nudge.tolist(), o.error_px.tolist()
        ([[1.0, 0.0], [0.0, 0.0]], [0, 0], [10.0, 1.0])
        """
        vecs, nudge, dists = self.drive_lists(child_px, child_rel_yaw, slot_px, direction,
                                              nudges)
        return DriveOrders(np.asarray(children), np.array(vecs, dtype=float).reshape(-1, 2),
                           np.array(nudge, dtype=np.int64), np.array(dists, dtype=float))

    def drive_lists(self, child_px, child_rel_yaw, slot_px, direction: int, nudges: bool):
        """:meth:`drive` as plain lists ``(vectors, nudge, error_px)``, for per-tick use.

        A plain loop: at the study's sizes it is several times cheaper than array calls,
        and the per-child send costs more anyway.

        Parameters
        ----------
        child_px, child_rel_yaw, slot_px, direction, nudges
            As in :meth:`drive`.

        Returns
        -------
        vectors : list of tuple of float
            (vx, vy) per child, in the child's frame.
        nudge : list of int
            +1, -1 or 0 per child.
        error_px : list of float
            Distance to the slot (px) per child.
        """
        deadband, adjust = self.deadband_px, self.adjust_px
        vecs, nudge, dists = [], [], []
        cos, sin, hypot = math.cos, math.sin, math.hypot
        for (cx, cy), rel, (sx, sy) in zip(as_rows(child_px), as_rows(child_rel_yaw),
                                          as_rows(slot_px), strict=True):
            ex, ey = sx - cx, sy - cy
            dist = hypot(ex, ey)
            dists.append(dist)
            lateral = direction * ey
            if nudges and dist > adjust and (lateral > adjust or lateral < -adjust):
                nudge.append(1 if lateral > 0 else -1)
            else:
                nudge.append(0)
            if dist > deadband:
                ex, ey = ex / dist, ey / dist
                c, s = cos(rel), sin(rel)
                vecs.append((c * ex + s * ey, -s * ex + c * ey))
            else:
                vecs.append((0.0, 0.0))
        return vecs, nudge, dists

    def traffic(self, robots: np.ndarray, robot_px: np.ndarray, is_child: np.ndarray,
                direction: int) -> list[tuple[int, int]]:
        """Pairs (A, B): A a child, B another seen robot closer than the traffic distance
        and ahead of A along the travel direction ("avoid" to A, "avoid2" to B).

        Pairs come in the order of a sort and sweep along body x (A's rank in x, then
        B's). Up to ``SMALL_N`` robots that sweep runs as it is (compiled from
        ``PLAIN_SWEEP_N``); beyond, the close pairs
        come from a grid of traffic-distance cells (:func:`close_pairs`), O(n) for robots
        that cannot overlap, where the sweep costs O(n x robots in a rank).

        Parameters
        ----------
        robots : numpy.ndarray or list of str
            (n,) ids of the robots the parent sees.
        robot_px : numpy.ndarray or list
            (n, 2) their body (x, y) pixels.
        is_child : numpy.ndarray or list of bool
            (n,) whether each robot is a child of this parent.
        direction : int
            +1 while travelling along body +x, -1 when reversed.

        Returns
        -------
        list of tuple of str
            (A, B) robot ids; robots at equal body x never pair.

        Examples
        --------
        >>> SlotDriver(traffic_px=24.0).traffic(["r0", "r1"], [(0.0, 0.0), (10.0, 0.0)],
        ...                                     [True, True], 1)
        [('r0', 'r1')]
        """
        n = len(robots)
        if n < 2:
            return []
        ids = as_rows(robots)
        xs = [p[0] for p in as_rows(robot_px)]
        ys = [p[1] for p in as_rows(robot_px)]
        child = as_rows(is_child)
        close = (_sweep_pairs if n < PLAIN_SWEEP_N else sweep_pairs) if n <= SMALL_N \
            else close_pairs
        pairs = []
        for i, j in close(xs, ys, self.traffic_px):
            # j has the larger body x: it is ahead of i when travelling along +x
            behind, ahead = (i, j) if direction > 0 else (j, i)
            if child[behind]:
                pairs.append((ids[behind], ids[ahead]))
        return pairs


def _sweep_pairs(xs: list[float], ys: list[float], dist: float) -> list[tuple[int, int]]:
    """:func:`close_pairs` by a sort and sweep along x (cheapest for a few robots)."""
    order = sorted(range(len(xs)), key=xs.__getitem__)
    d2max = dist * dist
    pairs = []
    for a_pos, i in enumerate(order):
        xi, yi = xs[i], ys[i]
        for j in order[a_pos + 1:]:
            dx = xs[j] - xi
            if dx >= dist:
                break
            dy = ys[j] - yi
            if dx == 0.0 or dx * dx + dy * dy >= d2max:
                continue
            pairs.append((i, j))
    return pairs


def send_drives(send_many, sender: str, names: list, vecs: list, nudges,
                first: tuple[list, list, list] | None = None) -> None:
    """A parent's drive to each child and its nudge, if any, in one ``send_many`` call.

    The messages go in the order one send each would give them: a child's ``drive``, then
    its ``adjust_left`` (nudge > 0) or ``adjust_right`` (nudge < 0).

    Parameters
    ----------
    send_many : callable
        :meth:`commsim.network.Network.send_many` (or anything with its signature).
    sender : str
        The parent's node id.
    names : list of str
        The children's node ids.
    vecs : list
        Each child's drive payload, in the order of ``names``.
    nudges : sequence of int
        Each child's nudge: positive left, negative right, 0 none.
    first : tuple of three lists, optional
        Receivers, kinds and payloads of messages that go before the drives, in the same
        call (a parent's orders to its UAV children). The lists are extended in place.

    Examples
    --------
    >>> sent = []
    >>> send_drives(lambda *a: sent.append(a), "u0", ["r0", "r1"], [(1, 0), (0, 1)], [0, -1])
    >>> sent
    [('u0', ['r0', 'r1', 'r1'], ['drive', 'drive', 'adjust_right'], [(1, 0), (0, 1), None])]
    >>> sent.clear(); first = (["u1"], ["reverseMove"], [None])
    >>> send_drives(lambda *a: sent.append(a), "u0", ["r0"], [(1, 0)], [0], first)
    >>> sent
    [('u0', ['u1', 'r0'], ['reverseMove', 'drive'], [None, (1, 0)])]
    """
    if first is None or not first[0]:
        if not any(nudges):
            send_many(sender, names, "drive", vecs)
            return
        to, kinds, payloads = [], [], []
    else:
        to, kinds, payloads = first
    for c, vec, nudge in zip(names, vecs, nudges, strict=True):
        to.append(c)
        kinds.append("drive")
        payloads.append(vec)
        if nudge:
            to.append(c)
            kinds.append("adjust_left" if nudge > 0 else "adjust_right")
            payloads.append(None)
    send_many(sender, to, kinds, payloads)


@kernel
def _sweep_kernel(xs, ys, dist, first_only):
    """:func:`_sweep_pairs` compiled: the same stable sort, loop and arithmetic, the pairs
    as two index arrays; with ``first_only`` the sweep ends at the first pair."""
    n = xs.shape[0]
    order = np.argsort(xs, kind="mergesort")
    d2max = dist * dist
    size = 1 if first_only else n * (n - 1) // 2
    first = np.empty(size, dtype=np.int64)
    second = np.empty(size, dtype=np.int64)
    m = 0
    for a_pos in range(n):
        i = order[a_pos]
        xi, yi = xs[i], ys[i]
        for b_pos in range(a_pos + 1, n):
            j = order[b_pos]
            dx = xs[j] - xi
            if dx >= dist:
                break
            dy = ys[j] - yi
            if dx == 0.0 or dx * dx + dy * dy >= d2max:
                continue
            first[m] = i
            second[m] = j
            m += 1
            if first_only:
                return first[:m], second[:m]
    return first[:m], second[:m]


@kernel
def _any_within(pos, d2):
    n = pos.shape[0]
    for i in range(n):
        xi, yi = pos[i, 0], pos[i, 1]
        for j in range(i + 1, n):
            dx, dy = xi - pos[j, 0], yi - pos[j, 1]
            if dx * dx + dy * dy < d2:
                return True
    return False


def any_pair_within(pos: np.ndarray, d2: float) -> bool:
    """Whether any two of the points are closer than ``sqrt(d2)``: every pair, compiled
    (for a few points, where a sort and sweep does not pay).

    Parameters
    ----------
    pos : numpy.ndarray
        (n, 2) float64 positions, C-contiguous.
    d2 : float
        The squared distance; pairs at exactly that squared distance do not count.

    Returns
    -------
    bool
        True when some pair has ``dx**2 + dy**2 < d2``.

    Examples
    --------
    >>> any_pair_within(np.array([[0.0, 0.0], [1.0, 0.0]]), 1.5 ** 2)
    True
    >>> any_pair_within(np.array([[0.0, 0.0], [1.5, 0.0]]), 1.5 ** 2)
    False
    """
    return bool(_any_within(pos, float(d2)))


def any_close_pair(xs: np.ndarray, ys: np.ndarray, dist: float) -> bool:
    """Whether :func:`close_pairs` would find any pair, without listing them.

    Parameters
    ----------
    xs, ys : numpy.ndarray
        Positions (float64), in any one unit.
    dist : float
        Pair distance, in the unit of ``xs``; pairs at exactly ``dist`` do not count.

    Returns
    -------
    bool
        True when two points at different x are closer than ``dist``.

    Examples
    --------
    >>> any_close_pair(np.array([0.0, 1.0]), np.array([0.0, 0.0]), 1.5)
    True
    >>> any_close_pair(np.array([0.0, 0.0, 3.0]), np.array([0.0, 1.0, 0.0]), 1.5)
    False
    """
    if len(xs) < 2:
        return False
    first, _ = _sweep_kernel(np.ascontiguousarray(xs, dtype=np.float64),
                             np.ascontiguousarray(ys, dtype=np.float64), float(dist), True)
    return len(first) > 0


def sweep_pairs(xs: list[float], ys: list[float], dist: float) -> list[tuple[int, int]]:
    """:func:`close_pairs` by a stable sort and sweep along x, compiled.

    The loop compares every robot with those after it in x up to ``dist`` away: cheap
    for robots spread along x, a full O(n^2) for a line across x (a formation seen by its
    parent), hence compiled; the pairs and their order are exactly those of the plain
    Python sweep.

    Parameters
    ----------
    xs, ys : list of float
        Positions, in any one unit.
    dist : float
        Pair distance, in the unit of ``xs``; pairs at exactly ``dist`` do not count.

    Returns
    -------
    list of tuple of int
        (i, j) with xs[i] < xs[j], ordered by i's rank in x, then j's.

    Examples
    --------
    >>> sweep_pairs([0.0, 1.0, 0.5, 9.0], [0.0, 0.0, 0.5, 0.0], 1.5)
    [(0, 2), (0, 1), (2, 1)]
    """
    if len(xs) < 2:
        return []
    first, second = _sweep_kernel(np.array(xs, dtype=np.float64),
                                  np.array(ys, dtype=np.float64), float(dist), False)
    return list(zip(first.tolist(), second.tolist(), strict=True))


def close_pairs(xs, ys, dist: float) -> list[tuple[int, int]]:
    """Index pairs (i, j) closer than ``dist`` with xs[i] < xs[j] (equal x never pairs).

    Ordered as a stable sort and sweep along x gives them (i's rank in x, then j's), with
    the same arithmetic, so the pairs are exactly :func:`_sweep_pairs`'s. A grid of cells
    a little larger than ``dist``: a close pair lies in one cell or in two neighbouring
    ones, so each robot is compared with the robots of its own cell and of four
    neighbours (the other four hold the same pairs mirrored). The candidates are found
    with a sort of the cell keys and binary searches, a fixed number of array calls.

    Parameters
    ----------
    xs, ys : sequence of float or numpy.ndarray
        Positions, in any one unit (the formations pass body pixels).
    dist : float
        Pair distance, in the unit of ``xs``; pairs at exactly ``dist`` do not count.

    Returns
    -------
    list of tuple of int
        (i, j) with the robot of smaller x first; empty for fewer than two robots.

    Examples
    --------
    >>> close_pairs([0.0, 1.0, 0.5, 9.0], [0.0, 0.0, 0.5, 0.0], 1.5)
    [(0, 2), (0, 1), (2, 1)]
    """
    x, y = np.asarray(xs, dtype=float), np.asarray(ys, dtype=float)
    n = len(x)
    if n < 2:
        return []
    inv = 1.0 / (dist * (1.0 + 1e-9))
    kx, ky = np.floor(x * inv), np.floor(y * inv)
    kx -= kx.min()
    ky -= ky.min() - 1.0  # rows 1 .. width - 2: a neighbour key never wraps to another column
    width = ky.max() + 2.0
    key = kx * width + ky  # exact integers in float64
    order = np.argsort(key, kind="stable")
    sk = key[order]
    idx = np.arange(n)
    firsts, seconds = [], []
    for off in (0.0, width - 1.0, width, width + 1.0, 1.0):  # self, (1, -1), (1, 0), (1, 1), (0, 1)
        target = sk + off
        hi = np.searchsorted(sk, target, side="right")
        lo = idx + 1 if off == 0.0 else np.searchsorted(sk, target, side="left")
        count = np.maximum(hi - lo, 0)
        total = int(count.sum())
        if not total:
            continue
        a = np.repeat(idx, count)
        b = lo[a] + np.arange(total) - np.repeat(np.cumsum(count) - count, count)
        firsts.append(order[a])
        seconds.append(order[b])
    if not firsts:
        return []
    i, j = np.concatenate(firsts), np.concatenate(seconds)
    swap = x[i] > x[j]
    i, j = np.where(swap, j, i), np.where(swap, i, j)
    dx, dy = x[j] - x[i], y[j] - y[i]
    keep = (dx != 0.0) & (dx < dist) & (dx * dx + dy * dy < dist * dist)
    i, j = i[keep], j[keep]
    if not len(i):
        return []
    rank = np.lexsort((j, x[j], i, x[i]))
    return list(zip(i[rank].tolist(), j[rank].tolist(), strict=True))
