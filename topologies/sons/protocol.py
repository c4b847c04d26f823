"""The self-organising nervous system (SoNS): a tree built and kept by messages.

Every node runs the same protocol over the modelled network (reference 5.3.2, 5.3.7, 6);
nothing here reads another node's state, only its own, its camera sightings and its inbox.
:class:`SoNS` is the protocol; its parts live in one module each: links and the confirmed
tree (:mod:`.links`), joining and brain election (:mod:`.election`), child-UAV poses
(:mod:`.pose`), slots (:mod:`.slots`) and rebalancing (:mod:`.rebalance`).

Recruitment
    Each UAV sends "recruit" (with its brain id) to every robot it sees that is not its
    child. An unparented robot acks the first recruit in its inbox (inbox order is send
    order, UAVs step in creation order, so u0 wins what it sees) and "deny"s the others
    with its parent and brain ids. A root UAV that gets a deny naming a brain it may join
    sends "reportForDuty" (its sightings) to that robot's parent; the parent recruits it
    if they share a seen robot and it has a free UAV branch; the UAV acks. A UAV with a
    recruiting reach (a balanced tree's high UAV) recruits only the robots within it, and
    those another UAV announced as handed on to it ("incoming", :mod:`.rebalance`).
Brain
    Each UAV sends its UAV children "brain": the brain id and the heirs (the brain's UAV
    children in creation order), on change and every ``BRAIN_REFRESH`` ticks.
Loss
    A parent dismisses a robot unseen for ``LOST_TICKS`` ticks ("lost_dismiss"), and a UAV
    child without a robot seen by both, or without a report, for ``LOST_TICKS`` ticks. A
    child that hears nothing from its parent for ``LOST_TICKS`` ticks leaves ("lost_bye").
"""

from __future__ import annotations

import numpy as np

from ..gene import ROBOT, UAV, Branch
from .election import ElectionMixin
from .links import LinksMixin
from .nodes import LOST_TICKS, Child, RobotNode, Sighting, UavNode
from .pose import PoseMixin
from .rebalance import RebalanceMixin
from .slots import SlotsMixin, view_margin

__all__ = ["BRAIN_REFRESH", "RECRUIT_BACKOFF", "SoNS"]

RECRUIT_BACKOFF = 10
"""Ticks a UAV does not recruit a robot that denied it naming the UAV's own brain (new,
a traffic saving: such a robot is already in the tree; 0 recruits every tick)."""
BRAIN_REFRESH = 25
"""Ticks between repeats of an unchanged "brain" message (new: it is sent on change, and
repeated so that a lost one is made good on a lossy network)."""


class SoNS(LinksMixin, ElectionMixin, PoseMixin, SlotsMixin, RebalanceMixin):
    """The SoNS protocol of every node, run over ``network``
    (a :class:`commsim.network.network.Network`).

    Parameters
    ----------
    network : Network
        Where messages go; its ``link`` should be :meth:`has_link`.
    uavs, robots : list of str
        Node ids in creation order (u0, u1, ...; r0, r1, ...).
    gene : Branch
        The target structure; every UAV carries it and uses it while it is a brain.
    recruit_backoff : int
        Ticks a robot of the UAV's own tree is not recruited again after its deny.
    pose_from : {"all", "first"}
        A child UAV's pose from every robot both see (averaged) or from the first only.
    pose_alignment : {"aligned", "current"}
        Pair the child's report with this UAV's frame of the same tick, or of this tick.
    recruit_reach : dict, optional
        UAV -> how far (m) from its place and its free UAV branches it recruits robots
        (UAVs not listed recruit every robot they see).
    join_radius : float, optional
        In the warm-up, a reporting UAV is taken only into a free branch this close (m).
    congestion_backoff : bool
        A UAV whose own send queue is backed up recruits each robot at most once per
        ``recruit_backoff`` ticks (False: every tick, as with no queue).

    Examples
    --------
    A tree is a forest from the start (every UAV its own root):

    >>> from commsim.network.network import Network
    >>> from commsim.config.scenario import NetworkConfig
    >>> from commsim.topologies.caterpillar import original_gene
    >>> s = SoNS(None, ["u0", "u1"], ["r0"], original_gene())
    >>> s.check_invariants(); s.brains()
    ['u0', 'u1']
    """

    def __init__(self, network, uavs: list[str], robots: list[str], gene: Branch,
                 recruit_backoff: int = RECRUIT_BACKOFF, pose_from: str = "first",
                 pose_alignment: str = "aligned",
                 recruit_reach: dict[str, float] | None = None,
                 join_radius: float | None = None, congestion_backoff: bool = True):
        self.net = network
        self.pose_from = pose_from
        self.robot_number = {r: int(r[1:]) for r in robots}
        """Robot id -> its number (``"r12"`` -> 12), the order of ``pose_from="first"``."""
        self.pose_alignment = pose_alignment
        self.moved: dict[str, tuple[float, float]] = {}
        """UAV -> its body-frame displacement over the last tick (set by the controller)."""
        self.recruit_backoff = recruit_backoff
        self._backlog = getattr(network, "backlog", None) if congestion_backoff else None
        """The network's :meth:`~commsim.network.network.Network.backlog`, when a UAV whose
        send queue is backed up recruits each robot at most once per ``recruit_backoff``
        ticks (else None)."""
        self.join_radius = join_radius
        """In the warm-up a parent takes a reporting UAV only into a free branch this close
        to it (m); None: any free branch (the nearest reporters first)."""
        self._column_memo: dict[str, tuple] = {}
        """UAV -> (slot table, its multi-rank columns), for the rank swap."""
        self.handup_wait: int | None = None
        """Ticks a robot handed up to the parent waits at the point it was sent to before
        its UAV makes it a spare again (:data:`~.rebalance.HANDUP_WAIT`); None: it waits
        until the parent takes it."""
        self.own_step: dict[str, tuple[float, float]] = {}
        """UAV -> its own body-frame displacement between its last two camera frames, for
        UAVs that keep hidden robots (set by the controller each tick; empty: unknown)."""
        self.above: dict[str, tuple[tuple[float, float, float], dict[str, Sighting]]] = {}
        """UAV -> its pose in its parent's body frame and the parent's sightings, as the
        parent sent them down this tick (set by the controller; absent: nothing came). A
        UAV places a robot child it does not see from them
        (:meth:`~.pose.PoseMixin._locate_above`)."""
        self.view: dict[str, tuple[float, float, float]] = {}
        """UAV -> half extents (body x, body y) and disc radius (m) of where it sees a tag:
        such a UAV keeps an unseen robot child that cannot have left its view
        (:meth:`~.pose.PoseMixin.hidden`); UAVs not listed give it up after
        ``LOST_TICKS`` ticks."""
        self.hold_box: dict[str, tuple[float, float, float]] = {}
        """UAV -> half extents (body x, body y) and disc radius (m) of where it holds a
        spare robot child (:meth:`~.slots.SlotsMixin.target_of`); UAVs not listed hold a
        spare where they first found it spare."""
        self.recruit_box: dict[str, tuple[float, float, float]] = {}
        """UAV -> half extents (body x, body y) and disc radius (m) of where it recruits a
        robot another UAV hands on to it (:data:`~.pose.RECRUIT_MARGIN` inside its view;
        the other UAV announces it, "incoming"): one taken on the edge of its view can drop
        out of sight before its first drive, and then hears nothing and falls back, while
        the UAV that handed it on holds it until then. Free robots it recruits wherever it
        sees them, as do UAVs not listed, as the original does."""
        self.recruit_reach = dict(recruit_reach or {})
        """UAV -> how far (m) from its own place and its free UAV branches it recruits
        robots (UAVs not listed recruit every robot they see)."""
        self.gene = gene
        self.uav = {u: UavNode(u, k, gene) for k, u in enumerate(uavs)}
        self.robot = {r: RobotNode(r) for r in robots}
        self.rank = {u: k for k, u in enumerate(uavs)}
        self.dead: set[str] = set()
        self.seen: dict[str, dict[str, Sighting]] = {u: {} for u in uavs}
        self.prev_seen: dict[str, dict[str, Sighting]] = {u: {} for u in uavs}
        self.older_seen: dict[str, dict[str, Sighting]] = {u: {} for u in uavs}
        """The sightings of the frame before :attr:`prev_seen`: a robot's ack answers a
        recruit sent two frames back (:meth:`_new_robot_child`)."""
        self.brain_changes: list[tuple[int, str, str]] = []
        """(tick, old brain, new brain) for every election after a brain loss."""
        self.tick = 0
        self.report_assembly = True
        """Whether reports carry the sub-tree's :meth:`~.slots.SlotsMixin.assembled` flag
        (else False): only a brain waiting at the start reads it, and it costs a walk of
        the slots every report."""
        self.on_new_brain = None
        """Callback ``f(uav, old_brain)`` when a UAV elects itself brain after a loss."""


    # ---------------------------------------------------------------------- sensing
    def sense(self, tick: int, sightings: dict[str, dict[str, Sighting]]) -> None:
        """Camera step for every UAV (before any controller runs this tick).

        Parameters
        ----------
        tick : int
            The current tick.
        sightings : dict
            UAV id -> {robot id: :data:`~.nodes.Sighting`}: body-frame x, y (m) and relative
            tag yaw (radians) of each robot the UAV's camera detects now. A UAV that is absent
            saw nothing; a failed UAV sees nothing whatever is given.
        """
        self.tick = tick
        self.older_seen, self.prev_seen = self.prev_seen, self.seen
        self.seen = {u: {} if u in self.dead else sightings.get(u, {}) for u in self.uav}

    def _send(self, a: str, b: str, kind: str, payload=None) -> None:
        if a not in self.dead:
            self.net.send(a, b, kind, payload)

    def _send_many(self, a: str, bs: list[str], kind: str, payloads: list) -> None:
        """:meth:`_send` to each of ``bs`` in order (one network call when it batches)."""
        if a in self.dead:
            return
        many = getattr(self.net, "send_many", None)
        if many is not None:
            many(a, bs, kind, payloads)
        else:
            for b, p in zip(bs, payloads, strict=True):
                self.net.send(a, b, kind, p)

    # ------------------------------------------------------------------- UAV protocol
    def uav_step(self, u: str, inbox) -> None:
        """One UAV's protocol step: read its tree messages, then send its own.

        Parameters
        ----------
        u : str
            The UAV's id; a failed UAV does nothing.
        inbox : sequence of Message
            The messages delivered to ``u`` this tick.
        """
        if u in self.dead:
            return
        st = self.uav[u]
        heard, denies, recruits, reports = self._read(u, inbox)
        if st.parent is not None and not heard:
            st.silence += 1
            if st.silence >= LOST_TICKS:
                self._orphan(u)
        elif st.parent is not None:
            st.silence = 0
        self._accept_uav_parent(u, recruits)
        self._track_children(u, reports)
        self._answer_reports(u, reports)
        self._invite_roots(u, denies)
        self._join(u, denies)
        self._elect_timeout(u)
        self._assign_slots(u)
        self._rebalance(u)
        self._recruit(u)
        if st.parent is not None:
            self._send(u, st.parent, "reportForDuty", self._report(u))
        info = (st.brain, self._heirs(u))
        for c, ch in st.children.items():
            if ch.kind == UAV and (ch.told != info or self.tick % BRAIN_REFRESH == 0):
                ch.told = info
                self._send(u, c, "brain", info)

    def _read(self, u: str, inbox) -> tuple[bool, list, list, dict]:
        """Handle the tree messages that need no reply; return whether the parent was
        heard, and the denies, UAV recruits and reports to act on."""
        st = self.uav[u]
        heard = False
        denies = []
        recruits = []
        reports = {}
        for m in inbox:
            if m.sender == st.parent:
                heard = True
            k = m.kind
            if k == "ack":
                st.incoming.discard(m.sender)
                if m.sender not in st.children and m.sender != st.parent:
                    if m.sender[0] == "u":
                        st.children[m.sender] = Child(UAV)
                    elif self._new_robot_child(u, st, m.sender):
                        self._send(u, m.sender, "brain", st.brain)
            elif k == "deny":
                denies.append(m)
                st.incoming.discard(m.sender)  # not handed on to me (any more)
                if m.payload[1] == st.brain:
                    st.kin[m.sender] = self.tick  # a robot of my own tree
            elif k == "invite":
                denies.append(m)  # a UAV of a tree: report for duty to it
            elif k == "reportForDuty":
                reports[m.sender] = m.payload
            elif k == "recruit":
                recruits.append(m)
            elif k == "brain":
                if m.sender == st.parent:
                    self._set_brain(u, m.payload[0], m.payload[1])
            elif k == "branch":
                if m.sender == st.parent:
                    self._set_gene(u, m.payload)
            elif k in ("lost_bye", "assign_bye"):
                self._drop_child(st, m.sender)
            elif k == "lost_dismiss":
                if m.sender == st.parent:
                    self._become_root(u, may_rejoin=False)
            elif k == "assign":
                if m.sender == st.parent:
                    self._hand_up(u, m.payload)
            elif k == "incoming":
                st.incoming.add(m.payload)
                st.kin.pop(m.payload, None)  # its last deny is out of date
        return heard, denies, recruits, reports

    def _new_robot_child(self, u: str, st: UavNode, r: str) -> bool:
        """Take robot ``r``, which acked ``u``'s recruit, as a child; return whether it was
        taken.

        A UAV that keeps hidden robots (one with a :attr:`view`) starts the record from
        its latest sighting of the robot (this frame's, or one of the two before, from
        which the recruit the ack answers was sent), as unseen since then; it gives up a
        robot it saw in none of them at once ("lost_dismiss"), as it would after
        ``LOST_TICKS`` unseen ticks. Other UAVs start every record at their own place,
        unseen, as the original does: the camera sets it, or the robot is dismissed after
        ``LOST_TICKS`` unseen ticks, undriven.
        """
        if u not in self.view:
            st.children[r] = Child(ROBOT)
            return True
        for lost, frame in enumerate((self.seen[u], self.prev_seen[u], self.older_seen[u])):
            pose = frame.get(r)
            if pose is not None:  # _track_children counts this tick as unseen if it is
                st.children[r] = Child(ROBOT, lost=max(lost - 1, 0), pose=pose)
                return True
        self._send(u, r, "lost_dismiss")
        return False

    def _report(self, u: str) -> tuple:
        """reportForDuty payload: sightings, unfilled robot slots of the sub-tree (own
        first), spare robots, how many of those slots are its own, and whether its whole
        sub-tree is assembled (:meth:`~.slots.SlotsMixin.assembled`)."""
        needs, own, spare = self._report_counts(u)
        return (self.seen[u], [p for p, _ in needs], spare, own,
                self.report_assembly and self.assembled(u))

    def _drop_child(self, st: UavNode, c: str) -> None:
        ch = st.children.pop(c, None)
        if ch is not None and ch.key is not None and st.holder.get(ch.key) == c:
            del st.holder[ch.key]
            st.rev += 1

    def _track_children(self, u: str, reports) -> None:
        st = self.uav[u]
        seen = self.seen[u]
        gone = []
        for c, ch in st.children.items():
            if ch.kind == ROBOT:
                sc = seen.get(c)
                if sc is not None:
                    ch.lost, ch.pose = 0, sc
                else:
                    ch.lost += 1
                    if self.own_step:
                        self._dead_reckon(u, ch)
                        if not self._locate_below(st, ch, c, reports) and self.above:
                            self._locate_above(u, ch, c)
            else:
                rep = reports.get(c)
                pose = self._relative_pose(u, rep[0]) if rep is not None else None
                if pose is None:
                    ch.lost += 1
                else:
                    ch.lost, ch.pose, ch.need, ch.spare, ch.own, ch.complete = 0, pose, *rep[1:5]
            if ch.lost >= LOST_TICKS and not (ch.kind == ROBOT and self.hidden(u, ch)):
                gone.append(c)
        for c in gone:
            self._send(u, c, "lost_dismiss")
            self._drop_child(st, c)

    def _recruit(self, u: str) -> None:
        st = self.uav[u]
        quiet = self.tick - self.recruit_backoff
        children, kin, never = st.children, st.kin, -1 << 30
        targets = [r for r in self.seen[u] if r not in children and kin.get(r, never) <= quiet]
        backed_up = bool(targets) and self._backlog is not None and self._backlog(u)
        if backed_up:  # each robot at most once per recruit_backoff ticks
            last = st.recruited
            targets = [r for r in targets if last.get(r, never) <= quiet]
        box = self.recruit_box.get(u)
        if box is not None and st.incoming and targets:  # a robot handed on: where it can
            seen, incoming = self.seen[u], st.incoming     # keep it (its UAV holds it)
            targets = [r for r in targets
                       if r not in incoming or view_margin(seen[r][0], seen[r][1], box) >= 0]
        reach = self.recruit_reach.get(u)
        if reach is not None and targets:
            incoming = st.incoming
            if incoming:  # robots handed on to it are recruited wherever they are seen
                near = set(self._within_reach(u, [r for r in targets if r not in incoming],
                                              reach))
                targets = [r for r in targets if r in incoming or r in near]
            else:
                targets = self._within_reach(u, targets, reach)
        if backed_up:  # marked only when recruited: one out of reach may come into it
            for r in targets:
                last[r] = self.tick
        if targets:  # one send per robot, in one call
            self._send_many(u, targets, "recruit", [st.brain] * len(targets))

    def sees_far(self, u: str) -> bool:
        """Whether ``u`` watches a whole segment of the formation (a high UAV, which
        recruits within a reach only): it drives a robot straight to a slot deep in its
        sub-tree, where a low UAV relays it a cell at a time.

        Parameters
        ----------
        u : str
            A UAV id.

        Returns
        -------
        bool
            True when ``u`` has a recruiting reach of its own (a high UAV).
        """
        return u in self.recruit_reach

    def _within_reach(self, u: str, robots: list[str], reach: float) -> list[str]:
        """The robots seen within ``reach`` of ``u``'s place, of a free UAV branch of it or
        of a slot its sub-tree needs filled.

        A UAV that sees far (a balanced tree's high UAV) recruits only the robots it may
        drive, and those where its missing children belong: their robots deny it, the
        children report for duty and fill its branches (new; a scaling choice).
        """
        if not robots:  # nothing to test: the points (a pass over the slots) not needed
            return []
        st = self.uav[u]
        ox, oy = st.origin
        points = [(ox, oy)] + [t for k, (kind, t) in self.slots(u).items()
                               if kind == UAV and k not in st.holder]
        points += self._need(u)  # where robots handed to it are driven
        seen = self.seen[u]
        xy = np.array([seen[r][:2] for r in robots])
        p = np.array(points)
        d2 = (xy[:, None, 0] - p[None, :, 0]) ** 2 + (xy[:, None, 1] - p[None, :, 1]) ** 2
        near = (d2 <= reach * reach).any(axis=1).tolist()  # the plain loop's sums, as arrays
        return [r for r, n in zip(robots, near, strict=True) if n]

    # ----------------------------------------------------------------- robot protocol
    def robot_step(self, r: str, inbox) -> None:
        """One ground robot's protocol step.

        Parameters
        ----------
        r : str
            The robot's id; a failed robot does nothing.
        inbox : sequence of Message
            The messages delivered to ``r`` this tick; the recruits and its parent's messages
            count, others are ignored.
        """
        if r in self.dead:
            return
        st = self.robot[r]
        if len(inbox) == 1 and st.parent is not None:  # the usual tick: the parent's drive
            m = inbox[0]
            if m.sender == st.parent and m.kind == "drive":
                st.silence = 0
                return
        heard = False
        recruits = []
        for m in inbox:
            if m.sender == st.parent:
                heard = True
            k = m.kind
            if k == "recruit":
                recruits.append(m)
            elif m.sender != st.parent:
                continue
            elif k == "brain":
                st.brain = m.payload
            elif k == "lost_dismiss":
                st.parent = st.brain = st.assign_to = None
            elif k == "assign":
                st.assign_to = m.payload
        if st.parent is not None:
            if heard:
                st.silence = 0
            else:
                st.silence += 1
                if st.silence >= LOST_TICKS:
                    self._send(r, st.parent, "lost_bye")
                    st.parent = st.brain = st.assign_to = None
        if not recruits:
            return
        take = None
        if st.parent is None:
            take = recruits[0]
        elif st.assign_to is not None:
            take = next((m for m in recruits if m.sender == st.assign_to), None)
            if take is not None:
                self._send(r, st.parent, "assign_bye")
        if take is not None:
            st.parent, st.brain, st.assign_to, st.silence = take.sender, take.payload, None, 0
            self._send(r, take.sender, "ack")
        for m in recruits:
            if m is not take and m.sender != st.parent:
                self._send(r, m.sender, "deny", (st.parent, st.brain))
