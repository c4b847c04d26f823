"""Predetermined lanes (reference 5.5): a static UAV drives every robot along its lane.

One UAV hangs 2 m above the field centre and sees the whole field. At its first step it
splits the field into one lane per robot (:mod:`commsim.behaviors.lanes`) and assigns the lanes
greedily; then, every tick, it sends each robot it sees exactly one command computed from
the robot's tag in its image: a wheel setting that steers towards the next waypoint, or
the "stopCirculating" / "normal" pair that ends the robot's own obstacle routine. All
commands travel through the modelled network over a star (hub u0, children = robots).

The robots (:class:`LaneFollower`, the original's vehicle.lua) combine the commands with
a half-circle obstacle routine of their own. A robot that hears nothing for more than
3 ticks has lost its hub: it reverts to the random walk with boundary reflection, as the
study states (option ``original_lost_link`` keeps the original's last wheel speeds).

The trial ends when every non-failed robot has finished its lane: it has come back out of
the south edge on a tick >= 700 during its last pass (reference 7.5), or out of the north
edge when its last pass runs north (one column per lane, inferred from the study's 16-robot
uniformity, docs/model.md), or, for a lane inside the field (more robots than columns),
it has reached its last waypoint.

Every encounter flag ends: a spent 300-tick circulation budget ends the circulation even
on a tick where the robot is aligned. The original's "== 0" test on misaligned ticks only
can be missed and then leaves a robot circling an obstacle for ever, which the study's
results rule out (docs/model.md); ``original_budget_check`` reproduces it.
"""

from __future__ import annotations

import math

import numpy as np

from commsim.config.errors import ConfigError
from commsim.config.options import Option
from commsim.config.scenario import STUDY_FIELD
from commsim.engine.approach import Approach, Installation
from commsim.engine.registry import register
from commsim.physics.camera import PREDETERMINED_CAMERA, Camera, TagDetector
from commsim.physics.world import GroundRobots, UAVs
from commsim.topologies.star import Star

from .boundary import reflect
from .lanes import (
    INSIDE,
    NORTH,
    SOUTH,
    UNITS_PER_M,
    Lane,
    assign_lanes,
    plan_lanes,
    start_positions,
)
from .rules import CRUISE, STOP, RandomWalkRules

__all__ = ["ALIGN_DEG", "ARC_LEFT", "BACK_OFF", "CIRCULATION_BUDGET", "CREEP_RIGHT", "DRIVING",
           "DRIVING_TICK", "ENCOUNTER_DEG", "ESCAPE", "ESCAPE_DEG", "FLAGGED", "HUB", "IDLE",
           "IMMUNITY_TICKS", "LOST_LINK_TICKS", "NEAR_1CM", "NEAR_3CM", "NEAR_4CM", "NORMAL",
           "NUDGE_LEFT", "OCCLUSION_TESTS", "PASS_LEFT", "PASS_RIGHT", "RAY_LENGTH", "REACH_PX",
           "RECRUITED", "RECRUIT_TICK", "RECRUIT_WINDOW", "RESUME_LATERAL", "RESUME_PROGRESS",
           "ROBOT_RANGE", "SLOW_LEFT", "SLOW_RIGHT", "SPINNING", "SPIN_RIGHT_FAST",
           "SPIN_RIGHT_SLOW", "STAGNATION_TICKS", "START_CLEARANCE", "START_NUDGE",
           "START_NUDGE_MAX", "START_YAW", "TERMINATION_MIN_TICK", "TURN_LEFT", "TURN_RIGHT",
           "UAV_RANGE", "UAV_Z", "VEHICLE50", "VEHICLE50_OFFSET", "WINDOW_UNITS", "WRAP_LEFT",
           "LaneFollower", "LaneSupervisor", "Predetermined", "clear_of_obstacles", "wrap_deg"]

# ---------------------------------------------------------------- setup (reference 5.5.1)
HUB = "u0"
"""Node id of the one static UAV, the star's hub."""
UAV_Z = 2.0
"""UAV body altitude (m); the tag plane is 1.969 m below the camera: 9.845 mm/px."""
UAV_RANGE = 1000.0
ROBOT_RANGE = 1.0
"""Radio ranges (m, reference 6); the robots never need to reach the UAV."""
START_CLEARANCE = 0.06
"""A robot that starts inside the field (a band of lanes above the south one) starts at
least this far from every obstacle centre, like the random-walk placement (5.1)."""
START_NUDGE = 0.01
START_NUDGE_MAX = 0.12
"""It is moved along its column in 1 cm steps, at most 12 cm (half a row), if need be."""
START_YAW = math.pi / 2
"""Every robot starts facing north (radians)."""
VEHICLE50 = 5
"""Index of vehicle50, which starts 5 cm east of its lane's left column (0.675 m)."""
VEHICLE50_OFFSET = 0.05
"""How far east (m) vehicle50 starts at the study's size, unless ``fix_vehicle50``."""
RAY_LENGTH = 0.05
"""Proximity ray length (m) of the robots in this approach."""
OCCLUSION_TESTS = ("corners", "centre", "none")
"""How obstacle boxes hide tags: the original tests the four tag corners (5.0); the
default tests the centre, commsim's camera simplification (docs: trapped robots)."""

# ------------------------------------------------------ UAV control loop (reference 5.5.3)
RECRUIT_TICK = 1
DRIVING_TICK = 2
"""Ticks of the UAV's "recruit" (with the lane assignment) and "driving" broadcasts;
steering commands follow from the next tick."""
REACH_PX = 2.0
"""A waypoint is reached within 2 px (1.97 cm)."""
ALIGN_DEG = 3.0
"""Turn while |delta| > 3 deg, else drive straight."""
ESCAPE_DEG = 5.0
"""The escape spin ends ("normal") once |delta| <= 5 deg."""
ENCOUNTER_DEG = 40.0
"""delta > 40 deg (swung clockwise of the target) means the robot met an obstacle."""
WINDOW_UNITS = 200.0
"""Encounters are inferred only for |y| <= 200 units (the field, in the code's cm)."""
CIRCULATION_BUDGET = 300
"""Ticks after an encounter before "stopCirculating" is forced."""
RESUME_LATERAL = 0.25
RESUME_PROGRESS = 0.4
"""Resume when |x - x0| < 0.25 and the progress along the lane > 0.4, in pixels in the
original (2.5 mm, 3.9 mm); metre values by intent (reference 10.2 item 13)."""
TURN_LEFT = (3.0, 10.0)
TURN_RIGHT = (10.0, 3.0)
SLOW_LEFT = (-2.0, 2.0)
SLOW_RIGHT = (2.0, -2.0)
"""UAV wheel commands (left, right) in cm/s: turn towards the waypoint while tracking,
and the slow pivots of a circulation and of the escape spin."""
NORMAL, FLAGGED, ESCAPE = 0, 1, 2
"""UAV-side state of a robot: tracking, circulating an obstacle, spinning back on course."""

# ------------------------------------------------------- robot controller (reference 5.5.3)
NEAR_1CM, NEAR_3CM, NEAR_4CM = 0.99, 0.97, 0.96
"""Proximity thresholds: exp(-d) for d = 1, 3 and 4 cm (reference 4.2)."""
SPIN_RIGHT_FAST = (10.0, -10.0)
SPIN_RIGHT_SLOW = (2.0, -2.0)
BACK_OFF = (-4.0, -4.0)
CREEP_RIGHT = (9.0, -3.0)
WRAP_LEFT = (5.0, 10.0)
PASS_RIGHT = (9.0, 3.0)
PASS_LEFT = (3.0, 9.0)
NUDGE_LEFT = (4.0, 7.0)
ARC_LEFT = (3.0, 10.0)
"""The robot's own wheel settings (left, right) in cm/s: the phase-2 spin, the half-circle
obstacle routine (rule A) and the side-object overrides of the UAV's command (rule B)."""
IMMUNITY_TICKS = 30
"""The half-circle routine is off for 30 ticks after a circulation ends."""
LOST_LINK_TICKS = 3
"""More than 3 ticks without a message: the hub is lost."""
RECRUIT_WINDOW = 1 + LOST_LINK_TICKS
"""A robot that hears the hub but is not driven this long after "recruit" is due
(recruit, then driving a tick later) has no supervisor: a message was lost (inferred)."""
IDLE, RECRUITED, DRIVING, SPINNING = 0, 1, 2, 3
"""Robot phases: before "recruit", recruited, driving (phase 1), phase-2 spin."""

# --------------------------------------------------------------- termination (reference 7.5)
TERMINATION_MIN_TICK = 700
"""A robot leaving the field finishes its lane only from this step on."""
STAGNATION_TICKS = 500
"""k3 of the random walk: how long fallback robots may find no new cell before the end."""


def clear_of_obstacles(pos: np.ndarray, obstacles_xy: np.ndarray) -> np.ndarray:
    """Start positions moved along their column, if need be, off the obstacles.

    Each robot keeps the first of y, y - 1 cm, y + 1 cm, y - 2 cm, ... (at most 12 cm
    away) that is :data:`START_CLEARANCE` from every obstacle centre.

    Parameters
    ----------
    pos : numpy.ndarray
        (N, 2) start positions (m).
    obstacles_xy : numpy.ndarray
        (M, 2) obstacle centres (m); may be empty.

    Returns
    -------
    numpy.ndarray
        A new (N, 2) float64 array; x is never changed, and a robot with no clear y
        within 12 cm keeps its own.

    Examples
    --------
    >>> clear_of_obstacles(np.array([[0.0, 0.0]]), np.array([[0.0, 0.03]])).tolist()
    [[0.0, -0.03]]
    """
    out = np.array(pos, dtype=np.float64)
    if not len(obstacles_xy):
        return out
    steps = np.arange(1, round(START_NUDGE_MAX / START_NUDGE) + 1) * START_NUDGE
    offsets = np.concatenate([[0.0], np.ravel(np.column_stack([-steps, steps]))])
    for k in range(len(out)):
        x, y = out[k]
        near = obstacles_xy[np.hypot(obstacles_xy[:, 0] - x, obstacles_xy[:, 1] - y)
                            < START_NUDGE_MAX + START_CLEARANCE]
        for dy in offsets:
            if not len(near) or np.hypot(near[:, 0] - x, near[:, 1] - (y + dy)).min() \
                    >= START_CLEARANCE:
                out[k, 1] = y + dy
                break
    return out


def wrap_deg(a: float) -> float:
    """Angle in degrees wrapped to (-180, 180].

    Parameters
    ----------
    a : float
        An angle (degrees), any magnitude.

    Returns
    -------
    float
        The same direction in (-180, 180] degrees.

    Examples
    --------
    >>> wrap_deg(270.0), wrap_deg(-180.0), wrap_deg(180.0)
    (-90.0, 180.0, 180.0)
    """
    a = math.fmod(a, 360.0)
    if a > 180.0:
        a -= 360.0
    elif a <= -180.0:
        a += 360.0
    return a


class LaneSupervisor:
    """The UAV's control loop (quadcopter.lua): lanes, tracking and encounter inference.

    Parameters
    ----------
    lanes : list of Lane
        The lane plan, lane order k = 1..N.
    n : int
        Number of robots.
    window_px : float
        |y| bound (px) of the encounter inference.
    lateral_px, progress_px : float
        The stopCirculating thresholds (px).
    budget_ends_flag : bool
        The budget ends a circulation once it is spent, aligned or not (the default);
        False is the original's test, "== 0" on misaligned ticks only, which can be missed.
    keep_flag : bool
        An encounter flag outlives the leg it was raised on.
    reach_px : float
        Distance (px) within which a waypoint counts as reached.
    """

    def __init__(self, lanes: list[Lane], n: int, window_px: float, lateral_px: float,
                 progress_px: float, budget_ends_flag: bool = True, keep_flag: bool = False,
                 reach_px: float = REACH_PX):
        self.lanes = lanes
        self.reach = reach_px
        self.fix_budget = budget_ends_flag
        self.keep_flag = keep_flag
        self.window = window_px
        self.lateral = lateral_px
        self.progress = progress_px
        self.lane_of: list[Lane | None] = [None] * n
        self.wp = [0] * n
        self.done = [False] * n
        self.armed = [True] * n
        self.mode = [NORMAL] * n
        self.budget = [0] * n
        self.x0 = [0.0] * n
        self.y0 = [0.0] * n
        self.stats = dict.fromkeys(("circulations", "resumed_by_position", "resumed_by_budget",
                                    "budget_missed", "escapes"), 0)

    def assign(self, robots: list[int], px: np.ndarray) -> None:
        """Greedy lane assignment over the robots seen at the first step.

        The first ``len(robots)`` lanes are given out (:func:`assign_lanes`); a robot
        that was not seen gets no lane and is only ever told to stop.

        Parameters
        ----------
        robots : list of int
            Indices of the robots seen.
        px : numpy.ndarray
            (len(robots), 2) their tag positions in image-centred pixels, in the same
            order.
        """
        lanes = self.lanes[:len(robots)]
        for lane, q in zip(lanes, assign_lanes(lanes, px), strict=True):
            self.lane_of[robots[q]] = lane

    def on_last_leg(self, k: int) -> bool:
        """Whether robot ``k`` is heading for (or has reached) its last waypoint.

        Parameters
        ----------
        k : int
            Robot index.

        Returns
        -------
        bool
            False for a robot without a lane.
        """
        lane = self.lane_of[k]
        return lane is not None and (self.done[k] or self.wp[k] == len(lane.points) - 1)

    def command(self, k: int, x: float, y: float, heading: float):
        """(kind, payload) for robot ``k`` at (x, y) px with image-frame heading (deg).

        Also advances the robot's waypoint when it is reached (or, in a band, passed),
        and raises, runs down and clears its encounter flag.

        Parameters
        ----------
        k : int
            Robot index.
        x, y : float
            The robot's tag position in image-centred pixels (y north).
        heading : float
            The robot's heading in the image frame (degrees, counter-clockwise from the
            image's x axis, which is east for the study's unrotated UAV).

        Returns
        -------
        tuple of (str, object)
            ``("setspeed", (left, right))`` with wheel speeds in cm/s (:data:`STOP` for a
            robot without a lane, done, or that has just reached a waypoint), or
            ``("stopCirculating", None)`` / ``("normal", None)``, the pair that ends a
            circulation.
        """
        lane = self.lane_of[k]
        if lane is None or self.done[k]:
            return "setspeed", STOP
        tx, ty = lane.points[self.wp[k]]
        if math.hypot(tx - x, ty - y) < self.reach or (lane.banded
                                                       and lane.passed(self.wp[k], x, y)):
            self._advance(k, lane)
            return "setspeed", STOP
        delta = wrap_deg(math.degrees(math.atan2(ty - y, tx - x)) - heading)
        mode = self.mode[k]
        if mode == FLAGGED:
            return self._circulating(k, lane, x, y, delta)
        if mode == ESCAPE:
            return self._escape(k, delta)
        if delta > ALIGN_DEG or delta < -ALIGN_DEG:  # tracking: turn, or drive and re-arm
            cmd = "setspeed", TURN_LEFT if delta > 0 else TURN_RIGHT
        else:
            self.armed[k] = True
            cmd = "setspeed", CRUISE
        if self.armed[k] and delta > ENCOUNTER_DEG and abs(y) <= self.window:
            self.mode[k] = FLAGGED
            self.x0[k], self.y0[k] = x, y
            self.budget[k] = CIRCULATION_BUDGET
            self.stats["circulations"] += 1
        return cmd

    def _advance(self, k: int, lane: Lane) -> None:
        self.wp[k] += 1
        self.armed[k] = False  # re-armed once re-aligned and driving straight
        if self.mode[k] == FLAGGED and not self.keep_flag:
            self.mode[k] = NORMAL  # a new leg starts with a fresh encounter check
        if self.wp[k] == len(lane.points):
            self.done[k] = True

    def _circulating(self, k: int, lane: Lane, x: float, y: float, delta: float):
        self.budget[k] -= 1
        spent = self.budget[k] <= 0 if self.fix_budget else self.budget[k] == 0
        if not self.fix_budget and self.budget[k] == 0 and abs(delta) <= ALIGN_DEG:
            self.stats["budget_missed"] += 1
        if abs(delta) <= ALIGN_DEG and not (self.fix_budget and spent):
            return "setspeed", CRUISE  # no stop test: a budget reaching 0 here is missed
        progress = (y - self.y0[k]) * lane.directions[self.wp[k]]
        back_on_line = abs(x - self.x0[k]) < self.lateral and progress > self.progress
        if back_on_line or spent:
            self.mode[k] = ESCAPE
            self.stats["resumed_by_position" if back_on_line else "resumed_by_budget"] += 1
            return "stopCirculating", None
        return "setspeed", SLOW_LEFT

    def _escape(self, k: int, delta: float):
        if delta > ESCAPE_DEG:
            return "setspeed", SLOW_LEFT
        if delta < -ESCAPE_DEG:
            return "setspeed", SLOW_RIGHT
        self.mode[k] = NORMAL
        self.stats["escapes"] += 1
        return "normal", None


class LaneFollower:
    """The robots' controller (vehicle.lua, states A-E of reference 5.5.3), all robots.

    Parameters
    ----------
    n : int
        Number of robots.
    rules : RandomWalkRules
        The fallback rule set once the hub is lost.
    keep_last_wheels : bool
        Original lost-link behaviour: keep the last wheel speeds instead of the random walk.
    """

    def __init__(self, n: int, rules: RandomWalkRules, keep_last_wheels: bool):
        self.rules = rules
        self.keep_last_wheels = keep_last_wheels
        self.phase = [IDLE] * n
        self.circulating = [False] * n
        self.immunity = [0] * n
        self.last_heard = [0] * n
        self.first_heard = [0] * n
        self.driven = [False] * n
        self.fallback = [False] * n
        self.fallback_since = [0] * n

    def step(self, k: int, msg, overheard: bool, p, wheels: np.ndarray, tick: int) -> None:
        """One controller step of robot ``k``.

        ``msg`` is the first message addressed to it this tick (or None), ``overheard``
        whether the hub's traffic to other robots was heard, ``p`` its proximity row.

        Parameters
        ----------
        k : int
            Robot index.
        msg : commsim.network.network.Message or None
            The first message in the robot's inbox this tick.
        overheard : bool
            The hub was heard talking to another robot this tick (the radio is a
            broadcast medium); it counts as hearing the hub.
        p : sequence of float
            The robot's 12 proximity readings, exp(-d) with d in metres (0 = nothing
            within the ray).
        wheels : numpy.ndarray
            (N, 2) wheel speeds (cm/s) of all robots; row ``k`` is set in place, or left
            as it was to hold the last speeds.
        tick : int
            The engine tick, for the lost-link and recruit timeouts.
        """
        if self.fallback[k]:
            if not self.keep_last_wheels:
                wheels[k] = self.rules.command(k, p)
            return
        if msg is not None or overheard:
            self.last_heard[k] = tick
            if not self.first_heard[k]:
                self.first_heard[k] = tick
        elif tick - self.last_heard[k] > LOST_LINK_TICKS:
            self._fall_back(k, p, wheels, tick)
            return
        if msg is not None and msg.kind != "setspeed":  # setspeed never changes the phase
            self._receive(k, msg.kind)
        if self.phase[k] < DRIVING and self.first_heard[k] \
                and tick - self.first_heard[k] > RECRUIT_WINDOW:
            self._fall_back(k, p, wheels, tick)  # recruit or driving never came
            return
        phase = self.phase[k]
        if phase == SPINNING:
            wheels[k] = SPIN_RIGHT_SLOW
        elif phase == DRIVING:
            cmd = None
            if self.immunity[k] > 0:
                self.immunity[k] -= 1
            else:
                cmd = self._half_circle(k, p)
            if msg is not None and msg.kind == "setspeed" and msg.payload is not None \
                    and not self.circulating[k]:
                cmd = self._pass_by(p, msg.payload)
            if cmd is not None:
                wheels[k] = cmd  # otherwise hold the last wheel speeds (C)

    def _fall_back(self, k: int, p, wheels: np.ndarray, tick: int) -> None:
        self.fallback[k] = True
        self.fallback_since[k] = tick
        if not self.keep_last_wheels:
            wheels[k] = self.rules.command(k, p)

    def _receive(self, k: int, kind: str) -> None:
        phase = self.phase[k]
        if kind == "recruit" and phase == IDLE:
            self.phase[k] = RECRUITED
        elif kind == "driving" and phase == RECRUITED:
            self.phase[k] = DRIVING
            self.driven[k] = True
        elif kind == "stopCirculating" and phase == DRIVING:
            self.phase[k] = SPINNING
        elif kind == "normal" and phase == SPINNING:
            self.phase[k] = DRIVING
            self.circulating[k] = False
            self.immunity[k] = IMMUNITY_TICKS

    def _half_circle(self, k: int, p):
        """Rule A: the robot's own obstacle routine (first match wins)."""
        if p[0] >= NEAR_3CM:
            self.circulating[k] = True
            return SPIN_RIGHT_FAST
        left = p[1] > 0 or p[2] > 0
        if left and p[0] == 0 and (p[11] >= NEAR_3CM or p[10] >= NEAR_3CM):
            return SPIN_RIGHT_SLOW
        if left:
            if p[1] >= NEAR_1CM:
                self.circulating[k] = True
            return BACK_OFF if p[1] >= NEAR_1CM or p[2] >= NEAR_1CM else CREEP_RIGHT
        if p[3] > 0:
            return WRAP_LEFT
        return None

    @staticmethod
    def _pass_by(p, setspeed):
        """Rule B: the UAV's wheel speeds unless an object is close to the side."""
        if p[2] >= NEAR_3CM:
            return PASS_RIGHT
        if p[0] == 0:
            if p[11] >= NEAR_3CM and p[10] >= NEAR_3CM:
                return PASS_LEFT
            if p[10] >= NEAR_4CM:
                return NUDGE_LEFT
            if p[11] >= NEAR_4CM:
                return ARC_LEFT
        return setspeed


@register
class Predetermined(Approach):
    """Predetermined lanes: a static UAV steers every robot along a boustrophedon lane."""

    name = "predetermined"
    summary = "a static UAV drives each robot along a precomputed lane (reference 5.5)"
    ray_length = RAY_LENGTH
    OPTIONS = {
        "fix_vehicle50": Option(False, "vehicle50 starts at 0.625 m, its lane's left column",
                                source="fix"),
        "fix_pixel_scale": Option(False, "lane constants in cm at the true 0.9845 cm/px",
                                  source="fix"),
        "fix_resume_thresholds": Option(False, "the 0.25 / 0.4 resume thresholds read as "
                                               "metres, not pixels", source="fix"),
        "original_lost_link": Option(False, "a robot that loses the hub keeps its wheels, as "
                                            "in the original (default: the random walk)",
                                     source="original"),
        "lost_link_own_messages": Option(False, "only messages to the robot itself count as "
                                                "hearing the hub"),
        "original_budget_check": Option(False, "the original's budget test: \"== 0\" on "
                                               "misaligned ticks only, which can be missed and "
                                               "leave a robot circling for ever (default: a "
                                               "spent budget always ends the circulation)",
                                        source="original"),
        "flag_survives_waypoints": Option(False, "a stale encounter flag outlives its leg"),
        "exit_north": Option(True, "a lane whose last pass runs north (one column per lane) "
                                   "leaves the field through its north edge; false: it ends "
                                   "at its last waypoint inside the field", source="choice"),
        "tag_occlusion": Option("centre", "how obstacles hide tags: the original's four "
                                          "corners, the centre, or not at all",
                                choices=OCCLUSION_TESTS),
    }

    # ------------------------------------------------------------------ construction
    def place(self):
        """Robots at the start of their lanes (10 cm south of the field for the lanes that
        start at its south edge, 5.5.1), facing north; one static UAV.

        Returns
        -------
        robots : GroundRobots
            One robot per lane (:func:`start_positions`), vehicle50 5 cm east at the
            study's size unless ``fix_vehicle50``; robots starting inside the field are
            moved off the obstacles (:func:`clear_of_obstacles`).
        uavs : UAVs
            The hub ``u0`` over the field centre, at 2 m for a 4 m field and higher for a
            larger one, so that it sees the whole field.

        Raises
        ------
        ConfigError
            On ``robots``, if the field's grid cannot hold one lane per robot.
        """
        s, f = self.sim.scenario, self.sim.field
        try:
            pos = start_positions(s.robots, f.width, f.height)
        except ValueError as exc:
            raise ConfigError("robots", f"predetermined: {exc}") from None
        if self.sim.scenario.is_study_size() and not self.opts["fix_vehicle50"]:
            pos[VEHICLE50, 0] += VEHICLE50_OFFSET
        inside = pos[:, 1] > -f.half_h
        if inside.any():  # lanes of a band inside the field start on their first row
            pos[inside] = clear_of_obstacles(pos[inside], self.sim.layout.xy)
        robots = GroundRobots(pos=pos, yaw=np.full(s.robots, START_YAW))
        z = UAV_Z * self._altitude_factor()
        uavs = UAVs(pos=np.zeros((1, 2)), yaw=np.zeros(1), z=np.array([z]), ids=[HUB])
        return robots, uavs

    def _altitude_factor(self) -> float:
        """How much higher than 2 m the UAV flies to see a field larger than 4 m (9)."""
        f = self.sim.field
        return max(1.0, f.width / STUDY_FIELD, f.height / STUDY_FIELD)

    def setup(self) -> Installation:
        """Lane plan, supervisor, robot controllers, star topology and radio ranges.

        Returns
        -------
        Installation
            A :class:`~commsim.topologies.star.Star` with hub ``u0`` and every robot as a
            child, and ranges of :data:`UAV_RANGE` (m) for the hub and
            :data:`ROBOT_RANGE` (m) for the robots.
        """
        sim = self.sim
        n = len(sim.world.robots)
        self.nodes = list(sim.world.robots.ids)
        self.star = Star(HUB, self.nodes)
        factor = self._altitude_factor()
        self.camera = PREDETERMINED_CAMERA if factor == 1.0 else Camera(
            focal=PREDETERMINED_CAMERA.focal, near=PREDETERMINED_CAMERA.near,
            far=PREDETERMINED_CAMERA.far * factor)
        occlusion = self.opts["tag_occlusion"]
        u, r = sim.world.uavs, sim.world.robots
        detector = TagDetector(self.camera, 1, n, None if occlusion == "none"
                               else sim.world.obstacles, corners=occlusion == "corners")
        self._detect = detector.bind(u.pos, u.yaw, u.z, r.pos, r.yaw, u.failed)
        uav_z = float(sim.world.uavs.z[0])
        self.scale = self.camera.focal / self.camera.depth(uav_z)  # px per m at the tags
        # the code's belief: 1 px = 1 cm at 2 m, i.e. factor cm per px higher up
        unit = self.scale / UNITS_PER_M if self.opts["fix_pixel_scale"] else 1.0 / factor
        # pixel rules keep the ground distances they have at 2 m (1 px = 1 cm)
        resume = UNITS_PER_M * unit if self.opts["fix_resume_thresholds"] else 1.0 / factor
        lanes = plan_lanes(n, sim.field.width, sim.field.height, unit,
                           exit_north=self.opts["exit_north"])
        window = WINDOW_UNITS * sim.field.half_h / (STUDY_FIELD / 2) * unit
        self.uav = LaneSupervisor(lanes, n, window, RESUME_LATERAL * resume,
                                  RESUME_PROGRESS * resume, not self.opts["original_budget_check"],
                                  self.opts["flag_survives_waypoints"], REACH_PX / factor)
        rules = RandomWalkRules(n, sim.rngs["behaviour"])
        self.robots = LaneFollower(n, rules, self.opts["original_lost_link"])
        self.inside_ending = any(lane.exit == INSIDE for lane in lanes)
        self._exit: np.ndarray | None = None
        self.finished_lane = [False] * n
        self.finish_tick = [0] * n
        self.hub_dead_at = 0
        return Installation(self.star, {HUB: UAV_RANGE, **dict.fromkeys(self.nodes, ROBOT_RANGE)})

    # ------------------------------------------------------------------------ ticks
    @property
    def hub_alive(self) -> bool:
        """Whether the UAV is up (the engine marks it failed and kills its node)."""
        return not self.sim.world.uavs.failed[0] and HUB not in self.sim.network.dead

    def control(self, tick: int) -> None:
        """The UAV's step first (it is created first in the original), then the robots'.

        Parameters
        ----------
        tick : int
            The engine tick: the UAV assigns lanes and sends "recruit" at tick 1,
            "driving" at tick 2, and one command per seen robot from then on.
        """
        if self.hub_alive:
            self._uav_step(tick)
        r = self.sim.world.robots
        prox, failed, wheels = r.prox.tolist(), r.failed.tolist(), r.wheels
        mail = self.sim.network.inboxes()
        firsts = [(box[0] if box else None) for box in map(mail.get, self.nodes)]
        # The radio is a broadcast medium: every robot overhears the hub's traffic to the
        # others, so silence means the hub is gone, not that this robot's tag is hidden.
        heard = any(firsts) and not self.opts["lost_link_own_messages"]
        step = self.robots.step
        for k, msg in enumerate(firsts):
            if not failed[k]:
                step(k, msg, heard, prox[k], wheels, tick)
        if any(self.robots.fallback):
            self.robots.rules.tick()

    def _uav_step(self, tick: int) -> None:
        u, r, net = self.sim.world.uavs, self.sim.world.robots, self.sim.network
        seen, bx, by, _ = self._detect()
        robots = [k for k, v in enumerate(seen[0].tolist()) if v]  # cheaper than flatnonzero
        scale = self.scale  # Python floats multiply as numpy's float64 do: the same bits
        px = [v * scale for v in bx[0].tolist()]
        py = [v * scale for v in by[0].tolist()]
        nodes = self.nodes
        receivers = [nodes[k] for k in robots]
        if tick == RECRUIT_TICK:
            self.uav.assign(robots, np.array([[px[k], py[k]] for k in robots]).reshape(-1, 2))
            net.send_many(HUB, receivers, "recruit")
            return
        if tick == DRIVING_TICK:
            net.send_many(HUB, receivers, "driving")
            return
        uyaw, degrees = float(u.yaw[0]), math.degrees  # the same bits as numpy's degrees
        heading = [degrees(v - uyaw) for v in r.yaw.tolist()]
        command = self.uav.command
        kinds, payloads = [], []
        for k in robots:
            kind, payload = command(k, px[k], py[k], heading[k])
            kinds.append(kind)
            payloads.append(payload)
        net.send_many(HUB, receivers, kinds, payloads)

    def post_step(self, tick: int) -> None:
        """Boundary reflection for robots that fell back to the random walk.

        Parameters
        ----------
        tick : int
            The engine tick (unused).
        """
        if self.opts["original_lost_link"] or not any(self.robots.fallback):
            return
        r, f = self.sim.world.robots, self.sim.field
        skip = r.failed | ~np.array(self.robots.fallback)
        reflect(r.pos, r.yaw, skip, f.half_w, f.half_h, self.sim.rngs["behaviour"])

    # ------------------------------------------------------------------ termination
    def finished(self, step: int) -> bool:
        """Every non-failed, supervised robot has finished its lane (7.5, inferred for
        failures and for lanes that do not leave the field through the south edge);
        fallback robots end by stagnation (k3).

        Parameters
        ----------
        step : int
            The recorded step just recorded.

        Returns
        -------
        bool
            Never before step 700 unless some lane ends inside the field; then True once
            every robot has finished its lane, has failed, or has fallen back, and the
            fallback robots (if any) have found no new cell for
            :data:`STAGNATION_TICKS` steps.
        """
        if step < TERMINATION_MIN_TICK and not self.inside_ending:
            return False
        r = self.sim.world.robots
        failed, fallback = r.failed.tolist(), self.robots.fallback
        if self._exit is None:  # lanes are assigned at tick 1
            self._exit = [INSIDE if lane is None else lane.exit for lane in self.uav.lane_of]
        half = self.sim.field.half_h
        finished_lane = self.finished_lane
        ys = None
        for k, exit_ in enumerate(self._exit):
            if finished_lane[k] or failed[k] or fallback[k]:
                continue
            # only a robot out of its exit edge, or one whose lane ends inside, can finish
            if exit_ != INSIDE:
                if ys is None:
                    ys = r.pos[:, 1].tolist()
                if not (ys[k] < -half if exit_ == SOUTH else exit_ == NORTH and ys[k] > half):
                    continue
            if self._lane_complete(k, step):
                finished_lane[k] = True
                self.finish_tick[k] = step
        waiting = False
        for k, done in enumerate(finished_lane):
            if done or failed[k]:
                continue
            if not fallback[k]:
                return False
            waiting = True
        return not waiting or self.sim.recorder.stagnant_for() >= STAGNATION_TICKS

    def _lane_complete(self, k: int, step: int) -> bool:
        lane = self.uav.lane_of[k]
        if lane is None or not self.robots.driven[k]:
            return False
        if lane.exit == INSIDE:
            return self.uav.done[k]
        y, half = self.sim.world.robots.pos[k, 1], self.sim.field.half_h
        out = y < -half if lane.exit == SOUTH else y > half
        return out and step >= TERMINATION_MIN_TICK and self.uav.on_last_leg(k)

    # ----------------------------------------------------------- topology and results
    def uav_for_role(self, role: str) -> str | None:
        """u0 is the hub while it is alive.

        Parameters
        ----------
        role : str
            A UAV role; only ``"hub"`` exists here.

        Returns
        -------
        str or None
            ``"u0"`` for ``"hub"`` while it is alive, else None.
        """
        return HUB if role == "hub" and self.hub_alive else None

    def on_uav_failure(self, node: str) -> None:
        """The hub leaves the star; robots notice the silence and fall back.

        Parameters
        ----------
        node : str
            The failed UAV's id; only ``"u0"`` exists, and its failure step is recorded
            as ``hub_failed_step``.
        """
        if node == HUB:
            self.hub_dead_at = self.sim.step

    def extra_results(self) -> dict:
        """Circulation counts, lane completion ticks and fallback use.

        Returns
        -------
        dict
            ``predetermined_circulations``, ``predetermined_resumed_by_position``,
            ``predetermined_resumed_by_budget``, ``predetermined_budget_missed`` and
            ``predetermined_escapes`` (counts over all robots); ``lanes_completed``;
            ``lane_completion_ticks`` (each robot's finishing step, ``;``-separated, 0
            if unfinished); ``lane_completion_max`` (the last finishing step, 0 if
            none); ``hub_failed_step`` (0 if the hub never failed); ``fallback_robots``
            and ``fallback_robot_ticks`` (robot-ticks spent in the random walk).
        """
        end = self.sim.step
        fb = self.robots
        out = {f"predetermined_{k}": v for k, v in self.uav.stats.items()}
        done = [t for t, ok in zip(self.finish_tick, self.finished_lane, strict=True) if ok]
        out["lanes_completed"] = len(done)
        out["lane_completion_ticks"] = ";".join(str(t) for t in self.finish_tick)
        out["lane_completion_max"] = max(done) if done else 0
        out["hub_failed_step"] = self.hub_dead_at
        out["fallback_robots"] = sum(fb.fallback)
        out["fallback_robot_ticks"] = sum(end - since + 1 for since, on in
                                          zip(fb.fallback_since, fb.fallback, strict=True) if on)
        return out
