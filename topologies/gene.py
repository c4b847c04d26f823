"""The SoNS target structure (the "gene") and the cells of robots a UAV supervises.

A gene is a tree of :class:`Branch` nodes: a UAV branch lists robot branches and UAV
branches, each at an offset (m) in its parent's body frame (x forward, y left). The brain
holds the whole gene; every other UAV receives its own sub-branch ("branch").

A formation's robot slots are grouped into **cells**, one per UAV (:func:`cells`): the
brain takes the ``brain_columns`` columns nearest the centre, every other UAV
``child_columns`` adjacent columns, outward on both sides (east first, as the original's
U1 precedes U2). A column is the set of slots of one body y (one per rank). The shapes
(:mod:`.caterpillar`, :mod:`.balanced`) differ only in how they link those UAVs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

__all__ = ["BRAIN_COLUMNS", "CELL_PITCH", "CHILD_COLUMNS", "ROBOT", "UAV", "Branch", "Cell",
           "cells", "uav_count"]

ROBOT = "robot"
UAV = "uav"

CELL_PITCH = 0.25
"""Slot pitch of the generalised line abreast: one analysis cell (2.3, 9)."""
BRAIN_COLUMNS = 4
"""Columns supervised by the brain (5.3.3: R1-R4)."""
CHILD_COLUMNS = 2
"""Columns supervised by each other UAV (5.3.3: R5/R6, R7/R8)."""


@dataclass(frozen=True)
class Branch:
    """One node of the gene: its kind, offset (m, parent body frame) and sub-branches.

    Examples
    --------
    >>> g = Branch(UAV, children=(Branch(ROBOT, (0.0, 0.1)),
    ...                           Branch(UAV, (0.0, -0.5), (Branch(ROBOT, (0.0, 0.1)),))))
    >>> g.count(ROBOT), g.count(UAV), g.robot_offsets(), g.depth(), g.is_caterpillar()
    (2, 2, [(0.0, 0.1), (0.0, -0.4)], 1, True)
    """

    kind: str
    offset: tuple[float, float] = (0.0, 0.0)
    children: tuple[Branch, ...] = ()

    @cached_property
    def n_uav_branches(self) -> int:
        """Number of UAV branches directly below this one (computed once: a branch is
        immutable)."""
        return sum(1 for c in self.children if c.kind == UAV)

    def count(self, kind: str) -> int:
        """Number of nodes of ``kind`` in this sub-tree (itself included).

        Parameters
        ----------
        kind : str
            :data:`ROBOT` or :data:`UAV`.

        Returns
        -------
        int
        """
        return (self.kind == kind) + sum(c.count(kind) for c in self.children)

    def robot_offsets(self) -> list[tuple[float, float]]:
        """Every robot slot of the sub-tree, relative to this branch (m).

        Returns
        -------
        list of tuple of float
            Body (x, y) offsets, depth first in branch order.
        """
        out = []
        for c in self.children:
            if c.kind == ROBOT:
                out.append(c.offset)
            else:
                out.extend((c.offset[0] + x, c.offset[1] + y) for x, y in c.robot_offsets())
        return out

    def uav_offsets(self) -> list[tuple[float, float]]:
        """Offsets of this UAV and of every UAV below it, relative to this branch (m).

        Depth first, in branch order: the creation order of the UAVs of a formation.

        Returns
        -------
        list of tuple of float
            Body (x, y) offsets, (0.0, 0.0) for this UAV first.
        """
        out = [(0.0, 0.0)]
        for c in self.children:
            if c.kind == UAV:
                out.extend((c.offset[0] + x, c.offset[1] + y) for x, y in c.uav_offsets())
        return out

    def uav_branches(self) -> list[tuple[tuple[float, float], Branch]]:
        """(offset, branch) of this UAV and every UAV below it, in :meth:`uav_offsets`
        order.

        Returns
        -------
        list of tuple
            ((x, y) offset in metres relative to this branch, :class:`Branch`) pairs.
        """
        out = [((0.0, 0.0), self)]
        for c in self.children:
            if c.kind == UAV:
                out.extend(((c.offset[0] + x, c.offset[1] + y), b)
                           for (x, y), b in c.uav_branches())
        return out

    def depth(self) -> int:
        """UAV levels below this branch (0: no UAV children).

        Returns
        -------
        int
        """
        return max((1 + c.depth() for c in self.children if c.kind == UAV), default=0)

    def branching(self) -> int:
        """The most UAV children any UAV of this sub-tree has.

        Returns
        -------
        int
            0 when no UAV of the sub-tree has a UAV child.
        """
        own = sum(1 for c in self.children if c.kind == UAV)
        return max([own] + [c.branching() for c in self.children if c.kind == UAV])

    def is_caterpillar(self) -> bool:
        """Whether the UAVs lie on one path: at most two UAV children here, one below."""
        kids = [c for c in self.children if c.kind == UAV]
        return len(kids) <= 2 and all(c.branching() <= 1 for c in kids)

    def reach(self) -> tuple[float, float]:
        """How far the robot slots of the sub-tree lie from this UAV (m): the largest
        |body x| and |body y| (what its camera must see to watch its whole sub-tree).

        Returns
        -------
        along, across : float
            In metres; (0.0, 0.0) without robot slots.
        """
        offs = self.robot_offsets()
        return (max((abs(x) for x, _ in offs), default=0.0),
                max((abs(y) for _, y in offs), default=0.0))

    def width(self) -> float:
        """Across-track extent of the robot slots plus one pitch (m): the swept width.

        Returns
        -------
        float
            max - min of the robots' body y plus :data:`CELL_PITCH`; one pitch without robots.
        """
        ys = [y for _, y in self.robot_offsets()]
        return max(ys) - min(ys) + CELL_PITCH if ys else CELL_PITCH


@dataclass(frozen=True)
class Cell:
    """The robot slots one UAV supervises: slot offsets (m, brain frame), and the UAV's
    place (the cell's centre; the brain's cell is centred on the brain)."""

    slots: tuple[tuple[float, float], ...]
    at: tuple[float, float]


def _columns(slots) -> dict[float, list[tuple[float, float]]]:
    cols: dict[float, list[tuple[float, float]]] = {}
    for x, y in slots:
        cols.setdefault(float(y), []).append((float(x), float(y)))
    return cols


def _ordered(cols: dict, keys: list[float]) -> tuple[tuple[float, float], ...]:
    """The slots of some columns, front rank first, then in the columns' order."""
    rank = {k: i for i, k in enumerate(keys)}
    slots = [s for k in keys for s in cols[k]]
    return tuple(sorted(slots, key=lambda s: (-s[0], rank[s[1]])))


def _centre(cols: dict, keys: list[float]) -> tuple[float, float]:
    """A cell's centre: the mean of its columns' y, half-way between its front and rear
    slots in x (a column of a partial rear rank counts once)."""
    xs = [x for k in keys for x, _ in cols[k]]
    return (max(xs) + min(xs)) / 2, sum(keys) / len(keys)


def cells(slots, brain_columns: int = BRAIN_COLUMNS,
          child_columns: int = CHILD_COLUMNS) -> tuple[Cell, list[Cell], list[Cell]]:
    """Group slots (body x, y in m, the brain at the origin) into the UAVs' cells.

    Returns the brain's cell (centred on the origin), then the east cells (negative body
    y) and the west cells, each list outward from the brain. Within a cell the slots are
    ordered front rank first; in the brain's cell each rank inside out, + before -, as the
    original gene lists R1-R4; in the other cells outward.

    Parameters
    ----------
    slots : sequence of (float, float)
        Robot slots, body (x, y) offsets (m) from the brain; slots of equal y form a column.
    brain_columns : int, default BRAIN_COLUMNS
        Columns (nearest the centre) of the brain's cell, 4.
    child_columns : int, default CHILD_COLUMNS
        Columns of every other UAV's cell, 2 (the outermost cell of a side may hold fewer).

    Returns
    -------
    brain : Cell
        The brain's cell, at (0, 0).
    east, west : list of Cell
        The other cells of each side, outward, each at the centre of its slots.

    Examples
    --------
    >>> b, east, west = cells([(0.0, y) for y in (0.375, 0.125, -0.125, -0.375, -0.625)])
    >>> b.slots, [c.slots for c in east], west
    (((0.0, 0.125), (0.0, -0.125), (0.0, 0.375), (0.0, -0.375)), [((0.0, -0.625),)], [])
    """
    cols = _columns(slots)
    keys = sorted(cols, key=lambda y: (round(abs(y), 9), -y))
    central, rest = keys[:brain_columns], keys[brain_columns:]
    brain = Cell(_ordered(cols, central), (0.0, 0.0))
    sides = []
    east = sorted((y for y in rest if y < 0), reverse=True)
    west = sorted(y for y in rest if y > 0)
    for side in (east, west):
        chunks = [side[i:i + child_columns] for i in range(0, len(side), child_columns)]
        sides.append([Cell(_ordered(cols, c), _centre(cols, c)) for c in chunks])
    return brain, sides[0], sides[1]


def uav_count(columns: int, brain_columns: int = BRAIN_COLUMNS,
              child_columns: int = CHILD_COLUMNS) -> int:
    """UAVs a formation of ``columns`` columns needs: 1 + ceil((columns - 4) / 2).

    For a single rank the columns are the robots (reference 9: 1 + ceil((N - 4)/2)).

    Parameters
    ----------
    columns : int
        Distinct body-y columns of the formation's slots.
    brain_columns : int, default BRAIN_COLUMNS
        Columns of the brain's cell.
    child_columns : int, default CHILD_COLUMNS
        Columns of every other UAV's cell.

    Returns
    -------
    int
        The brain plus one UAV per further cell, at least 1.

    Examples
    --------
    >>> [uav_count(n) for n in (1, 4, 5, 8, 16, 32)]
    [1, 1, 2, 3, 7, 15]
    """
    return 1 + math.ceil(max(columns - brain_columns, 0) / child_columns)
