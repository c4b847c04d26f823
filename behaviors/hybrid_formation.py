"""Hybrid formation (reference 5.3): low UAVs in a SoNS caterpillar tree drive a line abreast.

Three UAVs (8 robots) fly at 0.3 m with the 75 px camera and see about 2.0 x 1.72 m
each. The tree is built and kept by messages (:mod:`commsim.topologies.sons.protocol`) during 1000
unrecorded warm-up ticks, so faults and network conditions act on it. Every tick each
UAV, in creation order:

1. runs its SoNS protocol step (recruitment, branches, loss, election);
2. moves: a brain (a root of the tree) runs the reactive boustrophedon
   (:class:`~.formation.brain.BrainSweep`); a child UAV flies at 0.14 m/s along the
   unit vector of its parent's last "drive" (decaying by 0.1 per silent tick);
3. drives its children: one "drive" per child it sees (2 px deadband robots, 1 px
   UAVs), the lane-keeping nudges (the brain only when not shifting), the robot-robot
   traffic rule ("avoid"/"avoid2") and, for the brain while shifting, "normal" to every
   robot it sees; "reverseMove" to its UAV children when the travel direction flips.

Then every robot runs its SoNS step and, if it has a parent, the connected-robot rules
(:class:`~.formation.robot.FormationRules`, s = 15, clamp 10, 3 cm rays), otherwise
the random walk (rule set RW, s = 20, clamp 7).

Quirks of the original, reproduced by default:

* ``fix_traffic_rule_south`` (False): non-brain UAVs issue no avoid/avoid2 while the
  formation moves south (reference 10.2 item 10).
* The rally-point tweak bug (10.2 item 11) shifts the target by +0.5 px: negligible,
  not modelled.

New beyond the original: a brain that fails is replaced (brain election,
:mod:`commsim.topologies.sons.election`). The heir takes over the sweep state it last
heard in its parent's "drive" (phase, direction, pass, counters, advanced by the ticks it
missed) and flies to the old brain's place (known from its own pose in that drive), where
the brain's slots are centred; the other orphans keep moving with the sweep and re-join
when they see a robot of the heir's tree. Robots of a failed UAV fall back to the random
walk until re-recruited.

General N (reference 9): :func:`commsim.topologies.caterpillar.line_gene` (1 + ceil((N - 4)/2)
UAVs), lanes and shifts of :func:`~.formation.brain.sweep_for`; the trial ends when the
brain has hovered 200 ticks after its last border detection. For the study's 8 robots
on the 4 m field the original gene is used and the run ends at tick 5101 (T = 4101,
reference 7.5) unless ``fixed_end`` is False.
"""

from __future__ import annotations

import math
from array import array
from typing import Any

import numpy as np

from commsim.config.options import Option
from commsim.config.scenario import STUDY_FIELD
from commsim.engine.approach import Approach, Installation
from commsim.engine.registry import register
from commsim.physics.camera import TagDetector, detect_all
from commsim.physics.kinematics import DT
from commsim.physics.world import UAVs
from commsim.topologies.balanced import DEFAULT_BRANCHING, balanced_gene
from commsim.topologies.caterpillar import caterpillar_gene, original_gene
from commsim.topologies.gene import UAV
from commsim.topologies.sons.pose import RECRUIT_MARGIN
from commsim.topologies.sons.protocol import RECRUIT_BACKOFF, SoNS
from commsim.topologies.sons.rebalance import HANDUP_WAIT
from commsim.topologies.sons.slots import inside_view

from .boundary import reflect
from .formation.altitude import (
    LOW_CAMERA,
    LOW_REACH,
    TREE_CAMERA,
    altitude,
    ground_px,
    window_for,
)
from .formation.brain import (
    FRONT_WINDOW_HYBRID,
    REAR_WINDOW_HYBRID,
    BrainSweep,
    assembly_wait,
    brain_start,
    led_lines,
    sweep_for,
)
from .formation.constants import SMALL_N, WARMUP_TICKS, on_larger_fields
from .formation.drive import (
    ADJUST_PX,
    ROBOT_DEADBAND_PX,
    TRAFFIC_PX_HYBRID,
    UAV_DEADBAND_PX,
    SlotDriver,
    any_close_pair,
    any_pair_within,
    send_drives,
)
from .formation.meter import SAMPLE_EVERY, HierarchyMeter
from .formation.reflection import SOUTH_EXIT, FormationBoundary, south_exit_every_pass
from .formation.robot import (
    DRIVE_DECAY,
    TURN_THROUGH_CONTACT_HELP,
    FormationRules,
    parse_orders,
    prox_rows,
)
from .formation.slots import (
    SLOT_SPACING,
    detour,
    formation_slots_px,
    rank_sizes,
    start_box,
)
from .placement import scatter
from .rules import RandomWalkRules

__all__ = ["CHILD_START_DY", "FIXED_END_STEP", "JOIN_RADIUS", "MIN_OBSTACLE", "MIN_ROBOT",
           "ORIGINAL_UAV_XY", "SHAPES", "SHORT_HOLD", "STAMP_KEEP", "START_BAND", "TAG_MARGIN",
           "UAV_SPEED", "UAV_YAW", "UAV_Z", "HybridFormation"]

UAV_Z = 0.3
"""Body altitude of the hybrid UAVs (reference 5.3.1)."""
UAV_YAW = math.pi / 2
"""Yaw 90 deg: body +x north, body +y west (reference 5.3.1)."""
ORIGINAL_UAV_XY = ((1.00, -2.08), (1.50, -2.11), (0.80, -2.11))
"""Start of quadcopter0-2 (reference 5.3.1)."""
CHILD_START_DY = -0.03
"""Child UAVs start 3 cm south of the brain (reference 5.3.1: -2.11 vs -2.08)."""
START_BAND = (0.5, -0.1)
"""Robots start in y in [-2.5, -1.9]: 0.5 m south of the edge to 0.1 m inside (5.3.1)."""
MIN_OBSTACLE = 0.10
MIN_ROBOT = 0.10
"""Start spacing from obstacle centres and other robots (reference 5.3.1)."""
UAV_SPEED = 0.14
"""Child UAVs fly at 0.14 m/s toward their slot, bang-bang (reference 5.3.4)."""
STAMP_KEEP = 256
"""Ticks of send stamps each UAV keeps for the order age (an older order counts as sent
then: the age is a lower bound beyond this latency)."""
JOIN_RADIUS = 0.25
"""In the balanced tree a parent takes a reporting UAV into a free branch within half a
cell of it in the warm-up (every UAV starts on its own branch; a derived choice)."""
TAG_MARGIN = 0.014
"""Half the diagonal of a robot's 2 cm tag (m): a tag is seen whole only this far inside
the footprint's edges (reference 5.0)."""
SHORT_HOLD = 50
"""Ticks (2 s) a brain whose tree is short of robots waits with every robot it holds in
place and none on its way before it leaves the start anyway (a choice): long enough for a
robot that just dropped out of one view to be seen and recruited again."""
SPARE_MARGIN = 0.25
"""How far inside its view (m, one cell) a UAV holds a spare robot child on fields larger
than the study's (option ``spare_margin``; a derived choice)."""
SHAPES = ("caterpillar", "tree")
"""How the UAVs of the hybrid are linked (option ``shape``)."""
FIXED_END_STEP = 4101
"""The original stops after tick 5101, T = 4101, for 8 robots (reference 7.5)."""


def _shrunk(hx: float, hy: float, disc: float, m: float) -> tuple[float, float, float]:
    """A view (half extents and disc radius, m) less a margin ``m`` on every side."""
    return max(hx - m, 0.0), max(hy - m, 0.0), max(disc - m, 0.0)


@register
class HybridFormation(Approach):
    """SoNS caterpillar tree of low UAVs, robots in a line abreast (reference 5.3)."""

    name = "hybrid_formation"
    summary = "UAVs in a self-organising caterpillar tree drive a line abreast (reference 5.3)"
    ray_length = 0.03
    warmup_ticks = WARMUP_TICKS
    OPTIONS = {
        "south_exit": Option("auto", "which southward passes may leave the field south and "
                                     "come back in: 'last' (the original's loop function), "
                                     "'every' (derived), 'auto' ('last' on the 4 m field)",
                             choices=SOUTH_EXIT),
        "nudge_interrupts_turn": Option(False, "a lane-keeping nudge interrupts the robot's "
                                               "target-behind turn (the model before the "
                                               "formations were scaled)"),
        "turn_through_contact": Option(None, TURN_THROUGH_CONTACT_HELP, kind=bool),
        "fix_traffic_rule_south": Option(False, "child UAVs keep the robot traffic rule on the "
                                                "southward pass", source="fix"),
        "generated_gene": Option(False, "the derived line gene even for the study's 8 robots "
                                        "on 4 m"),
        "fixed_end": Option(True, "8 robots with the original gene stop at T = 4101, as the "
                                  "original does", source="original"),
        "recruit_backoff": Option(RECRUIT_BACKOFF, "ticks a UAV waits before recruiting a "
                                                   "robot again (0: every tick)", minimum=0),
        "congestion_backoff": Option(True, "a UAV whose send queue is backed up recruits "
                                           "each robot at most once per recruit_backoff "
                                           "ticks (false: every tick; "
                                           "with unlimited capacity nothing is queued and "
                                           "the rule never acts)"),
        "warmup_traffic_rule": Option(False, "the avoid/avoid2 traffic rule also before tick "
                                             "1000"),
        "shape": Option("caterpillar", "how the UAVs are linked: the study's caterpillar, or "
                                       "a balanced tree", choices=SHAPES),
        "branching": Option(DEFAULT_BRANCHING, "UAV children per UAV of the balanced tree",
                            minimum=2),
        "keep_hidden": Option(None, "a UAV keeps an unseen robot child that cannot have left "
                                    "its view (an obstacle hides its tag) and drives it from "
                                    "its last sighting shifted by the UAV's own motion, or "
                                    "from a child UAV's sighting; a robot that acks its "
                                    "recruit starts from the UAV's last sighting of it, "
                                    "or is given up when it saw it in none of its last 3 "
                                    "frames (false: dismissed after 3 "
                                    "unseen ticks, as the original; default: false on the "
                                    "study's 4 m field, true on larger fields)", kind=bool,
                              source="fix"),
        "spare_margin": Option(None, "how far inside its view (m) a UAV holds a spare robot "
                                     "child, which it found at the edge of its view (0: "
                                     "where it was found, which can be the edge, where the "
                                     "robot drops out of view; default: 0 on the study's "
                                     "4 m field, 0.25 on larger fields)", kind=float,
                               minimum=0.0),
        "recruit_inside": Option(None, "a UAV takes a robot another UAV hands on to it "
                                       "only once it sees it RECRUIT_MARGIN (0.029 m) "
                                       "inside its view, so that it is still in view at "
                                       "its first drive (the hand-off is announced, "
                                       "'incoming'; false: wherever it sees it, as the "
                                       "original; default: false on the study's 4 m "
                                       "field, true on larger fields)", kind=bool,
                                 source="fix"),
        "detour_inside": Option(None, "the waypoint behind the line a UAV sends a robot to "
                                      "lies inside its view (RECRUIT_MARGIN, 0.029 m, "
                                      "less the tag's margin), where it still sees the "
                                      "robot when it gets there (false: one pitch behind "
                                      "the rearmost rank wherever that is; default: "
                                      "false on the study's 4 m field, true on larger "
                                      "fields)", kind=bool, source="fix"),
        "parent_sightings": Option(None, "a UAV that keeps hidden robots (keep_hidden) places "
                                         "a robot child it does not see from its parent's "
                                         "sighting of it, which the parent sends down with "
                                         "its drive, heading included, so that the robot is "
                                         "not driven from a stale heading (false: from its "
                                         "last sighting; default: false on the study's 4 m "
                                         "field, true on larger fields)", kind=bool,
                                   source="fix"),
        "assembly_wait": Option(None, "ticks the brain may wait after the initialisation "
                                      "until every slot of its tree is filled (0: it leaves "
                                      "at tick 1000, as the original's fixed initialisation; "
                                      "default: 0 on the study's 4 m field, on larger fields "
                                      "the time to cross the formation at 0.07 m/s)",
                                kind=int, minimum=0),
    }

    # ------------------------------------------------------------------ construction
    def _original(self) -> bool:
        """The study's setup with the original gene (3 UAVs, 8 robots, 4 m field)."""
        return self.sim.scenario.is_study_size() and not self.opts["generated_gene"]

    def place(self):
        """Robots south of the first lane; UAVs as in the original or on their branches.

        Also builds the gene (the original's for the study's setup, else the derived one
        linked as option ``shape`` says), each UAV's altitude and camera, and the brain sweep
        and lanes.

        Returns
        -------
        robots : GroundRobots
            Scattered in the start band below the first lane (one cell deeper per rear rank).
        uavs : UAVs
            One per UAV of the gene, brain first.
        """
        sim = self.sim
        n = sim.scenario.robots
        self.ranks = len(rank_sizes(n, sim.field.width))
        self.gene = original_gene() if self._original() else self._gene(n, sim.field.width)
        self.sweep0, self.lanes, self.width = sweep_for(
            n, sim.field, FRONT_WINDOW_HYBRID, REAR_WINDOW_HYBRID)
        self.windows = (FRONT_WINDOW_HYBRID, REAR_WINDOW_HYBRID)
        band = (START_BAND[0] + (self.ranks - 1) * SLOT_SPACING, START_BAND[1])
        box = start_box(sim.field, self.lanes[0], self.width, band)
        robots = scatter(n, sim.rngs["placement"], box, sim.layout.xy, MIN_OBSTACLE,
                         MIN_ROBOT, centre_disc=True)
        if self._original():
            xy = np.array(ORIGINAL_UAV_XY)
        else:
            bx, by = brain_start(sim.field, self.lanes)
            # yaw 90 deg: body y (west positive) is world -x
            xy = np.array([[bx - oy, by + (ox + CHILD_START_DY if k else 0.0)]
                           for k, (ox, oy) in enumerate(self.gene.uav_offsets())])
        m = len(xy)
        self.view_of = {id(b): altitude(b) for _, b in self.gene.uav_branches()}
        """Branch (by identity) -> (altitude, camera) of the UAV that holds it."""
        views = [self.view_of[id(b)] for _, b in self.gene.uav_branches()]
        self.cameras = [cam for _, cam in views]
        uavs = UAVs(pos=xy.astype(float), yaw=np.full(m, UAV_YAW),
                    z=np.array([z for z, _ in views], dtype=float),
                    ids=[f"u{k}" for k in range(m)])
        return robots, uavs

    def _gene(self, n: int, field_width: float):
        """The derived gene of ``n`` robots (reference 9): the slots of the formation (one
        line abreast at one-cell pitch, or several ranks when the line does not fit the
        field, :func:`~.formation.slots.formation_slots_px`) in cells of four central
        columns for the brain and two for every other UAV, linked as a caterpillar or a
        balanced tree (option ``shape``)."""
        slots = formation_slots_px(n, field_width, 1.0, None)
        slots = [(float(x), float(y)) for x, y in slots.tolist()]
        if self.opts["shape"] == "tree":
            return balanced_gene(slots, self.opts["branching"])
        return caterpillar_gene(slots)

    def setup(self) -> Installation:
        """SoNS over the network, per-UAV sweeps and the per-robot rules.

        Returns
        -------
        Installation
            The :class:`~commsim.topologies.sons.protocol.SoNS` as topology; the default radio
            ranges with low UAVs only, else every node's range spans the field's diagonal plus
            1 m (a balanced tree's links span up to half the line).
        """
        sim = self.sim
        w = sim.world
        self.n, self.m = len(w.robots), len(w.uavs)
        self.rnodes = list(w.robots.ids)
        self.unodes = list(w.uavs.ids)
        self.tall = any(cam is not LOW_CAMERA for cam in self.cameras)
        """Whether any branch of the gene flies high (a balanced tree)."""
        # a balanced tree's UAVs start on their branches: each joins its own
        self.sons = SoNS(sim.network, self.unodes, self.rnodes, self.gene,
                         recruit_backoff=self.opts["recruit_backoff"],
                         congestion_backoff=self.opts["congestion_backoff"],
                         join_radius=JOIN_RADIUS if self.tall else None)
        self.sons.on_new_brain = self._on_new_brain
        if sim.scenario.field_width > STUDY_FIELD:  # derived, beyond the study's field
            self.sons.handup_wait = HANDUP_WAIT
        self.mpp = LOW_CAMERA.metres_per_pixel(UAV_Z)
        self.leds = led_lines(sim.field)
        self.driver = SlotDriver(traffic_px=TRAFFIC_PX_HYBRID)
        self.mpp_of = [self.mpp] * self.m
        """Metres per pixel of each UAV's camera at its altitude."""
        self.driver_of = [self.driver] * self.m
        """Each UAV's slot driver (pixel thresholds of its camera)."""
        self.low = np.ones(self.m, dtype=bool)
        self.detector = TagDetector(LOW_CAMERA, self.m, self.n, w.obstacles)
        """The low camera of every UAV (a high UAV's row is replaced by the tree camera's)."""
        self.high_uavs = np.zeros(0, dtype=np.int64)
        self.held = [None] * self.m
        """The gene branch each UAV flies for (its altitude follows it)."""
        self.traffic_d2 = (TRAFFIC_PX_HYBRID * self.mpp) ** 2
        self._close_pair: bool | None = False
        self.sweeps = [self.sweep0] * self.m
        for a in range(self.m):
            self._set_view(a, float(w.uavs.z[a]), self.cameras[a])
        self.sweeps = [self.sweep0 if a == 0 and not self.tall else self._new_sweep(a)
                       for a in range(self.m)]
        self.boundary = FormationBoundary(
            self.sweep0, self.lanes, self.width,
            every_southward_pass=south_exit_every_pass(self.opts["south_exit"],
                                                       self.sim.scenario.field_width))
        rng = sim.rngs["behaviour"]
        self.rules = FormationRules(
            self.n, rng, nudge_interrupts_turn=self.opts["nudge_interrupts_turn"],
            turn_through_contact=on_larger_fields(self.opts["turn_through_contact"],
                                                  sim.scenario.field_width))
        self.rw = RandomWalkRules(self.n, rng)
        self.connected = [False] * self.n
        self.meter = HierarchyMeter()
        self.uindex = {u: a for a, u in enumerate(self.unodes)}
        self.stamps: list[dict[int, int]] = [{} for _ in range(self.m)]
        """Per UAV: send tick -> the brain tick of the sweep it followed (order age)."""
        self.order_tick: list[int | None] = [None] * self.n
        """Per robot: the brain tick of the order it last received."""
        # per-UAV motion state
        self.direction = [1] * self.m
        self.last_vec = [(0.0, 0.0)] * self.m
        self.last_pose: list[tuple | None] = [None] * self.m
        self.last_snap: list[tuple | None] = [None] * self.m
        self.was_child = [False] * self.m
        self.sent_reverse = [0] * self.m
        # bookkeeping
        self.slot_errors = array("d")
        """Distance of each seen, slotted robot to its slot (m), per recorded tick."""
        self.ever_fallen: set[int] = set()
        self.fallback_ticks = 0
        self.brain_failed_at: int | None = None
        self.reform_ticks = -1
        self._extent: list = [None, (0.0, 0.0)]
        """The last slot table seen by :meth:`_ranks_x` and its rank extent."""
        self.fixed = self.opts["fixed_end"] and self._original()
        keep = self.opts["keep_hidden"]
        self.keep_hidden = on_larger_fields(keep, sim.scenario.field_width)
        """Whether UAVs keep unseen robot children that must still be in their view."""
        margin = self.opts["spare_margin"]
        self.spare_margin = (SPARE_MARGIN if sim.scenario.field_width > STUDY_FIELD else 0.0) \
            if margin is None else margin
        """How far inside its view a UAV holds a spare (m; 0: where it was found)."""
        self.recruit_inside = on_larger_fields(self.opts["recruit_inside"],
                                               sim.scenario.field_width)
        """Whether UAVs take robots handed on to them only RECRUIT_MARGIN inside their
        view."""
        self.detour_box: dict[int, tuple[float, float, float]] = {}
        """UAV index -> where its detour waypoints lie (option ``detour_inside``; UAVs not
        listed: wherever the rule puts them)."""
        self.detour_inside = on_larger_fields(self.opts["detour_inside"],
                                              sim.scenario.field_width)
        """Whether a robot's detour behind the line runs inside its UAV's view."""
        self.parent_sightings = self.keep_hidden and on_larger_fields(
            self.opts["parent_sightings"], sim.scenario.field_width)
        """Whether a parent sends its sightings down with its drive, and a child UAV places
        a robot child it does not see from them."""
        for a in range(self.m):
            self._set_views(a)
        wait = self.opts["assembly_wait"]
        if wait is None:
            wait = assembly_wait(self.width) if sim.scenario.field_width > STUDY_FIELD else 0
        self.wait_until = self.warmup_ticks + wait
        """Last tick a brain waits at the start for its formation to be assembled."""
        self.sons.report_assembly = wait > 0  # nobody asks otherwise
        self.left_at: int | None = None
        """Tick the line left the start (the first tick of travel)."""
        self.short_since: dict[int, int] = {}
        """Brain UAV index -> first tick of its current run of "assembled, short of robots"."""
        if not self.tall:
            return Installation(self.sons)
        # the tree's links span up to half the line: every node's radio spans the field
        reach = math.hypot(sim.field.width, sim.field.height) + 1.0
        return Installation(self.sons, dict.fromkeys(self.unodes + self.rnodes, reach))

    def _set_view(self, a: int, z: float, camera) -> None:
        """UAV ``a`` flies at ``z`` with ``camera``: its pixel scale, thresholds and
        recruiting reach follow (the climb itself is not modelled)."""
        u = self.sim.world.uavs
        u.z[a] = z
        self.cameras[a] = camera
        high = camera is not LOW_CAMERA
        self.mpp_of[a] = camera.metres_per_pixel(z)
        self.driver_of[a] = self._driver(self.mpp_of[a]) if high else self.driver
        self.low[a] = not high
        self.high_uavs = np.flatnonzero(~self.low)
        node = self.unodes[a]
        self._set_views(a)
        if high:
            self.sons.recruit_reach[node] = LOW_REACH
        else:
            self.sons.recruit_reach.pop(node, None)

    def _set_views(self, a: int) -> None:
        """Tell the SoNS what UAV ``a``'s footprint means to it: where it sees a whole tag,
        so that it keeps robot children hidden inside it (``keep_hidden``), and where it
        holds its spares, that less ``spare_margin``, where it takes a robot handed on to
        it (``recruit_inside``), and, for the controller itself, where its detours lie
        (``detour_inside``). Nothing before the options and the cameras are known (the
        cameras are set in :meth:`place`) or when none of the four is on."""
        keep, margin = getattr(self, "keep_hidden", False), getattr(self, "spare_margin", 0.0)
        recruit = getattr(self, "recruit_inside", False)
        inside = getattr(self, "detour_inside", False)
        if not keep and margin <= 0 and not recruit and not inside:
            return
        hx, hy, disc = self.cameras[a].footprint(float(self.sim.world.uavs.z[a]))
        node = self.unodes[a]
        if keep:
            self.sons.view[node] = (hx - TAG_MARGIN, hy - TAG_MARGIN, disc)
        if margin > 0:
            self.sons.hold_box[node] = _shrunk(hx, hy, disc, TAG_MARGIN + margin)
        keep_box = _shrunk(hx, hy, disc, TAG_MARGIN + RECRUIT_MARGIN)  # where it keeps robots
        if recruit:
            self.sons.recruit_box[node] = keep_box
        if inside:
            self.detour_box[a] = keep_box

    def _follow_branch(self, a: int) -> None:
        """A UAV that holds a branch of the gene flies at that branch's altitude, the brain
        at the gene's; a root that is not the main brain keeps its altitude."""
        st = self.sons.uav[self.unodes[a]]
        branch = st.gene if st.parent is not None or a == self._brain_index() else None
        if branch is None or branch is self.held[a]:
            return
        self.held[a] = branch
        z, camera = self.view_of.get(id(branch), (None, None))
        if z is not None and (z != self.sim.world.uavs.z[a] or camera is not self.cameras[a]):
            self._set_view(a, z, camera)
            self.sweeps[a] = self._new_sweep(a) if st.parent is not None else self.sweeps[a]

    def _brain_index(self) -> int:
        brain = self.sons.main_brain()
        return self.uindex[brain] if brain is not None else -1

    def _new_sweep(self, a: int) -> BrainSweep:
        """UAV ``a``'s sweep (used when it is a brain), border windows for its camera."""
        s = self.sweep0
        cam, z = self.cameras[a], float(self.sim.world.uavs.z[a])
        return BrainSweep(s.shifts, window_for(s.front, cam, z), window_for(s.rear, cam, z))

    def _driver(self, mpp: float) -> SlotDriver:
        """A slot driver with the low UAV's thresholds at the same ground distances."""
        low = self.mpp
        return SlotDriver(ground_px(ROBOT_DEADBAND_PX, low, mpp), ground_px(ADJUST_PX, low, mpp),
                          ground_px(TRAFFIC_PX_HYBRID, low, mpp))

    # ------------------------------------------------------------------------ control
    def control(self, tick: int) -> None:
        """Camera, then every UAV in creation order, then every robot (reference 1).

        Parameters
        ----------
        tick : int
            The engine tick (warm-up included), from 1.
        """
        self._sense(tick)
        net, meter, failed = self.sim.network, self.meter, self.sim.world.uavs.failed
        for a in range(self.m):
            if not failed[a]:
                before = net.sent
                self._uav(a, tick)
                meter.sent(self.unodes[a], net.sent - before)
                if self.tall:
                    self._follow_branch(a)
        self._robots(tick)
        meter.end_tick()
        self.rw.tick()

    def _sense(self, tick: int) -> None:
        w = self.sim.world
        u, r = w.uavs, w.robots
        det = self.detector
        seen, bx, by, _ = det(u.pos, u.yaw, u.z, r.pos, r.yaw, live=~u.failed & self.low)
        if len(self.high_uavs):  # the balanced tree's high UAVs: the other camera
            h = self.high_uavs
            hs, hx, hy = detect_all(TREE_CAMERA, u.pos[h], u.yaw[h], u.z[h], r.pos, r.yaw,
                                    w.obstacles, live=~u.failed[h])
            seen[h], bx[h], by[h] = hs, hx, hy
        self._close_pair = None  # found when the traffic rule first asks, this tick
        ks, xs, ys, rel, counts = det.sightings(u.yaw, r.yaw)  # by UAV, then by robot
        rnodes = self.rnodes
        names = [rnodes[k] for k in ks]
        rows = list(zip(xs, ys, rel, strict=True))
        sightings, start = {}, 0
        for node, count in zip(self.unodes, counts, strict=True):
            end = start + count
            sightings[node] = dict(zip(names[start:end], rows[start:end], strict=True))
            start = end
        self.sons.sense(tick, sightings)
        # what each UAV moved since its last frame: its last command, applied this tick (a
        # body-frame velocity, world.move_uavs), so its own step in its body frame
        self.sons.moved = {node: (vx * DT, vy * DT)
                           for node, (vx, vy, _) in zip(self.unodes, u.vel.tolist(), strict=True)}
        if self.keep_hidden:
            self.sons.own_step = self.sons.moved

    @property
    def close_pair(self) -> bool:
        """Whether any two robots are closer than the traffic distance now (after this
        tick's physics): found once per tick, at the traffic rule's first question, since
        the rule asks nothing in the warm-up and the positions do not change in control."""
        if self._close_pair is None:
            self._close_pair = self._any_close_pair(self.sim.world.robots.pos)
        return self._close_pair

    @close_pair.setter
    def close_pair(self, value: bool) -> None:
        self._close_pair = bool(value)

    def _any_close_pair(self, pos: np.ndarray) -> bool:
        """Whether any two robots are closer than the traffic distance.

        Up to SMALL_N robots every pair (:func:`~.formation.drive.any_pair_within`);
        beyond, the pairs of
        :func:`~.formation.drive.close_pairs` swept for in compiled code and the sweep
        stopped at the first (:func:`~.formation.drive.any_close_pair`).
        """
        if self.n <= SMALL_N:
            return any_pair_within(pos, self.traffic_d2)
        return any_close_pair(pos[:, 0], pos[:, 1], math.sqrt(self.traffic_d2))

    def _uav(self, a: int, tick: int) -> None:
        node = self.unodes[a]
        inbox = self.sim.network.inbox(node)
        if self.parent_sightings:
            self._heard_above(node, inbox)
        self.sons.uav_step(node, inbox)
        st = self.sons.uav[node]
        if st.parent is None:
            if self.was_child[a]:
                self._resume_sweep(a, tick)
            self._brain_motion(a, tick)
        else:
            self._child_motion(a, st.parent, inbox)
        self.was_child[a] = st.parent is not None
        self._drive_children(a, tick)

    def _heard_above(self, node: str, inbox) -> None:
        """Give the SoNS what the parent of UAV ``node`` sent down with its drive this
        tick: ``node``'s pose in the parent's frame and the parent's sightings (nothing
        when no drive came)."""
        above = self.sons.above
        above.pop(node, None)
        parent = self.sons.uav[node].parent
        if parent is None:
            return
        for m in inbox:
            if m.sender == parent and m.kind == "drive":
                above[node] = m.payload[1], m.payload[3]

    # ------------------------------------------------------------------- UAV motion
    def _brain_motion(self, a: int, tick: int) -> None:
        u = self.sim.world.uavs
        sweep = self.sweeps[a]
        if self.left_at is None and tick >= sweep.start_tick:
            self._hold_start(a, sweep, tick)
        vx, vy = sweep.sense(self.cameras[a], u.pos[a, 0], u.pos[a, 1], u.z[a], u.yaw[a],
                             self.leds, tick)
        if sweep.just_reversed:
            self.sent_reverse[a] += 1
        self.direction[a] = sweep.direction
        st = self.sons.uav[self.unodes[a]]
        ox, oy = st.origin
        d = math.hypot(ox, oy)
        if d > UAV_DEADBAND_PX * self.mpp_of[a]:
            # a new brain flies to the old brain's place on top of the sweep motion
            step = min(UAV_SPEED * DT, d)  # metres this tick, not past the place
            vx += ox / d * step / DT
            vy += oy / d * step / DT
            st.origin = (ox - ox / d * step, oy - oy / d * step)
        elif d > 0:
            st.origin = (0.0, 0.0)
        u.vel[a] = (vx, vy, 0.0)

    def _hold_start(self, a: int, sweep: BrainSweep, tick: int) -> None:
        """The brain leaves the start once its tree is assembled (every slot and branch
        held, as the reports say) or its wait is over; until then its sweep is postponed.

        The original's fixed 1000-tick initialisation assembles its 8 robots well in time;
        at scale spares may still be metres from their slots, and a robot that has to
        reach a slot moving at its own average speed falls behind for good (derived).
        A tree short of robots (a slot free, no spare left to fill it) leaves once it has
        stayed so for :data:`SHORT_HOLD` ticks: the robot it lacks is in the random walk,
        outside every view, and waiting for it is a gamble the start bound would lose.
        """
        node, sons = self.unodes[a], self.sons
        if tick < self.wait_until and sons.uav[node].parent is None:
            if not sons.assembled(node):
                self.short_since.pop(a, None)
                sweep.postpone(tick)
                return
            if (sons.short_of_robots(node)
                    and tick - self.short_since.setdefault(a, tick) < SHORT_HOLD):
                sweep.postpone(tick)
                return
        self.left_at = tick
        self.sons.report_assembly = False  # the question is answered for good

    def _child_motion(self, a: int, parent: str, inbox) -> None:
        vec = None
        for m in inbox:
            if m.sender != parent:
                continue
            if m.kind == "drive":
                vec, self.last_pose[a], self.last_snap[a] = m.payload[:3]
            elif m.kind == "reverseMove":
                self.direction[a] = -self.direction[a]
                self.sent_reverse[a] += 1  # passed on to its own UAV children
        if vec is None:
            x, y = self.last_vec[a]
            vec = (x * DRIVE_DECAY, y * DRIVE_DECAY)
        self.last_vec[a] = vec
        self.sim.world.uavs.vel[a] = (UAV_SPEED * vec[0], UAV_SPEED * vec[1], 0.0)

    def _snapshot(self, a: int, tick: int) -> tuple:
        """The sweep state a UAV passes down (its own as brain, else the one it heard)."""
        if self.sons.uav[self.unodes[a]].parent is None:
            s = self.sweeps[a]
            return (tick, s.phase, s.direction, s.pass_index, s.pass_start_tick, s.counter,
                    s.rearm)
        return self.last_snap[a]

    def _resume_sweep(self, a: int, tick: int) -> None:
        """A child became a root: continue the sweep it last heard of, caught up."""
        snap = self.last_snap[a]
        if snap is None:
            return
        s = self.sweeps[a] = self._new_sweep(a)
        t0, s.phase, s.direction, s.pass_index, s.pass_start_tick, s.counter, s.rearm = snap
        for t in range(t0 + 1, tick):
            s.command(t, False, False)

    def _on_new_brain(self, node: str, old_brain: str) -> None:
        """The heir centres the brain's slots on the old brain's place and flies there."""
        a = self.unodes.index(node)
        pose = self.last_pose[a]
        if pose is None or self.sons.uav[node].heirs == ():
            return
        x, y, phi = pose
        c, s = math.cos(phi), math.sin(phi)
        self.sons.uav[node].origin = (-(c * x + s * y), -(-s * x + c * y))

    # -------------------------------------------------------------- driving children
    def _drive_children(self, a: int, tick: int) -> None:
        node = self.unodes[a]
        st = self.sons.uav[node]
        if not st.children:
            return
        net = self.sim.network
        is_brain = st.parent is None
        direction = self.direction[a]
        snap = self._snapshot(a, tick)
        reverse = self.sent_reverse[a] > 0
        self.sent_reverse[a] = 0
        seen = self.sons.seen[node]
        mpp = self.mpp_of[a]
        target_of = self.sons.target_of
        table = self.sons.slots(node)
        robots, px, rel, slot = [], [], [], []
        crossing = []  # robots on their way across the line: not in a lane, no nudges
        uavs = ([], [], [])  # the UAV children's orders: sent first, in the drives' call
        sent_down = seen if self.parent_sightings else None
        box = self.detour_box.get(a)
        for c, ch in st.children.items():
            if ch.kind == UAV:
                uto, ukind, upay = uavs
                uto.append(c)
                ukind.append("drive")
                upay.append((self._uav_vector(a, node, c, ch), ch.pose, snap, sent_down))
                if reverse:
                    uto.append(c)
                    ukind.append("reverseMove")
                    upay.append(None)
                continue
            sc = seen.get(c)
            if sc is None:
                if not (ch.lost and self.keep_hidden and self.sons.hidden(node, ch)):
                    continue
                sc = ch.pose  # hidden by an obstacle: driven from where it was last seen
            bx, by, ryaw = sc
            if ch.key is not None:  # target_of's common case, without the call
                t = table.get(ch.key)
                t = t[1] if t is not None else None
            else:
                t = target_of(node, c)
            if t is not None and abs(t[1] - by) > SLOT_SPACING:  # pass behind the line
                t = detour((bx, by), t, *self._ranks_x(table), direction)
                if box is not None:  # where the UAV still sees the robot when it is there
                    t = inside_view(t[0], t[1], box)
                crossing.append(len(robots))
            robots.append(c)
            px.append((bx / mpp, by / mpp))
            rel.append(ryaw)
            slot.append((t[0] / mpp, t[1] / mpp) if t is not None else (bx / mpp, by / mpp))
        sweep = self.sweeps[a]
        shifting = is_brain and sweep.shifting
        if robots:
            stamps = self.stamps[a]
            stamps[tick] = tick if is_brain else (snap[0] if snap is not None else tick)
            if tick % STAMP_KEEP == 0:
                for t in [t for t in stamps if t < tick - STAMP_KEEP]:
                    del stamps[t]
            vecs, nudges, dists = self.driver_of[a].drive_lists(px, rel, slot, direction,
                                                                not shifting)
            for i in crossing:
                nudges[i] = 0
            send_drives(net.send_many, node, robots, vecs, nudges, uavs)
            if tick > self.warmup_ticks:
                children = st.children
                self.slot_errors.extend(e * mpp for c, e in zip(robots, dists, strict=True)
                                        if children[c].key is not None)
        elif uavs[0]:
            net.send_many(node, *uavs)
        self._traffic(a, node, is_brain, direction)
        if shifting and seen:
            net.send_many(node, list(seen), "normal")

    def _ranks_x(self, table: dict) -> tuple[float, float]:
        """Body x of the rearmost and foremost robot slot of a slot table (memoised by
        table: a UAV's table changes only with its gene, holders or origin)."""
        memo = self._extent
        if memo[0] is not table:
            xs = [t[0] for kind, t in table.values() if kind != UAV] or [0.0]
            memo[:] = [table, (min(xs), max(xs))]
        return memo[1]

    def _uav_vector(self, a: int, node: str, c: str, ch) -> tuple[float, float]:
        """The unit drive of UAV ``a``'s child UAV ``c`` to its slot, in the child's frame
        ((0, 0) within the deadband or without a slot)."""
        t = self.sons.target_of(node, c)
        if t is None:
            return (0.0, 0.0)
        x, y, phi = ch.pose
        ex, ey = t[0] - x, t[1] - y
        d = math.hypot(ex, ey)
        if d <= UAV_DEADBAND_PX * self.mpp_of[a]:
            return (0.0, 0.0)
        ex, ey = ex / d, ey / d
        cp, sp = math.cos(phi), math.sin(phi)
        return (cp * ex + sp * ey, -sp * ex + cp * ey)

    def _traffic(self, a: int, node: str, is_brain: bool, direction: int) -> None:
        """avoid/avoid2 (reference 5.3.4), with the child-UAV south bug (10.2 item 10).

        Not during the warm-up unless ``warmup_traffic_rule``: "avoid2" acts only after
        tick 1000 (5.3.6), and a lone "avoid" (stop) then jams robots packed at the start.
        """
        if ((self.sim.tick <= self.warmup_ticks or self.left_at is None)
                and not self.opts["warmup_traffic_rule"]):
            return  # the initialisation lasts until the line leaves (a waiting brain)
        if not is_brain and direction < 0 and not self.opts["fix_traffic_rule_south"]:
            return
        seen = self.sons.seen[node]
        if len(seen) < 2:
            return
        if not self.close_pair:
            return  # no two robots close enough anywhere: the rule has nothing to say
        names = list(seen)
        st = self.sons.uav[node]
        mpp = self.mpp_of[a]
        px = [(p[0] / mpp, p[1] / mpp) for p in seen.values()]
        is_child = [c in st.children for c in names]
        send = self.sim.network.send
        for i, j in self.driver_of[a].traffic(range(len(names)), px, is_child, direction):
            send(node, names[i], "avoid")
            send(node, names[j], "avoid2")

    # ------------------------------------------------------------------------ robots
    def _robots(self, tick: int) -> None:
        r = self.sim.world.robots
        inbox = self.sim.network.inboxes().get  # this tick's table: one lookup a robot
        prox = prox_rows(r.prox, self.n)
        failed = r.failed.tolist()
        wheels = r.wheels.tolist()  # set row by row, written back in one array call
        sons, rnodes, connected = self.sons, self.rnodes, self.connected
        robot_step, robot_state = sons.robot_step, sons.robot
        rw, rules = self.rw, self.rules
        net, meter, order_tick = self.sim.network, self.meter, self.order_tick
        stamps, uindex = self.stamps, self.uindex
        recorded = tick > self.warmup_ticks
        for k in range(self.n):
            if failed[k]:
                continue
            node = rnodes[k]
            msgs = inbox(node, ())
            before = net.sent
            robot_step(node, msgs)
            if net.sent != before:
                meter.sent(node, net.sent - before)
            parent = robot_state[node].parent
            if parent is None:
                connected[k] = False
                wheels[k] = rw.command(k, prox[k])
                continue
            if not connected[k]:
                connected[k] = True
                rules.reset(k)
                order_tick[k] = None
            for m in msgs:
                if m.kind == "drive" and m.sender == parent:
                    order_tick[k] = stamps[uindex[parent]].get(m.sent, m.sent)
                    break
            if recorded and order_tick[k] is not None:
                meter.acted(tick - order_tick[k])
            wheels[k] = rules.command(k, tick, prox[k], parse_orders(msgs, parent))
        r.wheels[:] = wheels

    # ---------------------------------------------------------------- loop functions
    def post_step(self, tick: int) -> None:
        """Reflection window of the current brain's sweep, then bookkeeping.

        Parameters
        ----------
        tick : int
            The engine tick, as for :meth:`control`.
        """
        sim = self.sim
        r, f = sim.world.robots, sim.field
        brain = self.sons.main_brain()
        if brain is not None:
            self.boundary.sweep = self.sweeps[self.unodes.index(brain)]
        b = self.boundary
        if b.start <= tick < b.start + b.sweep.start_tick - WARMUP_TICKS:
            # a line still waiting at the start (or just gone): the random walkers are
            # reflected from tick 1300 as in the original, the formation's robots not yet
            skip = r.failed | np.array(self.connected, dtype=bool)
            reflect(r.pos, r.yaw, skip, f.half_w, f.half_h, sim.rngs["behaviour"])
        else:
            b.apply(reflect, r.pos, r.yaw, r.failed, f.half_w, f.half_h,
                    sim.rngs["behaviour"], tick)
        if tick == self.warmup_ticks or (tick > self.warmup_ticks and tick % SAMPLE_EVERY == 0):
            self.meter.measure(self.sons.graph(), brain)
        if tick <= self.warmup_ticks:
            return
        for k in range(self.n):
            if not self.connected[k] and not r.failed[k]:
                self.fallback_ticks += 1
                self.ever_fallen.add(k)
        if self.brain_failed_at is not None and self.reform_ticks < 0 and self._reformed():
            self.reform_ticks = tick - self.brain_failed_at

    def _reformed(self) -> bool:
        """One tree under a live brain holds every live UAV, every slot it can fill is filled,
        and every robot a live UAV sees is in it."""
        sons = self.sons
        if not sons.brain_changes:
            return False
        brains = sons.brains()
        if len(brains) != 1:
            return False
        members = sons.members(brains[0])
        r = self.sim.world.robots
        for u in self.unodes:
            if u in sons.dead:
                continue
            if u not in members:
                return False
            for c in sons.seen[u]:
                if c not in members and not r.failed[int(c[1:])]:
                    return False
            st = sons.uav[u]
            if any(ch.key is None for ch in st.children.values()) and sons.free_robot_slots(u):
                return False  # a robot without a slot while a slot is free
        return True

    def finished(self, step: int) -> bool:
        """T = 4101 for the original 8-robot run; otherwise the current brain's last pass.

        Parameters
        ----------
        step : int
            The recorded step just recorded, from 1.

        Returns
        -------
        bool
            Step >= :data:`FIXED_END_STEP` in the fixed-length run, else whether the main
            brain's sweep is done (False while there is no brain).
        """
        if self.fixed:
            return step >= FIXED_END_STEP
        brain = self.sons.main_brain()
        return brain is not None and self.sweeps[self.unodes.index(brain)].done

    # ------------------------------------------------------------- topology and faults
    def uav_for_role(self, role: str) -> str | None:
        """brain: the root of the largest tree; inner: the first live UAV other than it.

        Parameters
        ----------
        role : str
            A UAV role (:data:`commsim.config.scenario.UAV_ROLES`).

        Returns
        -------
        str or None
            A UAV id, in creation order for ``"inner"``; None for other roles or when no UAV
            has the role.
        """
        if role == "brain":
            return self.sons.main_brain()
        if role == "inner":
            brain = self.sons.main_brain()
            for u in self.unodes:
                if u != brain and u not in self.sons.dead:
                    return u
        return None

    def on_uav_failure(self, node: str) -> None:
        """A brain loss starts the re-formation clock (the engine then fails the UAV in the
        SoNS: silent, no links).

        Parameters
        ----------
        node : str
            The failed UAV's id; only the first loss of a main brain starts the clock.
        """
        if node == self.sons.main_brain() and self.brain_failed_at is None:
            self.brain_failed_at = self.sim.tick

    def extra_results(self) -> dict[str, Any]:
        """Slot error, random-walk fallback, re-formation after a brain loss.

        Returns
        -------
        dict
            ``slot_error_mean_m`` and ``slot_error_p95_m`` (m), ``fallback_robots``,
            ``fallback_robot_ticks``, ``reform_ticks`` (ticks from the brain loss until the
            swarm re-formed; -1 if it never did or no brain failed), ``brain_changes``,
            ``uavs`` and the
            :meth:`~.formation.meter.HierarchyMeter.results` keys.
        """
        e = np.frombuffer(self.slot_errors, dtype=float) if self.slot_errors else np.zeros(1)
        return {
            "slot_error_mean_m": float(e.mean()),
            "slot_error_p95_m": float(np.percentile(e, 95)),
            "fallback_robots": len(self.ever_fallen),
            "fallback_robot_ticks": self.fallback_ticks,
            "reform_ticks": self.reform_ticks,
            "brain_changes": len(self.sons.brain_changes),
            "uavs": self.m,
            **self.meter.results(),
        }

