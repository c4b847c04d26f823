"""Filling the gene's slots (reference 5.3.2 item 6, 5.3.7).

A UAV fills its gene's slots nearest-first: the closest (slot, unallocated child of that
kind) pair is matched first, ties in gene branch order; a UAV child gets its
sub-structure in "branch". While a UAV branch has no UAV, its robot slots within
``ADOPT_REACH`` of the parent are the parent's own.
"""

from __future__ import annotations

import math

from ..gene import ROBOT, UAV, Branch
from .nodes import UavNode

__all__ = ["ADOPT_REACH", "ASSEMBLED_REACH", "SWAP_CONTACT", "SWAP_GAIN", "SlotsMixin",
           "inside_view", "view_margin"]

ADOPT_REACH = 0.75
"""A parent adopts the robot slots of an empty UAV branch within this across-track reach
(m): inside the 0.86 m camera half-width with a margin for tracking (new, derived)."""
SWAP_GAIN = 0.01
"""Two robots of one column swap slots only if that shortens their summed squared
distances to them by this much (m^2, a sixth of a pitch squared): a margin against
swapping back and forth (new, derived)."""
SWAP_CONTACT = 0.1
"""Two robots of one column are in each other's way within this distance (m): their
bodies (0.05 m across) nearly touch (new, derived)."""
ASSEMBLED_REACH = 0.125
"""A robot is in its slot for :meth:`SlotsMixin.assembled` within half a slot pitch of it
(m): inside its own cell (new, derived)."""


_SWAP_CONTACT2 = SWAP_CONTACT * SWAP_CONTACT


def _d2(a, b) -> float:
    return (a[0] - b[0]) ** 2 + (a[1] - b[1]) ** 2


def inside_view(x: float, y: float,
                box: tuple[float, float, float] | None) -> tuple[float, float]:
    """Body-frame point (x, y) moved into a camera's view: clamped into its rectangle,
    then pulled towards the centre onto its disc.

    The view is a rectangle (half extents along body x and y) cut by a disc, both centred
    on the UAV, as :meth:`commsim.physics.camera.Camera.footprint` gives it.

    Parameters
    ----------
    x, y : float
        A point in the UAV's body frame (m).
    box : tuple of float or None
        Half extent along x, half extent along y and disc radius (m); None: no limit.

    Returns
    -------
    tuple of float
        (x, y) itself when it is inside, else a point on the view's edge.

    Examples
    --------
    >>> inside_view(0.2, 0.1, (0.9, 0.6, 0.75))
    (0.2, 0.1)
    >>> inside_view(-1.0, 0.0, (0.9, 0.6, 0.75))
    (-0.75, 0.0)
    >>> inside_view(0.1, 5.0, None)
    (0.1, 5.0)
    """
    if box is None:
        return x, y
    hx, hy, disc = box
    x, y = min(max(x, -hx), hx), min(max(y, -hy), hy)
    r = math.hypot(x, y)
    if r > disc:  # towards the centre: stays inside the rectangle
        x, y = x * disc / r, y * disc / r
    return x, y


def view_margin(x: float, y: float, box: tuple[float, float, float]) -> float:
    """How far body-frame point (x, y) lies inside a camera's view (m; negative outside).

    The view is the rectangle cut by a disc of :func:`inside_view`; the margin is the
    smallest of the distances to its two pairs of edges and to its disc.

    Parameters
    ----------
    x, y : float
        A point in the UAV's body frame (m).
    box : tuple of float
        Half extent along x, half extent along y and disc radius (m).

    Returns
    -------
    float
        The margin (m).

    Examples
    --------
    >>> round(view_margin(0.2, 0.1, (0.9, 0.6, 0.75)), 3)
    0.5
    >>> round(view_margin(-0.8, 0.0, (0.9, 0.6, 0.75)), 3)
    -0.05
    """
    hx, hy, disc = box
    return min(hx - abs(x), hy - abs(y), disc - math.hypot(x, y))


class SlotsMixin:
    """Slot tables and their assignment (a part of :class:`~.protocol.SoNS`)."""

    def _set_gene(self, u: str, gene: Branch) -> None:
        st = self.uav[u]
        if gene is st.gene:
            return
        st.gene = gene
        st.holder.clear()
        st.rev += 1
        for ch in st.children.values():
            ch.key = None

    # ----------------------------------------------------------------- slots
    def slots(self, u: str) -> dict[tuple, tuple[str, tuple[float, float]]]:
        """Slot key -> (kind, body-frame target) of UAV ``u`` now, origin included.

        Keys are ``("R", j)`` for the robot branch j of the gene, ``("U", j)`` for UAV branch
        j, and ``("A", j, i)`` for robot slot i of an unfilled UAV branch j that ``u`` adopts
        (within :data:`ADOPT_REACH` across the track). Memoised until the gene, the holders or
        the origin change.

        Parameters
        ----------
        u : str
            A UAV id.

        Returns
        -------
        dict
            Key -> (``"robot"`` or ``"uav"``, (x, y)): the target in ``u``'s body frame (m),
            gene branch order.
        """
        st = self.uav[u]
        m = st.slot_memo
        if m is not None and m[0] is st.gene and m[1] == st.rev and m[2] == st.origin:
            return m[3]
        filled_uav = {k for k in st.holder if k[0] == "U"}
        ox, oy = st.origin
        out = {}
        for j, b in enumerate(st.gene.children):
            if b.kind == ROBOT:
                out[("R", j)] = (ROBOT, (ox + b.offset[0], oy + b.offset[1]))
            else:
                out[("U", j)] = (UAV, (ox + b.offset[0], oy + b.offset[1]))
                if ("U", j) not in filled_uav:
                    for i, (x, y) in enumerate(b.robot_offsets()):
                        tx, ty = b.offset[0] + x, b.offset[1] + y
                        if abs(ty) <= ADOPT_REACH:
                            out[("A", j, i)] = (ROBOT, (ox + tx, oy + ty))
        st.slot_memo = (st.gene, st.rev, st.origin, out)
        return out

    def target_of(self, u: str, c: str) -> tuple[float, float] | None:
        """Body-frame point UAV ``u`` drives child ``c`` to (its slot or a hand-off point).

        A child with a slot goes to it; a child being handed to ``u``'s parent goes to the
        hand-off point; a child handed to a UAV child goes to the slot that child needs (or
        under that child, which relays it); a spare child without a slot holds where it was
        first found spare.

        Parameters
        ----------
        u : str
            The parent UAV's id.
        c : str
            The child's id (robot or UAV).

        Returns
        -------
        tuple of float or None
            (x, y) in ``u``'s body frame (m); ``None`` when ``c`` is not a child of ``u``,
            its slot is gone or the node it is handed to is neither ``u``'s parent nor
            a child.
        """
        st = self.uav[u]
        ch = st.children.get(c)
        if ch is None:
            return None
        if ch.key is not None:
            slot = self.slots(u).get(ch.key)
            return slot[1] if slot else None
        if ch.handoff is not None and ch.handoff == st.parent:
            return ch.point
        if ch.handoff is not None and ch.handoff in st.children:
            to = st.children[ch.handoff]
            if ch.point is not None:  # the slot it was matched with (child's frame)
                nx_, ny_ = ch.point
                x, y, phi = to.pose
                c_, s_ = math.cos(phi), math.sin(phi)
                return x + c_ * nx_ - s_ * ny_, y + s_ * nx_ + c_ * ny_
            return to.pose[0], to.pose[1]  # a relay: under the child, which passes one on
        if ch.handoff is None:  # a spare keeps its place in the formation
            if ch.hold is None:
                ch.hold = inside_view(ch.pose[0], ch.pose[1], self.hold_box.get(u))
            return ch.hold
        return None

    def _release_slot(self, st: UavNode, c: str) -> None:
        """Child ``c`` of ``st`` gives up its slot (it is handed on)."""
        ch = st.children[c]
        if ch.key is not None and st.holder.get(ch.key) == c:
            del st.holder[ch.key]
            st.rev += 1
        ch.key = None

    def _assign_slots(self, u: str) -> None:
        st = self.uav[u]
        slots = self.slots(u)
        if self._columns(u, slots):
            self._swap_ranks(u, st, slots)
            slots = self.slots(u)
        if slots is st.settled and all(ch.key is not None for ch in st.children.values()):
            return  # nothing changed since every child got its slot (speed)
        self._fill_slots(u, st, slots)
        if all(ch.key is not None for ch in st.children.values()):
            st.settled = self.slots(u)

    def _columns(self, u: str, slots: dict) -> list[list[tuple]]:
        """The robot slot keys of ``u`` that share a column (one body y, several ranks),
        for each column with more than one rank; memoised by slot table."""
        memo = self._column_memo.get(u)
        if memo is not None and memo[0] is slots:
            return memo[1]
        by_y: dict[float, list[tuple]] = {}
        for k, (kind, (_, y)) in slots.items():
            if kind == ROBOT:
                by_y.setdefault(round(y, 2), []).append(k)
        cols = [keys for keys in by_y.values() if len(keys) > 1]
        self._column_memo[u] = (slots, cols)
        return cols

    def _swap_ranks(self, u: str, st: UavNode, slots: dict) -> None:
        """Two seen robots of one column that are in each other's way swap slots when
        each is nearer the other's: a robot whose slot is in the front rank but which is
        right behind the robot of the rear rank would have to pass it (in a formation of
        several ranks; new, derived: such a pair pushed each other out of the formation)."""
        seen, holder = self.seen[u], st.holder.get
        for keys in self._columns(u, slots):
            held = [(k, c) for k in keys if (c := holder(k)) is not None and c in seen]
            for i in range(len(held)):
                for j in range(i + 1, len(held)):
                    (ka, a), (kb, b) = held[i], held[j]
                    pa, pb = seen[a], seen[b]
                    if (pa[0] - pb[0]) ** 2 + (pa[1] - pb[1]) ** 2 > _SWAP_CONTACT2:
                        continue  # not in each other's way (_d2, inline: most pairs end here)
                    ta, tb = slots[ka][1], slots[kb][1]
                    now = _d2(pa, ta) + _d2(pb, tb)
                    if _d2(pa, tb) + _d2(pb, ta) < now - SWAP_GAIN:
                        st.holder[ka], st.holder[kb] = b, a
                        st.children[a].key, st.children[b].key = kb, ka
                        held[i], held[j] = (ka, b), (kb, a)
                        st.rev += 1

    def _fill_slots(self, u: str, st: UavNode, slots: dict) -> None:
        for key in [k for k in st.holder if k not in slots or st.holder[k] not in st.children]:
            c = st.holder.pop(key)
            st.rev += 1
            if c in st.children:
                st.children[c].key = None
        for kind in (UAV, ROBOT):
            free = [k for k, (kd, _) in slots.items() if kd == kind and k not in st.holder]
            kids = [c for c, ch in st.children.items() if ch.kind == kind and ch.key is None
                    and ch.handoff is None]
            if not free or not kids:
                continue
            order = {k: n for n, k in enumerate(slots)}
            pairs = sorted(((slots[k][1][0] - st.children[c].pose[0]) ** 2
                            + (slots[k][1][1] - st.children[c].pose[1]) ** 2, order[k], c, k)
                           for k in free for c in kids)
            for _, _, c, k in pairs:
                if k in st.holder or st.children[c].key is not None:
                    continue
                st.holder[k] = c
                st.rev += 1
                st.children[c].key, st.children[c].hold = k, None
                if kind == UAV:
                    self._send(u, c, "branch", st.gene.children[k[1]])
        # a filled UAV branch takes its adopted robot slots back: those robots become spare
        for key in [k for k in st.holder if k[0] == "A" and ("U", k[1]) in st.holder]:
            st.children[st.holder.pop(key)].key = None
            st.rev += 1
        uav_kids = [c for c, ch in st.children.items() if ch.kind == UAV and ch.key is None]
        if uav_kids and not [k for k, (kd, _) in slots.items() if kd == UAV
                             and k not in st.holder]:
            for c in uav_kids:
                self._send(u, c, "lost_dismiss")
                self._drop_child(st, c)

    def free_robot_slots(self, u: str) -> int:
        """Robot slots of ``u`` that no child holds.

        Parameters
        ----------
        u : str
            A UAV id.

        Returns
        -------
        int
            Free robot and adopted slots of :meth:`slots`.
        """
        st = self.uav[u]
        return sum(1 for k, (kd, _) in self.slots(u).items() if kd == ROBOT and k not in st.holder)

    def assembled(self, u: str) -> bool:
        """Whether ``u``'s sub-tree is as assembled as its robots allow: every robot it
        holds is in its slot, no robot is on its way, every UAV branch has its child and
        every UAV child reported its own sub-tree assembled; a robot slot may stay free
        only when the sub-tree has no spare robot left to fill it.

        A brain leaves the start only when this holds (or its wait is over): robots that
        are still on their way when the line leaves follow a target that moves as fast as
        they do, and may never reach it. A robot holds its slot once it is within
        :data:`ASSEMBLED_REACH` of it (as last seen). A slot that no robot of the tree can
        fill (the robot for it is outside every view, in the random walk) does not keep
        the line at the start: nothing the tree does fills it (a choice for sizes beyond
        the study's, where the wait exists at all; see :meth:`short_of_robots`).

        Parameters
        ----------
        u : str
            A UAV id.

        Returns
        -------
        bool
            False while a held robot is further than :data:`ASSEMBLED_REACH` from its
            slot, a robot is handed on to another UAV, a UAV branch is empty, a UAV
            child's last report said its sub-tree was not assembled, or a robot slot of
            the sub-tree is free while the sub-tree has a spare robot.
        """
        st = self.uav[u]
        if self._free_uav_branches(u) > 0:
            return False
        slots = self.slots(u)
        r2 = ASSEMBLED_REACH * ASSEMBLED_REACH
        spare = 0
        for ch in st.children.values():
            if ch.kind == UAV:
                if not ch.complete:
                    return False
                spare += ch.spare
            elif ch.key is not None:
                tx, ty = slots[ch.key][1]
                if (ch.pose[0] - tx) ** 2 + (ch.pose[1] - ty) ** 2 > r2:
                    return False  # held, but not there yet
            elif ch.handoff is not None:
                return False  # on its way to another UAV's slot
            else:
                spare += 1
        return not spare or not self.short_of_robots(u)

    def short_of_robots(self, u: str) -> bool:
        """Whether a robot slot of ``u``'s sub-tree is free: one of its own, or one a UAV
        child reported as unfilled.

        Parameters
        ----------
        u : str
            A UAV id.

        Returns
        -------
        bool
            True while :meth:`free_robot_slots` is positive or a UAV child's last report
            named an unfilled slot.
        """
        return self.free_robot_slots(u) > 0 or any(
            ch.kind == UAV and ch.need for ch in self.uav[u].children.values())
