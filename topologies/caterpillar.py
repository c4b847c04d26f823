"""The SoNS target structure (the "gene") and the caterpillar-tree invariants.

A gene is a tree of :class:`Branch` nodes: a UAV branch lists robot branches and UAV
branches, each at an offset (m) in its parent's body frame (x forward, y left). The
brain holds the whole gene; every other UAV receives its own sub-branch ("branch").

Two genes exist:

* :func:`original_gene`: the study's 8-robot structure (reference 5.3.3, pixel offsets
  of structure_quadcopter.lua times 3.587 mm/px);
* :func:`line_gene`: the same mechanism for any N (reference 9, derived): a line abreast
  at one-cell (0.25 m) pitch; the brain supervises the central ``BRAIN_ROBOTS`` robots and
  each child UAV ``CHILD_ROBOTS`` robots, the child UAVs forming a chain outward on both
  sides (east first, as the original lists U1 before U2).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import networkx as nx

ROBOT = "robot"
UAV = "uav"

MPP_HYBRID = 0.269 / 75.0
"""Metres per pixel at the tag plane of the hybrid UAV camera (5.0: depth 0.269 m, f 75)."""
ORIGINAL_BRAIN_ROBOTS_PX = (37.5, -37.5, 112.5, -112.5)
"""Brain's robot slots R1-R4, body y (px), in gene branch order (5.3.3)."""
ORIGINAL_CHILDREN_PX = ((-210.0, (30.0, -45.0)), (210.0, (45.0, -30.0)))
"""U1 and U2: body y of the UAV (px) and of its two robots relative to it (5.3.3)."""
CELL_PITCH = 0.25
"""Slot pitch of the generalised line abreast: one analysis cell (2.3, 9)."""
BRAIN_ROBOTS = 4
"""Robots supervised by the brain (5.3.3: R1-R4)."""
CHILD_ROBOTS = 2
"""Robots supervised by each child UAV (5.3.3: R5/R6, R7/R8)."""


@dataclass(frozen=True)
class Branch:
    """One node of the gene: its kind, offset (m, parent body frame) and sub-branches.

    Examples
    --------
    >>> g = original_gene()
    >>> g.count(ROBOT), g.count(UAV)
    (8, 3)
    """

    kind: str
    offset: tuple[float, float] = (0.0, 0.0)
    children: tuple[Branch, ...] = ()

    def count(self, kind: str) -> int:
        """Number of nodes of ``kind`` in this sub-tree (itself included)."""
        return (self.kind == kind) + sum(c.count(kind) for c in self.children)

    def robot_offsets(self) -> list[tuple[float, float]]:
        """Every robot slot of the sub-tree, relative to this branch (m)."""
        out = []
        for c in self.children:
            if c.kind == ROBOT:
                out.append(c.offset)
            else:
                out.extend((c.offset[0] + x, c.offset[1] + y) for x, y in c.robot_offsets())
        return out

    def uav_offsets(self) -> list[tuple[float, float]]:
        """Offsets of this UAV and of every UAV below it, relative to this branch (m)."""
        out = [(0.0, 0.0)]
        for c in self.children:
            if c.kind == UAV:
                out.extend((c.offset[0] + x, c.offset[1] + y) for x, y in c.uav_offsets())
        return out

    def width(self) -> float:
        """Across-track extent of the robot slots plus one pitch (m): the swept width."""
        ys = [y for _, y in self.robot_offsets()]
        return max(ys) - min(ys) + CELL_PITCH if ys else CELL_PITCH


def original_gene(mpp: float = MPP_HYBRID) -> Branch:
    """The study's 8-robot hybrid structure (reference 5.3.3)."""
    robots = tuple(Branch(ROBOT, (0.0, y * mpp)) for y in ORIGINAL_BRAIN_ROBOTS_PX)
    uavs = tuple(Branch(UAV, (0.0, uy * mpp), tuple(Branch(ROBOT, (0.0, ry * mpp)) for ry in rs))
                 for uy, rs in ORIGINAL_CHILDREN_PX)
    return Branch(UAV, (0.0, 0.0), robots + uavs)


def line_slots(n: int, pitch: float = CELL_PITCH) -> list[float]:
    """Body-y offsets of ``n`` slots a line abreast, centred on the brain (west positive)."""
    return [((n - 1) / 2 - k) * pitch for k in range(n)]


def line_gene(n: int, pitch: float = CELL_PITCH, brain_robots: int = BRAIN_ROBOTS,
              child_robots: int = CHILD_ROBOTS) -> Branch:
    """A caterpillar gene for ``n`` robots (reference 9, derived).

    The brain takes the ``brain_robots`` slots nearest the centre; the others are taken
    ``child_robots`` at a time, outward, by a chain of child UAVs on each side, each UAV
    at the mean of its robots. East (negative body y) is filled first, as U1 precedes U2
    in the original gene.

    Examples
    --------
    >>> g = line_gene(16)
    >>> g.count(ROBOT), g.count(UAV), round(g.width(), 3)
    (16, 7, 4.0)
    >>> line_gene(4).count(UAV)
    1
    """
    ys = sorted(line_slots(n, pitch), key=lambda y: (round(abs(y), 9), -y))
    central, rest = ys[:brain_robots], ys[brain_robots:]
    east = sorted((y for y in rest if y < 0), reverse=True)
    west = sorted(y for y in rest if y > 0)
    robots = tuple(Branch(ROBOT, (0.0, y)) for y in central)
    chains = tuple(c for c in (_chain(east, 0.0, child_robots), _chain(west, 0.0, child_robots))
                   if c is not None)
    return Branch(UAV, (0.0, 0.0), robots + chains)


def _chain(ys: list[float], base: float, k: int) -> Branch | None:
    """Child UAVs for slots ``ys`` (outward order), each holding ``k`` of them."""
    if not ys:
        return None
    mine, rest = ys[:k], ys[k:]
    at = sum(mine) / len(mine)
    kids = tuple(Branch(ROBOT, (0.0, y - at)) for y in mine)
    nxt = _chain(rest, at, k)
    return Branch(UAV, (0.0, at - base), kids + ((nxt,) if nxt is not None else ()))


def uav_count(n: int, brain_robots: int = BRAIN_ROBOTS, child_robots: int = CHILD_ROBOTS) -> int:
    """UAVs the caterpillar needs for ``n`` robots: 1 + ceil((n - 4) / 2) (reference 9).

    Examples
    --------
    >>> [uav_count(n) for n in (4, 8, 16, 32)]
    [1, 3, 7, 15]
    """
    return 1 + math.ceil(max(n - brain_robots, 0) / child_robots)


# --------------------------------------------------------------------------- invariants
class InvariantError(AssertionError):
    """A SoNS graph that is not a forest of caterpillars with robot leaves."""


def check_caterpillar(g: nx.Graph) -> None:
    """Raise :class:`InvariantError` unless ``g`` is a forest whose every component has
    its UAVs on one path (the spine) and its ground robots as leaves.

    Nodes need a ``role`` attribute (``robot`` for ground robots).

    Examples
    --------
    >>> g = nx.Graph([("u0", "r0"), ("u0", "u1"), ("u1", "r1")])
    >>> nx.set_node_attributes(g, {"u0": "brain", "u1": "inner", "r0": "robot",
    ...                            "r1": "robot"}, "role")
    >>> check_caterpillar(g)
    """
    if g.number_of_nodes() and not nx.is_forest(g):
        raise InvariantError(f"not a forest: cycle {nx.find_cycle(g)}")
    for comp in nx.connected_components(g):
        sub = g.subgraph(comp)
        uavs = [v for v in comp if g.nodes[v].get("role") != "robot"]
        for v in comp:
            if g.nodes[v].get("role") == "robot" and sub.degree(v) > 1:
                raise InvariantError(f"robot {v} is not a leaf (degree {sub.degree(v)})")
            if g.nodes[v].get("role") == "robot" and len(comp) > 1 and not uavs:
                raise InvariantError(f"robots {sorted(comp)} linked without a UAV")
        spine = sub.subgraph(uavs)
        if uavs and not (nx.is_connected(spine) and max(d for _, d in spine.degree()) <= 2):
            raise InvariantError(f"UAVs {sorted(uavs)} do not lie on one path")
