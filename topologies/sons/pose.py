"""Where a child is: a child UAV's pose from the robots both UAVs see (reference 6), and
whether an unseen robot child must still be inside its parent's view.

"Two UAVs can communicate if they can see the same ground robot": the parent computes a
reporting child's relative pose from the tags of the robots both see.
"""

from __future__ import annotations

import math

from .nodes import LOST_TICKS, Child, Sighting
from .slots import view_margin

__all__ = ["HIDDEN_DRIFT", "RECRUIT_MARGIN", "ROBOT_DRIFT", "PoseMixin"]

HIDDEN_DRIFT = (0.10 + 0.14) * 0.04
"""How far (m) an unseen robot can get across its parent's view in one tick: a robot's
top speed plus a UAV's, over one 0.04 s tick (the bound when the UAV's own motion is not
known to it)."""
ROBOT_DRIFT = 0.10 * 0.04
"""How far (m) an unseen robot can get from where it is estimated in one tick when its
parent shifts the estimate by its own motion (:attr:`~.protocol.SoNS.own_step`): a
robot's top speed over one 0.04 s tick."""
RECRUIT_MARGIN = LOST_TICKS * HIDDEN_DRIFT
"""How far inside its view (m) a UAV must see a robot handed on to it to recruit it, where
it takes such robots only where it can keep them (:attr:`~.protocol.SoNS.recruit_box`):
how far the robot and the view's edge can move apart in the 3 ticks from the recruit to
the robot's first drive (recruit, ack, drive), so that the robot is still in view when it
is first driven."""


class PoseMixin:
    """Relative poses of child UAVs (a part of :class:`~.protocol.SoNS`)."""

    def _relative_pose(self, u: str, sightings: dict[str, Sighting]):
        """Pose (x, y, yaw) of a reporting UAV in ``u``'s frame from the robots both see.

        Each common robot gives one estimate (its tag seen by both); the relative yaw is
        their circular mean and the position the mean of the per-robot positions. None
        when no robot is seen by both. The report holds the child's sightings of the
        previous tick: with ``pose_alignment="aligned"`` they are paired with this UAV's
        own sightings of that same tick and shifted by its own displacement since
        (``moved``); ``"current"`` pairs them with this tick's frame.
        """
        aligned = self.pose_alignment == "aligned"
        mine = self.prev_seen[u] if aligned else self.seen[u]
        common = [r for r in sightings if r in mine]
        if not common:
            return None
        if self.pose_from == "first":
            common = [min(common, key=self.robot_number.__getitem__)]
        sc = ss = 0.0
        for r in common:
            d = mine[r][2] - sightings[r][2]
            sc += math.cos(d)
            ss += math.sin(d)
        phi = math.atan2(ss, sc)
        c, s = math.cos(phi), math.sin(phi)
        x = y = 0.0
        for r in common:
            px, py, _ = mine[r]
            cx, cy, _ = sightings[r]
            x += px - (c * cx - s * cy)
            y += py - (s * cx + c * cy)
        n = len(common)
        x, y = x / n, y / n
        if aligned:  # the child where it was, seen from where this UAV is now
            mx, my = self.moved.get(u, (0.0, 0.0))
            x, y = x - mx, y - my
        return x, y, phi

    def hidden(self, u: str, ch: Child) -> bool:
        """Whether robot child ``ch`` of ``u``, unseen for ``ch.lost`` ticks, must still be
        inside ``u``'s view: it was last seen further inside than it and ``u`` can have
        moved apart since (:data:`HIDDEN_DRIFT` per tick), so an obstacle hides its tag.
        A UAV that knows its own motion (:attr:`~.protocol.SoNS.own_step`) has shifted
        that sighting by it (:meth:`_dead_reckon`), and only the robot's own speed is
        unknown (:data:`ROBOT_DRIFT` per tick).

        Only for UAVs given a view (:attr:`view`); the others give a robot up after
        ``LOST_TICKS`` unseen ticks whatever its place, as the original does.

        Parameters
        ----------
        u : str
            The parent UAV's id.
        ch : Child
            The robot child, with its last sighting in ``pose``.

        Returns
        -------
        bool
        """
        view = self.view.get(u)
        if view is None or not ch.lost:
            return False
        margin = view_margin(ch.pose[0], ch.pose[1], view)
        drift = ROBOT_DRIFT if u in self.own_step else HIDDEN_DRIFT
        return margin > ch.lost * drift

    def _dead_reckon(self, u: str, ch: Child) -> None:
        """Shift the last sighting of an unseen robot child of ``u`` by ``u``'s own motion
        over the last tick (:attr:`~.protocol.SoNS.own_step`, body frame): where the robot
        would be if it had not moved. A UAV without a known step leaves it in place."""
        step = self.own_step.get(u)
        if step is not None:
            x, y, yaw = ch.pose
            ch.pose = (x - step[0], y - step[1], yaw)

    def _locate_below(self, st, ch: Child, c: str, reports) -> None:
        """Place robot child ``c`` (record ``ch``), which its parent (record ``st``) does
        not see, from a child UAV's report of it: that UAV's pose composed with its
        sighting, heading included. It then counts as unseen for one tick only, so that it
        is kept while inside the parent's view (:meth:`hidden`) and driven from where it
        is, not from a stale sighting (a robot driven with a stale heading turns on the
        spot). Nothing changes if no child UAV reports it; returns whether one did."""
        for v, rep in reports.items():
            vch = st.children.get(v)
            if vch is None or vch.lost or c not in rep[0]:
                continue
            bx, by, yaw = rep[0][c]
            x, y = self._in_frame(vch, (bx, by))
            ch.pose, ch.lost = (x, y, vch.pose[2] + yaw), 1
            return True
        return False

    def _locate_above(self, u: str, ch: Child, c: str) -> None:
        """Place robot child ``c`` (record ``ch``), which ``u`` does not see, from its
        parent's sighting of it, sent down this tick with ``u``'s pose in the parent's
        frame (:attr:`~.protocol.SoNS.above`; both of the parent's last frame): the
        sighting taken into ``u``'s frame of then, heading included, and shifted by
        ``u``'s own step since. It then counts as unseen for one tick only, as in
        :meth:`_locate_below`. Nothing changes if the parent did not see it."""
        above = self.above.get(u)
        if above is None or c not in above[1]:
            return
        (x, y, phi), (px, py, pyaw) = above[0], above[1][c]
        cp, sp = math.cos(phi), math.sin(phi)
        dx, dy = px - x, py - y
        bx, by = cp * dx + sp * dy, -sp * dx + cp * dy
        step = self.own_step.get(u, (0.0, 0.0))
        ch.pose, ch.lost = (bx - step[0], by - step[1], pyaw - phi), 1

    @staticmethod
    def _in_frame(ch: Child, point: tuple[float, float]) -> tuple[float, float]:
        """A point given in child ``ch``'s body frame, in its parent's body frame."""
        x, y, phi = ch.pose
        c, s = math.cos(phi), math.sin(phi)
        return x + c * point[0] - s * point[1], y + s * point[0] + c * point[1]
