"""Centralized formation (reference 5.4): one high UAV drives every robot over a star.

The single UAV u0 flies at 3 m with a global view. It is the star's hub and the brain:
at tick 1 it sends "recruit" to every robot it sees, assigns the robots that "ack"
to the slots of a line abreast (nearest first, in the gene's branch order), and from
then on sends every child one "drive" message per tick, plus the lane-keeping nudges,
the robot-robot traffic rule and "normal" during the shift (reference 5.3.4). Its own
motion is the reactive boustrophedon of :class:`~.formation.brain.BrainSweep`.

Robots run :class:`~.formation.robot.FormationRules`. A robot that hears nothing from
the hub for 3 ticks, or is dismissed, falls back to the random walk (rule set RW with the
boundary reflection): the study's stated fallback, which the original's centralized code
lacks (option ``fallback_random_walk``). The trial ends when the brain has finished its
last pass (tick 5101, T = 4101 for 8 robots), or, once the hub is gone, at the step the
loop function would have stopped it (option ``after_hub_loss``).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from commsim.config.options import Option
from commsim.config.scenario import STUDY_FIELD
from commsim.engine.approach import Approach, Installation
from commsim.engine.registry import register
from commsim.physics.camera import HIGH_CAMERA, IMAGE_HALF_U, TagDetector
from commsim.physics.kinematics import DT
from commsim.physics.world import UAVs
from commsim.topologies.star import Star

from .boundary import reflect
from .formation.brain import (
    FRONT_WINDOW_CENTRALIZED,
    LED_Z,
    REAR_WINDOW_CENTRALIZED,
    brain_start,
    led_lines,
    sweep_for,
)
from .formation.constants import LOST_TICKS, SMALL_N, WARMUP_TICKS, on_larger_fields
from .formation.drive import (
    ADJUST_PX,
    ROBOT_DEADBAND_PX,
    TRAFFIC_PX_CENTRALIZED,
    SlotDriver,
    send_drives,
)
from .formation.meter import SAMPLE_EVERY, HierarchyMeter
from .formation.reflection import SOUTH_EXIT, FormationBoundary, south_exit_every_pass
from .formation.robot import (
    TURN_THROUGH_CONTACT_HELP,
    FormationRules,
    parse_orders,
    prox_rows,
)
from .formation.slots import (
    CENTRALIZED_SLOTS_PX_8,
    SLOT_SPACING,
    assign_by_columns,
    formation_slots_px,
    formation_width,
    rank_sizes,
    start_box,
)
from .placement import scatter
from .rules import STOP, RandomWalkRules
from .termination import K3

__all__ = ["AFTER_HUB_LOSS", "HUB", "MIN_OBSTACLE", "MIN_ROBOT", "RADIO_RANGE", "RECRUIT_RETRY",
           "START_BAND", "UAV_YAW", "UAV_Z", "CentralizedFormation", "border_window",
           "ground_px"]

HUB = "u0"
"""Node id of the one UAV, the hub of the star."""
UAV_Z = 3.0
"""Body altitude of the centralized UAV (reference 5.4)."""
UAV_YAW = math.pi / 2
"""Yaw 90 deg: body +x points north, body +y west (reference 5.3.1, 5.4)."""
RADIO_RANGE = 10_000.0
"""Radio range of the UAV and the robots (reference 4.1, 6)."""
START_BAND = (0.5, 0.0)
"""Robots start 0-0.5 m south of the field: y in [-2.5, -2.0] (reference 5.4); a
formation of several ranks deepens the band by one cell per rear rank."""
MIN_OBSTACLE = 0.10
MIN_ROBOT = 0.10
"""Start spacing from obstacle centres and other robots (reference 5.3.1)."""
RECRUIT_RETRY = 3
"""Ticks before an unanswered recruit is sent again (a robustness choice; no reference)."""
AFTER_HUB_LOSS = ("fixed", "stagnation")
"""End of a trial whose hub failed: the planned step, or the k3 stagnation rule."""


def border_window(window: tuple[float, float], z: float) -> tuple[float, float]:
    """A border window (image u) rescaled to the same ground distances at altitude ``z``.

    The original did this from the hybrid to the centralized camera (reference 5.4). The
    pixel deadbands and thresholds get the same treatment (:func:`ground_px`).

    Parameters
    ----------
    window : tuple of float
        (u_min, u_max) image u (px) of the window at :data:`UAV_Z` (3 m).
    z : float
        Body altitude (m) of the UAV.

    Returns
    -------
    tuple of float
        (u_min, u_max) in pixels at ``z``: the same offsets from the image centre, scaled
        by the ratio of the LED depths at 3 m and at ``z``.

    Examples
    --------
    >>> border_window((325.0, 337.4), UAV_Z)
    (325.0, 337.4)
    """
    ratio = (UAV_Z - HIGH_CAMERA.mount - LED_Z) / (z - HIGH_CAMERA.mount - LED_Z)
    return tuple(IMAGE_HALF_U + (u - IMAGE_HALF_U) * ratio for u in window)


def ground_px(px: float, z: float) -> float:
    """A pixel threshold at altitude ``z`` covering the same ground distance as at 3 m.

    Unchanged at 3 m (the 8-robot study); a UAV raised k times sees k times more ground
    per pixel, so the threshold shrinks about k times (2 px -> 0.25 px at 24 m).

    Parameters
    ----------
    px : float
        The threshold in pixels at :data:`UAV_Z` (3 m).
    z : float
        Body altitude (m) of the UAV.

    Returns
    -------
    float
        The threshold in pixels at ``z``.

    Examples
    --------
    >>> ground_px(2.0, UAV_Z)
    2.0
    """
    if z == UAV_Z:
        return px
    return px * HIGH_CAMERA.metres_per_pixel(UAV_Z) / HIGH_CAMERA.metres_per_pixel(z)


@register
class CentralizedFormation(Approach):
    """Star network, one brain UAV with a global view, robots in a line abreast."""

    name = "centralized_formation"
    summary = "one UAV drives all robots in a line abreast over a star (reference 5.4)"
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
        "fallback_random_walk": Option(True, "robots that lose the hub walk at random (False: "
                                             "they stop, as in the original)",
                                       source="original"),
        "original_slots": Option(True, "the original gene's pixel slots for 8 robots on the "
                                       "4 m field (False: the derived line)"),
        "occlusion": Option(True, "obstacles can hide tags from the camera"),
        "after_hub_loss": Option("fixed", "end of a trial whose hub failed: the planned step, "
                                          "or the k3 stagnation rule",
                                 choices=AFTER_HUB_LOSS),
        "scale_altitude": Option(True, "lines wider than 4 m raise the UAV to keep them in "
                                       "view"),
    }

    # ------------------------------------------------------------------ construction
    def place(self):
        """Robots south of the first lane, the UAV at (1.0, -2.08) for 8 robots.

        Also fixes the UAV's altitude (3 m, raised in proportion when the formation is wider
        than the study's 4 m field and option ``scale_altitude`` is on), its border windows,
        the brain sweep and the lanes.

        Returns
        -------
        robots : GroundRobots
            Scattered in the start band below the first lane (one cell deeper per rear rank).
        uavs : UAVs
            The hub, at the first lane's start.
        """
        sim = self.sim
        n = sim.scenario.robots
        self.uav_z = self._altitude(formation_width(n, sim.field.width))
        lift = self.uav_z / UAV_Z
        self.camera = HIGH_CAMERA if lift == 1.0 else dataclasses.replace(
            HIGH_CAMERA, far=HIGH_CAMERA.far * lift)
        front, rear = (border_window(w, self.uav_z)
                       for w in (FRONT_WINDOW_CENTRALIZED, REAR_WINDOW_CENTRALIZED))
        self.sweep, self.lanes, self.width = sweep_for(n, sim.field, front, rear)
        self.ranks = len(rank_sizes(n, sim.field.width))
        band = (START_BAND[0] + (self.ranks - 1) * SLOT_SPACING, START_BAND[1])
        box = start_box(sim.field, self.lanes[0], self.width, band)
        robots = scatter(n, sim.rngs["placement"], box, sim.layout.xy, MIN_OBSTACLE,
                         MIN_ROBOT, centre_disc=False)
        ux, uy = brain_start(sim.field, self.lanes)
        uavs = UAVs(pos=np.array([[ux, uy]]), yaw=np.array([UAV_YAW]),
                    z=np.array([self.uav_z]), ids=[HUB])
        return robots, uavs

    def _altitude(self, width: float) -> float:
        """3 m, raised in proportion when the formation is wider than the 4 m field's
        (option ``scale_altitude``), so the hub still sees the whole line."""
        if not self.opts["scale_altitude"]:
            return UAV_Z
        return UAV_Z * max(1.0, width / STUDY_FIELD)

    def setup(self) -> Installation:
        """Star, radio ranges, slots and the per-robot state.

        Returns
        -------
        Installation
            The :class:`~commsim.topologies.star.Star` of the hub over every robot, and the
            radio range :data:`RADIO_RANGE` for every node.
        """
        sim = self.sim
        n = len(sim.world.robots)
        self.n = n
        self.nodes = list(sim.world.robots.ids)
        self.star = Star(HUB, self.nodes)
        self.send_many = sim.network.send_many
        self.mpp = self.camera.metres_per_pixel(self.uav_z)
        table = CENTRALIZED_SLOTS_PX_8 if self.opts["original_slots"] else None
        self.slots_px = formation_slots_px(n, sim.field.width, self.mpp, table)
        """(n, 2) body (x, y) pixels of the slots in branch order (several ranks: x < 0)."""
        self.leds = led_lines(sim.field)
        z = self.uav_z
        self.driver = SlotDriver(ground_px(ROBOT_DEADBAND_PX, z), ground_px(ADJUST_PX, z),
                                 ground_px(TRAFFIC_PX_CENTRALIZED, z))
        obstacles = sim.world.obstacles if self.opts["occlusion"] else None
        self.detector = TagDetector(self.camera, 1, n, obstacles, corners=True)
        u, r = sim.world.uavs, sim.world.robots
        # bound once to the world's arrays; the camera works whenever the hub steps
        self._detect = self.detector.bind(u.pos, u.yaw, u.z, r.pos, r.yaw,
                                          np.zeros(1, dtype=np.bool_))
        self.last_cmd = (0.0, 0.0)
        self.boundary = FormationBoundary(
            self.sweep, self.lanes, self.width,
            every_southward_pass=south_exit_every_pass(self.opts["south_exit"],
                                                       self.sim.scenario.field_width))
        rng = sim.rngs["behaviour"]
        self.rules = FormationRules(
            n, rng, nudge_interrupts_turn=self.opts["nudge_interrupts_turn"],
            turn_through_contact=on_larger_fields(self.opts["turn_through_contact"],
                                                  sim.scenario.field_width))
        self.rw = RandomWalkRules(n, rng)
        # hub state
        self.hub_alive = True
        # plain lists: at the study's sizes a loop beats a dozen small array calls
        self.slot_of = [-1] * n
        """Slot index of each robot as the hub's child, -1 if not a child."""
        self.unseen = [0] * n
        self.last_px = [(0.0, 0.0)] * n
        self.last_rel = [0.0] * n
        self.recruited_at = [-10 ** 9] * n
        self.slot_xy = [(x, y) for x, y in self.slots_px.tolist()]
        self.drive_ticks = 0
        self.planned_end: int | None = None
        # robot state
        self.parent: list[str | None] = [None] * n
        self.silent = [0] * n
        self.fallen = [False] * n
        self.ever_fallen: set[int] = set()
        self.fallback_ticks = 0
        self.meter = HierarchyMeter()
        self.order_tick: list[int | None] = [None] * n
        """Per robot: the tick of the last drive it received (the hub is the brain)."""
        self.slot_errors: list[float] = []
        self.slot_error_chunks: list[np.ndarray] = []
        """Slot errors of each tick beyond SMALL_N robots (arrays: 8 bytes, not 32, each)."""

    # ------------------------------------------------------------------------ control
        return Installation(self.star, dict.fromkeys([HUB, *self.nodes], RADIO_RANGE))

    def control(self, tick: int) -> None:
        """The hub's step (UAVs step first, reference 1), then every robot's.

        Parameters
        ----------
        tick : int
            The engine tick (warm-up included), from 1.
        """
        net = self.sim.network
        if self.hub_alive:
            before = net.sent
            self._hub(tick)
            self.meter.sent(HUB, net.sent - before)
        self._robots(tick)
        self.meter.end_tick()
        if tick == self.warmup_ticks or (tick > self.warmup_ticks and tick % SAMPLE_EVERY == 0):
            self.meter.measure(self.topology_graph(), HUB if self.hub_alive else None)
        self.rw.tick()

    def _seen(self) -> tuple[list[int], list[tuple[float, float]]]:
        """Robots the camera detects now and their body-frame pixel offsets."""
        seen, bx, by, _ = self._detect()
        mpp = self.mpp
        idx = [k for k, v in enumerate(seen[0].tolist()) if v]
        bxl, byl = bx[0].tolist(), by[0].tolist()
        return idx, [(bxl[k] / mpp, byl[k] / mpp) for k in idx]

    def _hub(self, tick: int) -> None:
        net = self.sim.network
        u = self.sim.world.uavs
        acks = []
        for m in net.inbox(HUB):
            k = int(m.sender[1:])
            if m.kind == "ack" and self.slot_of[k] < 0:
                acks.append(k)
            elif m.kind == "lost_bye":
                self.slot_of[k] = -1
        seen, px = self._seen()
        yaw, uyaw = self.sim.world.robots.yaw.tolist(), float(u.yaw[0])
        for k, p in zip(seen, px, strict=True):
            self.last_px[k] = p
            self.last_rel[k] = yaw[k] - uyaw
        if acks:
            self._assign(acks)
        self._track(tick, seen)
        vx, vy = self.sweep.sense(self.camera, u.pos[0, 0], u.pos[0, 1], u.z[0], u.yaw[0],
                                  self.leds, tick)
        u.vel[0, 0], u.vel[0, 1], u.vel[0, 2] = vx, vy, 0.0
        self.last_cmd = (vx, vy)
        self._drive(seen, px)

    def _assign(self, acks: list[int]) -> None:
        """Slots for new children: branch order, each the nearest new child (reference 5.3.2).

        A formation of several ranks matches columns in lateral order instead
        (:func:`~.formation.slots.assign_by_columns`), or, when fewer robots ack than
        slots are free (late joiners), gives each its nearest free slot.
        """
        if self.ranks > 1:
            self._assign_ranks(acks)
            return
        taken = set(self.slot_of)
        left = list(acks)
        for s in range(self.n):
            if not left:
                break
            if s in taken:
                continue
            tx, ty = self.slot_xy[s]
            d2 = [(self.last_px[k][0] - tx) ** 2 + (self.last_px[k][1] - ty) ** 2
                  for k in left]
            k = left.pop(d2.index(min(d2)))
            self.slot_of[k] = s
            self.unseen[k] = 0

    def _assign_ranks(self, acks: list[int]) -> None:
        taken = set(self.slot_of)
        free = [s for s in range(self.n) if s not in taken]
        slot_xy, last_px = self.slot_xy, self.last_px
        if len(acks) == len(free):
            picks = assign_by_columns([slot_xy[s] for s in free], [last_px[k] for k in acks])
            pairs = [(k, free[i]) for k, i in zip(acks, picks, strict=True)]
        else:
            pairs = []
            for k in sorted(acks, key=lambda k: last_px[k][1]):
                if not free:
                    break
                x, y = last_px[k]
                d2 = [(slot_xy[s][0] - x) ** 2 + (slot_xy[s][1] - y) ** 2 for s in free]
                pairs.append((k, free.pop(d2.index(min(d2)))))
        for k, s in pairs:
            self.slot_of[k] = s
            self.unseen[k] = 0

    def _track(self, tick: int, seen: list[int]) -> None:
        """Dismiss children unseen for 3 ticks, recruit the seen robots that are not."""
        net, slot_of, unseen = self.sim.network, self.slot_of, self.unseen
        is_seen = set(seen)
        for k in range(self.n):
            if slot_of[k] < 0:
                continue
            if k in is_seen:
                unseen[k] = 0
                continue
            unseen[k] += 1
            if unseen[k] >= LOST_TICKS:
                slot_of[k] = -1
                net.send(HUB, self.nodes[k], "lost_dismiss")
        for k in seen:
            if slot_of[k] < 0 and tick - self.recruited_at[k] >= RECRUIT_RETRY:
                self.recruited_at[k] = tick
                net.send(HUB, self.nodes[k], "recruit")

    def _drive(self, seen: list[int], px: list[tuple[float, float]]) -> None:
        """One drive per child, nudges, traffic rule and "normal" during the shift."""
        net, sweep, nodes, slot_of = self.sim.network, self.sweep, self.nodes, self.slot_of
        children = [k for k in range(self.n) if slot_of[k] >= 0]
        if not children:
            return
        slots = [self.slot_xy[slot_of[k]] for k in children]
        vectors, nudges, _ = self.driver.drive_lists(
            [self.last_px[k] for k in children], [self.last_rel[k] for k in children], slots,
            sweep.direction, nudges=not sweep.shifting)
        self.drive_ticks += 1
        send_drives(self.send_many, HUB, [nodes[k] for k in children], vectors, nudges)
        is_child = [slot_of[k] >= 0 for k in seen]
        for a, b in self.driver.traffic(seen, px, is_child, sweep.direction):
            net.send(HUB, nodes[a], "avoid")
            net.send(HUB, nodes[b], "avoid2")
        if sweep.shifting:
            self.send_many(HUB, [nodes[k] for k in seen], "normal")

    def _robots(self, tick: int) -> None:
        r = self.sim.world.robots
        net = self.sim.network
        prox = prox_rows(r.prox, self.n)
        failed = r.failed.tolist()
        wheels = r.wheels.tolist()  # set row by row, written back in one array call
        inbox, nodes, parents, silent = net.inbox, self.nodes, self.parent, self.silent
        command = self.rules.command
        meter, order_tick = self.meter, self.order_tick
        recorded = tick > self.warmup_ticks
        for k in range(self.n):
            if failed[k]:
                continue
            msgs = inbox(nodes[k])
            parent = parents[k]
            before = net.sent
            if parent is None:
                self._unparented(k, tick, msgs)
                wheels[k] = self.rw.command(k, prox[k]) if self.fallen[k] else STOP
                if net.sent != before:
                    meter.sent(nodes[k], net.sent - before)
                continue
            for m in msgs:  # the hub is the brain: an order is as old as its drive
                if m.kind == "drive":
                    order_tick[k] = m.sent
                    break
            if recorded and order_tick[k] is not None:
                meter.acted(tick - order_tick[k])
            orders = parse_orders(msgs, parent)
            if orders.other and any(m.kind == "lost_dismiss" for m in orders.other):
                self._leave(k)
            elif orders.heard:
                silent[k] = 0
            else:
                silent[k] += 1
                if silent[k] >= LOST_TICKS:
                    net.send(nodes[k], parent, "lost_bye")
                    self._leave(k)
            if net.sent != before:
                meter.sent(nodes[k], net.sent - before)
            if parents[k] is None:
                wheels[k] = self.rw.command(k, prox[k]) if self.fallen[k] else STOP
            else:
                wheels[k] = command(k, tick, prox[k], orders)
        r.wheels[:] = wheels

    def _unparented(self, k: int, tick: int, msgs) -> None:
        """A robot without a parent acks the first recruit (reference 5.3.2 step 2).

        Two robustness rules for faulty networks (no reference): a "drive" from a UAV it
        is not the child of is answered with "lost_bye" (its own "lost_bye" was lost),
        and after the warm-up a robot that has waited 3 ticks without a recruit falls back
        to the random walk, as a robot that lost its parent does.
        """
        net, node = self.sim.network, self.nodes[k]
        for m in msgs:
            if m.kind == "recruit":
                net.send(node, m.sender, "ack")
                self._join(k, m.sender)
                return
        for m in msgs:
            if m.kind == "drive":
                net.send(node, m.sender, "lost_bye")
                break
        if not self.fallen[k] and tick > self.warmup_ticks:
            self.silent[k] += 1
            if self.silent[k] >= LOST_TICKS:
                self._leave(k)

    def _join(self, k: int, parent: str) -> None:
        self.parent[k] = parent
        self.silent[k] = 0
        self.fallen[k] = False
        self.rules.reset(k)

    def _leave(self, k: int) -> None:
        self.parent[k] = None
        if self.opts["fallback_random_walk"]:
            self.fallen[k] = True
            self.ever_fallen.add(k)

    # ---------------------------------------------------------------- loop functions
    def post_step(self, tick: int) -> None:
        """The formations' reflection window, then the slot-tracking bookkeeping.

        Parameters
        ----------
        tick : int
            The engine tick, as for :meth:`control`.
        """
        sim = self.sim
        r, f = sim.world.robots, sim.field
        self.boundary.apply(reflect, r.pos, r.yaw, r.failed, f.half_w, f.half_h,
                            sim.rngs["behaviour"], tick)
        if tick <= self.warmup_ticks:
            return
        failed = r.failed.tolist()
        fallen = self.fallen
        if self.ever_fallen:  # else nobody is fallen back
            self.fallback_ticks += sum(1 for k in range(self.n) if fallen[k] and not failed[k])
        if not self.hub_alive:
            return
        if self.n > SMALL_N:
            self._slot_errors_array(r)
            return
        slot_of, parent = self.slot_of, self.parent
        connected = [k for k in range(self.n)
                     if slot_of[k] >= 0 and parent[k] is not None and not failed[k]]
        if connected:
            u = sim.world.uavs
            ux, uy, yaw = float(u.pos[0, 0]), float(u.pos[0, 1]), float(u.yaw[0])
            c, s = math.cos(yaw), math.sin(yaw)
            pos, mpp, slot_xy, hypot = r.pos.tolist(), self.mpp, self.slot_xy, math.hypot
            errs = self.slot_errors
            if self.ranks == 1:  # every slot at body x = 0
                for k in connected:
                    by = slot_xy[slot_of[k]][1] * mpp
                    errs.append(hypot(pos[k][0] - (ux - s * by), pos[k][1] - (uy + c * by)))
            else:
                for k in connected:
                    bx, by = slot_xy[slot_of[k]]
                    bx, by = bx * mpp, by * mpp
                    errs.append(hypot(pos[k][0] - (ux + c * bx - s * by),
                                      pos[k][1] - (uy + s * bx + c * by)))

    def _slot_errors_array(self, r) -> None:
        """:meth:`post_step`'s slot errors in array calls, kept as one float64 array a tick."""
        slot_of = np.array(self.slot_of)
        connected = (slot_of >= 0) & ~r.failed
        connected &= np.array([p is not None for p in self.parent])
        idx = np.flatnonzero(connected)
        if not len(idx):
            return
        u = self.sim.world.uavs
        ux, uy, yaw = float(u.pos[0, 0]), float(u.pos[0, 1]), float(u.yaw[0])
        c, s = math.cos(yaw), math.sin(yaw)
        bxy = self.slots_px[slot_of[idx]] * self.mpp
        bx, by = bxy[:, 0], bxy[:, 1]
        pos = r.pos[idx]
        self.slot_error_chunks.append(np.hypot(pos[:, 0] - (ux + c * bx - s * by),
                                               pos[:, 1] - (uy + s * bx + c * by)))

    def finished(self, step: int) -> bool:
        """The brain's last pass is over; after a hub loss, see ``after_hub_loss``.

        Parameters
        ----------
        step : int
            The recorded step just recorded, from 1.

        Returns
        -------
        bool
            With the hub alive: its sweep is done. After a hub loss: the k3 stagnation rule
            (``"stagnation"``), or the step at which the sweep would have ended (``"fixed"``).
        """
        if self.hub_alive:
            return self.sweep.done
        if self.opts["after_hub_loss"] == "stagnation":
            return self.sim.recorder.stagnant_for() >= K3
        return self.planned_end is not None and step >= self.planned_end

    # ------------------------------------------------------------- topology and faults
    def uav_for_role(self, role: str) -> str | None:
        """u0 is both the hub and the brain while it is alive.

        Parameters
        ----------
        role : str
            A UAV role (:data:`commsim.config.scenario.UAV_ROLES`).

        Returns
        -------
        str or None
            :data:`HUB` for ``"hub"`` or ``"brain"`` while it is alive, else None.
        """
        return HUB if role in ("hub", "brain") and self.hub_alive else None

    def on_uav_failure(self, node: str) -> None:
        """The hub is gone: its children hear nothing and fall back after 3 ticks.

        Stops the UAV and fixes the planned end step (for ``after_hub_loss = "fixed"``).

        Parameters
        ----------
        node : str
            The failed UAV's id; any other than a live :data:`HUB` changes nothing.
        """
        if node != HUB or not self.hub_alive:
            return
        self.planned_end = self._planned_end()
        self.hub_alive = False
        self.sim.world.uavs.vel[0] = 0.0

    def _planned_end(self) -> int:
        """Recorded step at which the brain's sweep would have ended (a dry run)."""
        import copy

        u = self.sim.world.uavs
        sweep = copy.deepcopy(self.sweep)
        x, y, z, yaw = float(u.pos[0, 0]), float(u.pos[0, 1]), float(u.z[0]), float(u.yaw[0])
        vx, vy = self.last_cmd  # the failure has zeroed u.vel already
        c, s = math.cos(yaw), math.sin(yaw)
        tick = self.sim.tick
        limit = self.warmup_ticks + self.sim.scenario.max_ticks
        while not sweep.done and tick < limit:
            tick += 1
            x += (c * vx - s * vy) * DT
            y += (s * vx + c * vy) * DT
            vx, vy = sweep.sense(self.camera, x, y, z, yaw, self.leds, tick)
        return tick - self.warmup_ticks

    def topology_graph(self):
        """The star over the current children, with roles, positions and failures.

        Returns
        -------
        networkx.Graph
            As :meth:`Star.graph <commsim.topologies.star.Star.graph>`, without the edges of
            robots that hold no slot; the hub node's ``brain`` attribute says whether it is
            alive.
        """
        g = super().topology_graph()
        g.nodes[HUB]["brain"] = self.hub_alive
        for k, node in enumerate(self.nodes):
            if self.slot_of[k] < 0 and g.has_edge(HUB, node):
                g.remove_edge(HUB, node)
        return g

    # ------------------------------------------------------------------------ results
    def extra_results(self) -> dict[str, Any]:
        """Slot-tracking error of connected robots and the random-walk fallback.

        Returns
        -------
        dict
            ``slot_error_mean`` and ``slot_error_p95`` (m, over connected robot-ticks; 0.0
            without any), ``fallback_robots`` (robots that ever fell back to the random walk),
            ``fallback_robot_ticks``, ``drive_msgs``, ``drive_ticks`` and the
            :meth:`~.formation.meter.HierarchyMeter.results` keys.
        """
        errs = np.concatenate([np.asarray(self.slot_errors, dtype=float),
                               *self.slot_error_chunks])
        return {
            "slot_error_mean": float(errs.mean()) if len(errs) else 0.0,
            "slot_error_p95": float(np.percentile(errs, 95)) if len(errs) else 0.0,
            "fallback_robots": len(self.ever_fallen),
            "fallback_robot_ticks": int(self.fallback_ticks),
            "drive_msgs": int(self.sim.network.sent_by_kind.get("drive", 0)),
            "drive_ticks": int(self.drive_ticks),
            **self.meter.results(),
        }
