"""Joining a tree and electing a brain (reference 5.3.2 items 3-5, 10.2 item 12).

Joining rule (loop breaking)
    Before tick ``INIT_TICKS`` a root joins a tree whose brain ranks before it (creation
    order), so the trees merge into one rooted at u0 (the original's "brain"/"loop_bye"
    outcome, reference 10.2 item 12). Afterwards only a UAV whose parent went silent
    (failed) may re-join, and only the tree of its elected brain (below); a dismissed UAV
    stays a root, as in the original ("UAVs cannot re-join after tick 1000").
Finding the branch (balanced tree, new)
    In a balanced tree's warm-up (``join_radius`` set) a parent invites the root whose
    robot denies it at a free UAV branch (:meth:`ElectionMixin._invite_roots`), and a UAV
    without a branch for a reporting root denies it naming its own parent
    (:meth:`ElectionMixin._redirect`): without them a root that sees no robot of the UAV
    whose branch it is in reports to the wrong UAV until the warm-up ends (docs/model.md,
    "The balanced tree at 256 and 512 robots").
Brain election (new, beyond the original)
    A UAV whose parent was the brain and fell silent becomes a root and elects the first
    of the heirs it last heard of (the live-at-last-report UAV of lowest creation rank
    among the brain's former children). If that is itself it becomes the brain and takes
    over the sweep; otherwise it waits to be recruited into the new brain's tree, and
    moves on to the next heir if that does not happen within ``HEIR_TIMEOUT`` ticks.
    A UAV whose silent parent was an inner UAV elects its old brain first, then the heirs.
"""

from __future__ import annotations

from ..gene import ROBOT, UAV
from .nodes import LOST_TICKS
from .slots import ADOPT_REACH

__all__ = ["HEIR_TIMEOUT", "INIT_TICKS", "JOIN_GRACE", "REPORT_WINDOW", "ElectionMixin"]

INIT_TICKS = 1000
"""UAVs accept UAV parents only before this tick (5.3.2 item 4, 5.3.7)."""
HEIR_TIMEOUT = 400
"""Ticks an orphan waits for its elected heir before electing the next (new; derived from
the heir's worst flight to the old brain's place, 0.75 m at 0.14 m/s = 135 ticks, x 3)."""
JOIN_GRACE = 10
"""Ticks a new root ignores denies, so that its sub-tree learns the new brain id first and
cannot invite it back in as a cycle (new)."""
REPORT_WINDOW = 10
"""Ticks a root accepts the recruit of a UAV it reported for duty to (new: report, recruit
and ack take 3 ticks on the default network; the margin covers latency)."""


def _d2(a, b) -> float:
    return (a[0] - b[0]) ** 2 + (a[1] - b[1]) ** 2


class ElectionMixin:
    """Joining, orphaning and brain election (a part of :class:`~.protocol.SoNS`)."""

    def _heirs(self, u: str) -> tuple[str, ...]:
        st = self.uav[u]
        if st.parent is None:
            return tuple(sorted((c for c, ch in st.children.items() if ch.kind == UAV),
                                key=self.rank.get))
        return st.heirs

    def _set_brain(self, u: str, brain: str, heirs: tuple[str, ...]) -> None:
        st = self.uav[u]
        if brain != st.brain:
            st.brain = brain
            for c, ch in st.children.items():
                if ch.kind == ROBOT:
                    self._send(u, c, "brain", brain)
        st.heirs = heirs

    def _become_root(self, u: str, may_rejoin: bool) -> None:
        st = self.uav[u]
        st.parent = None
        st.brain = u
        st.silence = 0
        st.pending = None
        st.reported.clear()
        st.may_rejoin = may_rejoin
        st.grace_until = self.tick + JOIN_GRACE
        st.origin = (0.0, 0.0)
        if st.gene is not self.gene:
            self._set_gene(u, self.gene)

    def _orphan(self, u: str) -> None:
        """Parent silent for LOST_TICKS: leave it and elect whom to follow."""
        st = self.uav[u]
        old_parent, old_brain, heirs = st.parent, st.brain, st.heirs
        self._send(u, old_parent, "lost_bye")
        self._become_root(u, may_rejoin=True)
        if old_parent == old_brain:
            st.candidates = list(heirs)
        else:
            st.candidates = [old_brain] + [h for h in heirs if h != old_brain]
        st.waiting = 0
        st.lost_brain = old_brain
        self._follow_candidate(u)

    def _follow_candidate(self, u: str) -> None:
        """Become the brain if ``u`` heads its own candidate list (or the list is empty)."""
        st = self.uav[u]
        if not st.candidates or st.candidates[0] == u:
            st.candidates = []
            st.may_rejoin = False
            self.brain_changes.append((self.tick, st.lost_brain, u))
            if self.on_new_brain is not None:
                self.on_new_brain(u, st.lost_brain)

    def _elect_timeout(self, u: str) -> None:
        st = self.uav[u]
        if st.parent is not None or not st.candidates:
            return
        st.waiting += 1
        if st.waiting >= HEIR_TIMEOUT:
            st.candidates.pop(0)
            st.waiting = 0
            self._follow_candidate(u)

    def _may_join(self, u: str, brain: str) -> bool:
        """Whether root ``u`` may join the tree of ``brain`` now."""
        st = self.uav[u]
        if st.parent is not None or brain == u or self.tick < st.grace_until:
            return False
        if st.lost_brain and brain == st.lost_brain:
            return True  # the brain it gave up for lost is alive (a false alarm): rejoin
        if st.candidates:
            return brain == st.candidates[0]
        if st.may_rejoin:
            return False
        return self.tick < INIT_TICKS and self.rank.get(brain, 1 << 30) < st.rank

    def _join(self, u: str, denies) -> None:
        """Report for duty to the parent of a robot that denied ``u``, if ``u`` may join.

        Several robots may name different parents of a tree ``u`` may join; not all of
        them have a free UAV branch. ``u`` reports to the one it reported to least
        recently (ties: deny order), so a full parent does not hold it back for good.
        An "invite" from a UAV (:meth:`_invite_roots`) counts as a deny naming it.
        """
        st = self.uav[u]
        options: list[str] = []
        for m in denies:
            parent, brain = m.payload
            if parent is None or parent == u or parent in st.children or parent in self.robot:
                continue
            if not options and self._invite(u, parent, brain):
                continue
            if parent not in options and self._may_join(u, brain):
                options.append(parent)
        if not options:
            return
        never = -(1 << 30)
        parent = min(options, key=lambda p: st.reported.get(p, never))
        st.pending = parent
        st.reported[parent] = self.tick
        self._send(u, parent, "reportForDuty", self._report(u))

    def _invite(self, u: str, parent: str, brain: str) -> bool:
        """An elected brain meets the tree of a former sibling: recruit its root.

        The orphan root may see only its own robots, so it would never be denied by one
        of the new brain's; the new brain, denied by one of the orphan's, recruits it.
        """
        st = self.uav[u]
        if (st.parent is not None or st.candidates or not st.lost_brain
                or brain != parent or brain not in st.heirs
                or self._free_uav_branches(u) <= 0 or self.tick < st.grace_until):
            return False
        if st.invited.get(parent, -1 << 30) > self.tick - LOST_TICKS:
            return True
        st.invited[parent] = self.tick
        self._send(u, parent, "recruit", st.brain)
        return True

    def _accept_uav_parent(self, u: str, recruits) -> None:
        st = self.uav[u]
        if st.parent is not None:
            return
        elected = st.candidates[0] if st.candidates else None
        never = -(1 << 30)
        for m in recruits:
            asked = (m.sender == st.pending
                     or self.tick - st.reported.get(m.sender, never) <= REPORT_WINDOW)
            if (asked or m.sender == elected) and self._may_join(u, m.payload):
                st.parent, st.pending, st.candidates = m.sender, None, []
                st.may_rejoin, st.origin = False, (0.0, 0.0)
                st.silence = 0
                self._set_brain(u, m.payload, st.heirs)
                self._send(u, m.sender, "ack")
                return

    def _answer_reports(self, u: str, reports) -> None:
        """Recruit reporting UAVs into free UAV branches (a robot both see is needed).

        With more reporters than free branches, the reporters nearest the free branches
        are taken (nearest-first matching), so that a UAV does not fly across the
        formation to a branch meant for another (a scaling choice; the reference has at
        most as many reporters as branches).

        In a balanced tree's warm-up (``join_radius`` set) a UAV of the tree that takes
        a reporting root into no branch denies it as a robot would, naming its own
        parent: the root reports there next, and so climbs the tree to the UAV whose
        free branch it is in (new; :meth:`_redirect`).
        """
        taken = self._take_reporters(u, reports)
        if self.join_radius is not None and reports:
            self._redirect(u, reports, taken)

    def _redirect(self, u: str, reports, taken) -> None:
        """Deny the reporting roots ``u`` did not take, naming its parent (warm-up of a
        balanced tree): a root that sees only robots of a UAV without a free branch for
        it (a leaf of the tree next to it) would otherwise report there until the
        warm-up ends and never join (the tree at 256 robots, seed 1: u43)."""
        st = self.uav[u]
        if st.parent is None or self.tick >= INIT_TICKS or self._still_joining(u):
            return
        for v in reports:
            if v not in taken and v not in st.children and v != st.parent:
                self._send(u, v, "deny", (st.parent, st.brain))

    def _take_reporters(self, u: str, reports) -> set[str]:
        """The reporters :meth:`_answer_reports` recruits (the recruits sent)."""
        st = self.uav[u]
        free = self._free_uav_branches(u)
        if free <= 0 and not st.reporters and not reports:
            return set()
        cands = []
        for v, (sightings, *_info) in reports.items():
            if v in st.children or v == st.parent:
                continue
            pose = self._relative_pose(u, sightings)
            if pose is not None:
                cands.append((v, pose))
        recent = st.reporters
        for v in [v for v, (t, _) in recent.items() if self.tick - t > REPORT_WINDOW
                  or v in st.children or v == st.parent]:
            del recent[v]
        for v, pose in cands:
            recent[v] = (self.tick, pose)
        if free <= 0 or self._still_joining(u):
            return set()
        if self.join_radius is not None and self.tick < INIT_TICKS:
            cands = self._near_free_branches(u, cands)
        now = {v for v, _ in cands}
        others = [(v, pose) for v, (_, pose) in recent.items() if v not in now]
        if len(cands) + len(others) > free:  # a reporter of the last ticks may be nearer
            picked = {v for v, _ in self._nearest_reporters(u, cands + others, free)}
            cands = [c for c in cands if c[0] in picked]
        for v, _ in cands[:free]:
            self._send(u, v, "recruit", st.brain)
        return {v for v, _ in cands[:free]}

    def _invite_roots(self, u: str, denies) -> None:
        """In a balanced tree's warm-up, invite the root UAV whose robot near a free UAV
        branch of ``u`` denied it: that UAV is where ``u``'s missing child belongs.

        The child is a root holding the robots of its own cell; it need not see a robot
        of ``u`` (a parent flies high and sees its children's robots, a child does not
        see its parent's), so ``u`` recruits the root itself, which reports for duty and
        is taken into the branch as any reporter (new; reference 6: a parent and its
        child see the same robots)."""
        st = self.uav[u]
        if (self.join_radius is None or self.tick >= INIT_TICKS or not denies
                or self._free_uav_branches(u) <= 0 or self._still_joining(u)):
            return
        spots = [t for k, (kind, t) in self.slots(u).items() if kind == UAV and k not in st.holder]
        seen, r2 = self.seen[u], ADOPT_REACH * ADOPT_REACH
        mine = self.rank.get(st.brain, 1 << 30)
        for m in denies:
            root, brain = m.payload
            if (root is None or root != brain or root not in self.uav or root == u
                    or root in st.children or self.rank[root] <= mine):
                continue
            p = seen.get(m.sender)
            if p is None or not any(_d2(t, p) <= r2 for t in spots):
                continue
            if st.invited.get(root, -1 << 30) > self.tick - LOST_TICKS:
                continue
            st.invited[root] = self.tick
            self._send(u, root, "invite", (u, st.brain))

    def _still_joining(self, u: str) -> bool:
        """A root that will itself join a brain of lower rank (the warm-up rule), or a new
        child that has not yet received its branch, takes no UAV children meanwhile: the
        tree then grows from u0 outward, each UAV joining the neighbour already in it
        with its branch known, rather than as sub-trees rooted anywhere whose branches are
        re-dealt when they merge (a scaling choice: a dealt-out UAV may find no free
        branch within sight)."""
        st = self.uav[u]
        if st.parent is not None:  # a new child still holds the whole gene until "branch"
            return st.gene is self.gene and self.uav[u].rank > 0 and not st.lost_brain
        return st.rank > 0 and self.tick < INIT_TICKS and not st.lost_brain

    def _near_free_branches(self, u: str, cands: list) -> list:
        """The reporters within ``join_radius`` of a free UAV branch of ``u``."""
        st = self.uav[u]
        spots = [t for k, (kind, t) in self.slots(u).items() if kind == UAV and k not in st.holder]
        r2 = self.join_radius ** 2
        return [c for c in cands if any(_d2(t, c[1]) <= r2 for t in spots)]

    def _nearest_reporters(self, u: str, cands: list, free: int) -> list:
        """The ``free`` reporters nearest the free UAV branches, in report order."""
        st = self.uav[u]
        slots = self.slots(u)
        open_ = [k for k, (kind, _) in slots.items() if kind == UAV and k not in st.holder]
        for ch in st.children.values():  # UAV children still without a branch take theirs
            if ch.kind == UAV and ch.key is None and open_:
                open_.remove(min(open_, key=lambda k: _d2(slots[k][1], ch.pose)))
        order = {k: i for i, k in enumerate(slots)}
        pairs = sorted((_d2(slots[k][1], pose), order[k], i, k)
                       for k in open_ for i, (_, pose) in enumerate(cands))
        taken_k, taken_i = set(), set()
        for _, _, i, k in pairs:
            if k in taken_k or i in taken_i or len(taken_i) == free:
                continue
            taken_k.add(k)
            taken_i.add(i)
        return [c for i, c in enumerate(cands) if i in taken_i]

    def _free_uav_branches(self, u: str) -> int:
        st = self.uav[u]
        return st.gene.n_uav_branches - [ch.kind for ch in st.children.values()].count(UAV)
