"""Rebalancing robots between UAVs: "need", "assign", "assign_bye" (reference 5.3.2 item 7).

A child UAV reports its unfilled robot slots in every reportForDuty; a parent with a spare
robot sends it "assign" naming that child and drives it there; the robot then accepts that
child's recruit and says "assign_bye" to its old parent. A parent short of robots asks a
child UAV holding a spare to hand it up. A UAV that recruits only within a reach (a high
UAV of the balanced tree) is told "incoming" when a robot is handed on to it, and recruits
that robot wherever it sees it; so is a UAV with a recruit box (fields larger than the
study's), which recruits it only well inside its view.
"""

from __future__ import annotations

import math

from ..gene import ROBOT, UAV

__all__ = ["ASK_EVERY", "HANDUP_REACH", "HANDUP_WAIT", "RebalanceMixin"]

ASK_EVERY = 10
"""Ticks between a parent's requests for a spare robot from its child UAVs (new)."""
HANDUP_REACH = 0.25
"""A robot handed up to the parent is there once within this distance (m, one slot pitch)
of the point the parent asked for (new)."""
HANDUP_WAIT = 100
"""Ticks a robot handed up waits there for the parent to take it before it is a spare
again (new; :attr:`~.protocol.SoNS.handup_wait`): the parent's need may have been filled
otherwise, and a robot handed up is not reported as a spare, so nobody would ask for it
again."""


def _d2(a, b) -> float:
    return (a[0] - b[0]) ** 2 + (a[1] - b[1]) ** 2


def _has_surplus(ch) -> bool:
    """Whether a child UAV's sub-tree has more spare robots than robot slots to fill: a
    spare it holds for its own needs (one just handed down to it) is not asked back up."""
    return ch.kind == UAV and ch.spare > len(ch.need)


class RebalanceMixin:
    """Needs, spares and hand-offs (a part of :class:`~.protocol.SoNS`)."""

    def _needs(self, u: str) -> list[tuple[tuple[float, float], bool]]:
        """Robot slots of ``u``'s sub-tree still to fill (own body frame), each with
        whether it can be driven to directly: its own unfilled slots, then those its child
        UAVs report and no hand-off serves yet (direct when it is the child's own slot),
        less its spare robots."""
        return self._report_counts(u)[0]

    def _direct(self, u: str, ch) -> int:
        """How many of child UAV ``ch``'s needs ``u`` drives spares to directly: all of
        them when ``u`` sees far, else the child's own unfilled slots (0: relay)."""
        return len(ch.need) if self.sees_far(u) else min(ch.own, len(ch.need))

    def _need(self, u: str) -> list[tuple[float, float]]:
        """The points of :meth:`_needs`."""
        return [p for p, _ in self._needs(u)]

    def _report_counts(self, u: str) -> tuple[list, int, int]:
        """``(needs, own, spare)`` in one pass over the children and one over the slots:
        :meth:`_needs`, how many of them are ``u``'s own unfilled slots (they come first),
        and :meth:`_spare`."""
        st = self.uav[u]
        spare = uav_spare = 0
        flight: dict[str, int] = {}
        needy = []
        for v, ch in st.children.items():
            if ch.kind == ROBOT:
                if ch.key is None:
                    if ch.handoff is None:
                        spare += 1
                    else:
                        flight[ch.handoff] = flight.get(ch.handoff, 0) + 1
            else:
                uav_spare += ch.spare
                if ch.need:
                    needy.append((v, ch))
        holder = st.holder
        free = [(t, True) for k, (kd, t) in self.slots(u).items()
                if kd == ROBOT and k not in holder]
        own = max(len(free) - spare, 0)
        for v, ch in needy:
            served = flight.get(v, 0)  # the first needs are those on their way
            free.extend((self._in_frame(ch, p), i < ch.own)
                        for i, p in enumerate(ch.need) if i >= served)
        needs = free[spare:] if spare < len(free) else []
        return needs, own, spare + uav_spare

    def _spare(self, u: str) -> int:
        """Spare robots of ``u``'s sub-tree: its own (no slot, no hand-off), and those its
        child UAVs report."""
        st = self.uav[u]
        own = sum(1 for ch in st.children.values()
                  if ch.kind == ROBOT and ch.key is None and ch.handoff is None)
        return own + sum(ch.spare for ch in st.children.values() if ch.kind == UAV)

    def _hand_up(self, u: str, point: tuple[float, float]) -> None:
        """The parent asked for a spare robot for its slot at ``point`` (own frame).

        Without a spare of its own, ``u`` relays: it hands up its robot nearest the
        point and asks the child UAV nearest the point, of those whose sub-tree has a
        spare, for one in its place.
        """
        st = self.uav[u]
        if st.parent is None:
            return
        free = [c for c, ch in st.children.items()
                if ch.kind == ROBOT and ch.key is None and ch.handoff is None]
        relay = None
        if not free:
            relays = [v for v, ch in st.children.items() if ch.kind == UAV and ch.spare > 0]
            if not relays:
                return
            relay = min(relays, key=lambda v: _d2(st.children[v].pose, point))
            free = [c for c, ch in st.children.items()
                    if ch.kind == ROBOT and ch.handoff is None and c in self.seen[u]]
            if not free:
                return
        best = min(free, key=lambda c: _d2(st.children[c].pose, point))
        if relay is not None:
            slot = self.target_of(u, best)
            self._release_slot(st, best)
            if slot is not None:
                self._ask_child(u, relay, slot)
        st.children[best].handoff, st.children[best].point = st.parent, point
        st.children[best].hold = None
        self._hand_on(u, best, st.parent)

    def _hand_on(self, u: str, c: str, v: str) -> None:
        """``u`` hands its robot ``c`` on to UAV ``v``: "assign" to the robot, and
        "incoming" to ``v`` if ``v`` recruits only within a reach or only inside a
        recruit box (:attr:`~.protocol.SoNS.recruit_box`).

        Without the word, a UAV with a reach recruits the robot only once it is within
        that reach of the slot it is meant for, and the robot, driven there by ``u``, may
        leave ``u``'s view first: a high UAV's need lies metres beyond the view of the
        brain that drives the robot, a brain's need tens of metres beyond the child that
        hands it up (new; a scaling choice, docs/model.md). A UAV with a recruit box
        takes a robot so announced only well inside its view (new; docs/model.md).
        """
        self._send(u, c, "assign", v)
        if self.sees_far(v) or v in self.recruit_box:
            self._send(u, v, "incoming", c)

    def _ask_child(self, u: str, v: str, point: tuple[float, float]) -> None:
        """Ask child UAV ``v`` to hand a robot up to ``point`` (``u``'s body frame)."""
        st = self.uav[u]
        x, y, phi = st.children[v].pose
        c, s = math.cos(phi), math.sin(phi)
        dx, dy = point[0] - x, point[1] - y
        self._send(u, v, "assign", (c * dx + s * dy, -s * dx + c * dy))
        st.asked = self.tick
        st.kin.clear()  # recruit again at once: the spare is on its way

    def _ask_spares(self, u: str) -> None:
        """Ask the child UAV nearest the need, of those with a spare robot in their sub-tree,
        for one, for an own unfilled slot or for a needy child UAV (deeper needs: to ``u``
        itself, to pass it on)."""
        st = self.uav[u]
        if self.tick - st.asked < ASK_EVERY:
            return
        if not any(_has_surplus(ch) for ch in st.children.values()):
            return  # nobody to ask (checked first: the needs cost more)
        need = self._needs(u) or [(self._in_frame(ch, ch.need[0]), ch.own > 0)
                                  for ch in st.children.values() if ch.kind == UAV and ch.need]
        if not need:
            return
        point, direct = need[0]
        v = min((v for v, ch in st.children.items() if _has_surplus(ch)),
                key=lambda v: _d2(st.children[v].pose, point))  # the nearest: shortest drive
        self._ask_child(u, v, point if direct or self.sees_far(u) else (0.0, 0.0))

    def _rebalance(self, u: str) -> None:
        """Hand spare robots down to child UAVs whose sub-trees need them.

        Needs that ``u`` can drive to directly (the child's own unfilled slots; every
        need, for a UAV that sees far) are matched with the free spares nearest-first over
        all (spare, need) pairs, one spare per need, each driven to its slot. A need
        deeper in a low child's sub-tree is served by a relay, one at a time: ``u`` hands
        down its robot nearest to the child (usually one of its own slotted robots, which
        the spare replaces), the child passes its own nearest one on in turn, and so on, so
        that every robot moves about one cell while the surplus travels the whole spine (a
        scaling choice: a spare driven straight to a slot several UAVs away leaves the
        view of the UAV that drives it).
        """
        st = self.uav[u]
        kids = st.children
        spare = [c for c, ch in kids.items() if ch.kind == ROBOT and ch.key is None]
        flight: dict[str, list[str]] = {}
        for c in spare:
            h = kids[c].handoff
            if h is not None and h not in kids and h != st.parent:
                kids[c].handoff = kids[c].point = None
            elif h is not None and h != st.parent:
                flight.setdefault(h, []).append(c)
            elif h is not None and self.handup_wait is not None and (
                    kids[c].point is not None
                    and _d2(kids[c].pose, kids[c].point) <= HANDUP_REACH ** 2):
                kids[c].waited += 1  # handed up and there: the parent should take it
                if kids[c].waited > self.handup_wait:
                    kids[c].handoff = kids[c].point = None
                    kids[c].waited = 0
                    self._send(u, c, "assign", None)
        for h, going in flight.items():
            to = kids[h]
            direct = self._direct(u, to)
            allowed = direct if direct else (1 if to.need else 0)
            if len(going) > allowed:
                # the child no longer needs them all (filled otherwise): the farthest
                # become spares again, free for another need (else they wait for that
                # child forever)
                going.sort(key=lambda c: -_d2(kids[c].pose, to.pose))
                for c in going[:len(going) - allowed]:
                    kids[c].handoff = kids[c].hold = kids[c].point = None
                    self._send(u, c, "assign", None)
                going = flight[h] = going[len(going) - allowed:]
            if direct:  # the needs left, nearest-first (one may have been filled otherwise)
                self._match(u, going, to, range(direct))
        self._ask_spares(u)
        free = [c for c in spare if kids[c].handoff is None]
        if not free:
            return
        order = {v: n for n, v in enumerate(kids)}
        pairs, relays = [], []
        for v, ch in kids.items():
            if ch.kind != UAV or not ch.need:
                continue
            direct = self._direct(u, ch)
            served = len(flight.get(v, ()))
            if not direct:
                if not served:
                    relays.append(v)
                continue
            for i in range(served, direct):
                t = self._in_frame(ch, ch.need[i])
                pairs.extend((_d2(kids[c].pose, t), order[v], i, order[c], c, v)
                             for c in free)
        taken_c, taken_n = set(), set()
        for _, _, i, _, c, v in sorted(pairs):
            if c in taken_c or (v, i) in taken_n:
                continue
            taken_c.add(c)
            taken_n.add((v, i))
            kids[c].handoff, kids[c].hold, kids[c].point = v, None, kids[v].need[i]
            self._hand_on(u, c, v)
        free = [c for c in free if c not in taken_c]
        for v in relays:
            if not free:
                return
            ch = kids[v]
            # a relay: the robot nearest the child goes, the spare takes its slot
            robots = [c for c, k in kids.items() if k.kind == ROBOT
                      and k.handoff is None and c in self.seen[u]] or free
            best = min(robots, key=lambda c: _d2(kids[c].pose, ch.pose))
            self._release_slot(st, best)
            free = [c for c in free if c != best]
            kids[best].handoff, kids[best].hold, kids[best].point = v, None, None
            self._hand_on(u, best, v)

    def _match(self, u: str, robots: list[str], to, needs) -> None:
        """Keep each of ``robots`` (handed to child UAV ``to``) pointed at one of its needs
        ``needs`` (indices): a robot whose slot is still needed keeps it, the others take
        the needs left, nearest-first."""
        kids = self.uav[u].children
        wanted = [to.need[i] for i in needs]
        kept, lost = set(), []
        for c in robots:
            p = kids[c].point
            if p in wanted and p not in kept:
                kept.add(p)
            else:
                lost.append(c)
        if not lost:
            return
        left = [p for p in wanted if p not in kept]
        pairs = sorted((_d2(kids[c].pose, self._in_frame(to, p)), k, j)
                       for j, c in enumerate(lost) for k, p in enumerate(left))
        done_r, done_p = set(), set()
        for _, k, j in pairs:
            if j in done_r or k in done_p:
                continue
            done_r.add(j)
            done_p.add(k)
            kids[lost[j]].point = left[k]
