"""Robot side of both formations: what a connected robot does with its orders.

The VNS move mapping (:func:`vns_move`, with the target-behind turn), the connected-robot
obstacle rules in normal and avoid2 modes (countFlag, flagTurn), the decay of the last
command when no drive arrives, the lane-keeping nudges and "avoid" (reference 4.3,
5.3.4, 5.3.6). :func:`parse_orders` turns an inbox into an :class:`Orders` record.

Units: wheel commands in rad/s (L, R).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..rules import STOP
from .constants import SMALL_N, WARMUP_TICKS

__all__ = [
    "AVOID2_WHEELS", "AVOID_LEFT", "AVOID_RIGHT", "BEHIND_FIRST", "BEHIND_SPIN",
    "BEHIND_SPIN_TICKS", "CONNECTED_CLAMP", "CONNECTED_SCALE", "COUNT_FLAG",
    "COUNT_FLAG_QUIET", "DRIVE_DECAY", "FREE_CLAMP", "FREE_SCALE", "FRONT_HALF",
    "INIT_BEHIND", "MIN_X", "NEAR", "NORMAL_VECTORS", "NORMAL_WHEELS", "NOTHING_NEAR",
    "NUDGE_LEFT",
    "NUDGE_LEFT_HOLD", "NUDGE_RIGHT", "NUDGE_RIGHT_HOLD", "ORDER_FLAGS", "SIDE_HOLD",
    "TURN_THROUGH_CONTACT_HELP", "FormationRules", "Orders", "parse_orders", "prox_rows",
    "vns_move",
]

# VNS move mapping (reference 4.3)
MIN_X = 0.3
"""|x| below this is replaced by +-0.3 in the divisor (reference 4.3 step 1)."""
CONNECTED_SCALE = 15.0
"""Scale s of robots connected to a UAV (reference 4.3 step 4)."""
CONNECTED_CLAMP = 10.0
"""Clamp c of robots connected to a UAV (reference 4.3 step 4)."""
FREE_SCALE = 20.0
"""Scale s of unconnected (random-walking) robots (reference 4.3 step 4)."""
FREE_CLAMP = 7.0
"""Clamp c of unconnected (random-walking) robots (reference 4.3 step 4)."""
BEHIND_FIRST = (-3.0, 10.0)
"""First tick of the target-behind turn, left; mirrored when flagTurn = 1 (ref. 4.3 step 5)."""
BEHIND_SPIN = (-10.0, 10.0)
"""Following ticks of the target-behind turn, left; mirrored when flagTurn = 1 (ref. 4.3)."""
BEHIND_SPIN_TICKS = 6
"""Ticks of BEHIND_SPIN after the first turn tick (reference 4.3 step 5)."""
INIT_BEHIND = (-40.0, 40.0)
"""Target-behind command during initialisation, mirrored when flagTurn = 1 (ref. 4.3 step 6)."""

# Orders (reference 5.3.4)
DRIVE_DECAY = 0.1
"""Factor applied to the last command in every tick without a drive (reference 5.3.4)."""
NUDGE_LEFT = (3.0, 10.0)
"""One-tick command of "adjust_left" (reference 5.3.4)."""
NUDGE_RIGHT = (10.0, 3.0)
"""One-tick command of "adjust_right" (reference 5.3.4)."""
NUDGE_LEFT_HOLD = 4
"""Ticks further left nudges are ignored after one is executed (reference 5.3.4)."""
NUDGE_RIGHT_HOLD = 3
"""Ticks further right nudges are ignored after one is executed (reference 5.3.4)."""
AVOID_LEFT = (-10.0, 10.0)
"""Effect of "avoid" with sensor 12 firing: spin left (reference 5.3.4)."""
AVOID_RIGHT = (10.0, -10.0)
"""Effect of "avoid" with sensor 2 firing: spin right (reference 5.3.4)."""

# Connected-robot obstacle rules (reference 5.3.6); sensor k is index k - 1
NEAR = 0.99
"""A reading of 0.99: an object within about 1 cm (reference 4.2)."""
COUNT_FLAG = 10
"""countFlag4/10 value on a fresh 90-degree contact (reference 5.3.6)."""
COUNT_FLAG_QUIET = 30
"""A contact is fresh if the sensor did not fire in the previous 30 ticks (reference 5.3.6)."""
SIDE_HOLD = 20
"""Ticks the random side of the front-only rule is held (reference 5.3.6 rule 7)."""
NORMAL_VECTORS = {
    "s12": (0.2, 0.2), "s2": (0.2, -0.2), "s3": (0.2, -0.08), "s4_wrap": (0.5, 0.1),
    "s4_drift": (0.5, -0.02), "s11_near": (0.0, 1.0), "s11": (0.2, 0.08),
    "s10_wrap": (0.5, -0.1), "s10_drift": (0.5, 0.02), "s1_right": (1.0, -0.8),
    "s1_left": (1.0, 0.8),
}
"""Command vectors of the normal-mode rules, fed to the VNS mapping (reference 5.3.6)."""
AVOID2_WHEELS = {
    "s4": (10.0, 3.0), "s10": (3.0, 10.0), "s12": (-2.8, 5.2), "s2": (5.2, -2.8),
    "s3": (5.5, -2.5), "s11": (-2.5, 5.5), "s11_near": (-10.0, 10.0),
}
"""Wheel commands of the avoid2-mode rules (reference 5.3.6)."""
FRONT_HALF = (0, 1, 2, 3, 9, 10, 11)
"""Sensors 1, 2, 3, 4, 10, 11, 12: the ones whose sum decides the override (ref. 5.3.6)."""

# ------------------------------------------------------------------------ VNS mapping
def vns_move(x: float, y: float, scale: float = CONNECTED_SCALE,
             clamp: float = CONNECTED_CLAMP) -> tuple[float, float, bool]:
    """Planar command vector -> wheels (L, R) and whether the target is behind (ref. 4.3).

    ``behind`` is True when the unscaled L and R are both negative (the caller decides the
    target-behind turn); the wheels are then the plain scaled and clamped values.

    Parameters
    ----------
    x, y : float
        Command vector in the robot's frame (x forward, y left), unitless.
    scale : float, default CONNECTED_SCALE
        Scale s of the wheel speeds (15 connected, 20 random-walking).
    clamp : float, default CONNECTED_CLAMP
        Clamp c: wheel speeds are limited to [-c, c] rad/s (10 connected, 7 random-walking).

    Returns
    -------
    left, right : float
        Wheel speeds (rad/s).
    behind : bool
        Whether the target lies behind the robot.

    Examples
    --------
    >>> import math
    >>> c = math.cos(math.radians(30)); L, R, _ = vns_move(c, 0.5); round(L, 1), R
    (4.3, 10.0)
    >>> vns_move(1.0, 0.0)[:2], vns_move(0.0, 1.0)[:2]
    ((10.0, 10.0), (-10.0, 10.0))
    >>> vns_move(-0.866, 0.5)[2]
    True
    """
    xc = x if abs(x) >= MIN_X else (MIN_X if x >= 0 else -MIN_X)
    q = y / xc
    left, right = x - q, x + q
    behind = left < 0 and right < 0
    left, right = left * scale, right * scale
    left = clamp if left > clamp else (-clamp if left < -clamp else left)
    right = clamp if right > clamp else (-clamp if right < -clamp else right)
    return left, right, behind


def _mirror(cmd: tuple[float, float]) -> tuple[float, float]:
    return cmd[1], cmd[0]


_INIT_SPINS = (INIT_BEHIND, _mirror(INIT_BEHIND))

TURN_THROUGH_CONTACT_HELP = (
    "a robot turning round to a target behind it finishes its turn although its front "
    "half senses something (false: the obstacle rules cut the turn short, as in the "
    "original; default: false on the study's 4 m field, true on larger fields)")
"""The help of both formations' option ``turn_through_contact``."""


NORMAL_WHEELS = {k: vns_move(*v)[:2] for k, v in NORMAL_VECTORS.items()}
"""The normal-mode rule commands as wheels ((-7, 10), (10, -7), (7, -1), ...)."""


# ------------------------------------------------------------------------ orders (inbox)
@dataclass(slots=True)
class Orders:
    """What a connected robot was told this tick by its parent."""

    drive: tuple[float, float] | None = None
    """Unit (or zero) vector to the slot in the robot's own frame, or None if no drive."""
    normal: bool = False
    avoid: bool = False
    avoid2: bool = False
    adjust_left: bool = False
    adjust_right: bool = False
    heard: bool = False
    """Any message from the parent arrived."""
    other: list = field(default_factory=list)
    """Messages of other kinds (recruit, lost_dismiss, branch ...), for the caller."""


ORDER_FLAGS = ("normal", "avoid", "avoid2", "adjust_left", "adjust_right")


def parse_orders(msgs, parent: str | None) -> Orders:
    """Sort an inbox into :class:`Orders`; only the parent's orders count.

    Messages from other senders, and kinds other than the orders, go to ``other``.

    Parameters
    ----------
    msgs : sequence of Message
        This tick's inbox of the robot (:class:`commsim.network.network.Message`).
    parent : str or None
        Node id of the robot's parent; ``None`` (not connected) counts no message as an
        order.

    Returns
    -------
    Orders
        ``drive`` is the payload of the parent's last ``"drive"``; ``heard`` says whether
        the parent sent anything.

    Examples
    --------
    >>> from commsim.network.network import Message
    >>> inbox = [Message("u0", "r1", "drive", (1.0, 0.0), 8, 5),
    ...          Message("u0", "r1", "avoid", None, 8, 5), Message("u3", "r1", "drive", None, 8, 5)]
    >>> o = parse_orders(inbox, "u0")
    >>> o.drive, o.avoid, o.heard, [m.sender for m in o.other]
    ((1.0, 0.0), True, True, ['u3'])
    """
    if len(msgs) == 1 and parent is not None:  # the usual inbox: this tick's drive alone
        m = msgs[0]
        if m.kind == "drive" and m.sender == parent:
            return Orders(m.payload, heard=True)
    o = Orders()
    for m in msgs:
        kind = m.kind
        if m.sender != parent or parent is None:
            o.other.append(m)
            continue
        o.heard = True
        if kind == "drive":
            o.drive = m.payload
        elif kind in ORDER_FLAGS:
            setattr(o, kind, True)
        else:
            o.other.append(m)
    return o


# ------------------------------------------------------------------------ robot side
class FormationRules:
    """The connected-robot controller of both formations, for ``n`` robots (ref. 5.3.4-6).

    One instance keeps each robot's state (flagTurn, countFlags, target-behind turn,
    nudge holds, last vector and last obstacle command). Call :meth:`command` once per
    tick for each connected, live robot.

    Parameters
    ----------
    n : int
        Number of robots.
    rng : numpy.random.Generator
        Draws the random side of the front-only rule.
    warmup : int
        Last tick of the initialisation phase (1000).
    scale, clamp : float
        The VNS mapping's scale and clamp (reference 4.3).
    nudge_interrupts_turn : bool
        Whether a lane-keeping nudge cuts into the 7-tick target-behind turn. The
        reference is silent; by default the turn runs its course (obstacle rules still
        override it) and nudges wait: with them cutting in, a robot whose slot is behind
        it and a little to one side can lock into a cycle of turn, nudge and spin and be
        left behind (docs/model.md, "Formations at any size").
    turn_through_contact : bool
        Whether a robot turning round to a target behind it finishes its turn although
        its front half senses something (new, derived; the default, False, is the
        original's rule: the obstacle commands override the turn). A turn spins the robot
        almost on the spot, so it runs into nothing; cut short by a robot beside it, it
        drives on away from its target (docs/model.md, "Robots locked side by side").
    """

    def __init__(self, n: int, rng: np.random.Generator, warmup: int = WARMUP_TICKS,
                 scale: float = CONNECTED_SCALE, clamp: float = CONNECTED_CLAMP,
                 nudge_interrupts_turn: bool = False, turn_through_contact: bool = False):
        self.rng = rng
        self.nudge_interrupts_turn = nudge_interrupts_turn
        self.turn_through_contact = turn_through_contact
        self.warmup = warmup
        self.scale, self.clamp = scale, clamp
        never = -10 ** 9
        self.flag_turn = [0] * n
        self.turn_start = [never] * n
        self.turn_sign = [0] * n
        self.count4 = [0] * n
        self.count10 = [0] * n
        self.last4 = [never] * n
        self.last10 = [never] * n
        self.side_until = [never] * n
        self.side_right = [False] * n
        self.prev_obstacle: list[tuple[float, float] | None] = [None] * n
        self.left_hold = [never] * n
        self.right_hold = [never] * n
        self.vec = [(0.0, 0.0)] * n

    def reset(self, k: int) -> None:
        """Forget robot ``k``'s last command (when it joins a parent).

        Clears its last drive vector and ends any target-behind turn.

        Parameters
        ----------
        k : int
            Robot index (``r<k>``).
        """
        self.vec[k] = (0.0, 0.0)
        self.turn_start[k] = -10 ** 9

    def turning(self, k: int, tick: int, uav: tuple[float, float]) -> bool:
        """Whether robot ``k`` is turning round to a target behind it this tick.

        Parameters
        ----------
        k : int
            Robot index.
        tick : int
            The current tick.
        uav : tuple of float
            This tick's command from :meth:`uav_command`, which starts the turn.

        Returns
        -------
        bool
            True within the 7-tick turn, or while it spins with :data:`INIT_BEHIND`
            during initialisation.

        Examples
        --------
        >>> rules = FormationRules(1, np.random.default_rng(0))
        >>> uav = rules.uav_command(0, 1500, -1.0, 0.0)
        >>> rules.turning(0, 1500, uav), rules.turning(0, 1507, (10.0, 10.0))
        (True, False)
        >>> rules.turning(0, 900, rules.uav_command(0, 900, -1.0, 0.0))
        True
        """
        return tick - self.turn_start[k] <= BEHIND_SPIN_TICKS or uav in _INIT_SPINS

    # -------------------------------------------------------------------- UAV command
    def uav_command(self, k: int, tick: int, x: float, y: float) -> tuple[float, float]:
        """Wheels for command vector (x, y), with the target-behind turn (reference 4.3).

        A target behind the robot starts a 7-tick turn (:data:`BEHIND_FIRST`, then
        :data:`BEHIND_SPIN`, mirrored when flagTurn = 1); during initialisation it spins with
        :data:`INIT_BEHIND` instead.

        Parameters
        ----------
        k : int
            Robot index.
        tick : int
            The current tick.
        x, y : float
            Command vector in the robot's frame (x forward, y left).

        Returns
        -------
        tuple of float
            Wheel speeds (L, R) in rad/s.

        Examples
        --------
        >>> rules = FormationRules(1, np.random.default_rng(0))
        >>> rules.uav_command(0, 1500, 1.0, 0.0), rules.uav_command(0, 1500, -1.0, 0.0)
        ((10.0, 10.0), (-3.0, 10.0))
        """
        since = tick - self.turn_start[k]
        if since <= BEHIND_SPIN_TICKS:
            cmd = BEHIND_FIRST if since == 0 else BEHIND_SPIN
            return _mirror(cmd) if self.turn_sign[k] else cmd
        left, right, behind = vns_move(x, y, self.scale, self.clamp)
        if not behind:
            return left, right
        if tick <= self.warmup:
            return _mirror(INIT_BEHIND) if self.flag_turn[k] else INIT_BEHIND
        self.turn_start[k] = tick
        self.turn_sign[k] = self.flag_turn[k]
        return _mirror(BEHIND_FIRST) if self.turn_sign[k] else BEHIND_FIRST

    # ----------------------------------------------------------------- obstacle rules
    def _count_flags(self, k: int, tick: int, p) -> None:
        fresh4 = p[3] > 0 and tick - self.last4[k] > COUNT_FLAG_QUIET
        fresh10 = p[9] > 0 and tick - self.last10[k] > COUNT_FLAG_QUIET
        if p[3] > 0:
            self.last4[k] = tick
        if p[9] > 0:
            self.last10[k] = tick
        if fresh4:
            self.count4[k] = COUNT_FLAG
        elif fresh10:
            self.count10[k] = COUNT_FLAG

    def normal_rules(self, k: int, tick: int, p) -> tuple[float, float] | None:
        """Normal-mode obstacle command (reference 5.3.6), or None if no rule sensor fires.

        Sets flagTurn and runs the countFlag and random-side holds as the rules fire.

        Parameters
        ----------
        k : int
            Robot index.
        tick : int
            The current tick.
        p : sequence of float
            The robot's 12 proximity readings in [0, 1], sensor k at index k - 1.

        Returns
        -------
        tuple of float or None
            Wheel speeds (L, R) in rad/s, from :data:`NORMAL_WHEELS`.
        """
        w = NORMAL_WHEELS
        if p[11] > 0:
            self.flag_turn[k] = 1
            return w["s12"]
        if p[1] > 0:
            self.flag_turn[k] = 0
            return w["s2"]
        if p[2] > 0:
            self.flag_turn[k] = 0
            return w["s3"]
        if p[3] > 0:
            self.flag_turn[k] = 0
            if self.count4[k] > 0:
                self.count4[k] -= 1
                return w["s4_wrap"]
            return w["s4_drift"]
        if p[10] > 0:
            self.flag_turn[k] = 1
            return w["s11"] if p[10] < NEAR else w["s11_near"]
        if p[9] > 0:
            self.flag_turn[k] = 1
            if self.count10[k] > 0:
                self.count10[k] -= 1
                return w["s10_wrap"]
            return w["s10_drift"]
        if p[0] > 0:
            if tick >= self.side_until[k]:
                self.side_right[k] = self.rng.random() > 0.5
                self.side_until[k] = tick + SIDE_HOLD
            self.flag_turn[k] = 0 if self.side_right[k] else 1
            return w["s1_right"] if self.side_right[k] else w["s1_left"]
        return None

    def avoid2_rules(self, k: int, p) -> tuple[float, float] | None:
        """avoid2-mode obstacle command (reference 5.3.6); front only reuses the last one.

        Parameters
        ----------
        k : int
            Robot index.
        p : sequence of float
            The robot's 12 proximity readings in [0, 1].

        Returns
        -------
        tuple of float or None
            Wheel speeds (L, R) in rad/s, from :data:`AVOID2_WHEELS`; when only sensor 1 fires,
            the robot's last obstacle command (``None`` if it has none).
        """
        w = AVOID2_WHEELS
        if p[3] > 0:
            return w["s4"]
        if p[9] > 0:
            return w["s10"]
        if p[11] > 0:
            return w["s12"]
        if p[1] > 0:
            return w["s2"]
        if p[2] > 0:
            return w["s3"]
        if p[10] > 0:
            return w["s11"] if p[10] < NEAR else w["s11_near"]
        return self.prev_obstacle[k]

    # ------------------------------------------------------------------------ command
    def command(self, k: int, tick: int, p, orders: Orders) -> tuple[float, float]:
        """Wheels of connected robot ``k`` this tick from proximity row ``p`` and orders.

        The drive vector (or the last one decayed by :data:`DRIVE_DECAY`) goes through
        :meth:`uav_command`; a front sensor firing hands control to "avoid" or to the
        obstacle rules of the current mode (with ``turn_through_contact``, not while the
        robot is in its target-behind turn); otherwise a pending nudge is executed,
        unless the robot is in a target-behind turn and nudges may not interrupt it.

        Parameters
        ----------
        k : int
            Robot index.
        tick : int
            The current tick.
        p : sequence of float
            The robot's 12 proximity readings in [0, 1].
        orders : Orders
            What its parent told it this tick (:func:`parse_orders`).

        Returns
        -------
        tuple of float
            Wheel speeds (L, R) in rad/s.

        Examples
        --------
        >>> rules = FormationRules(1, np.random.default_rng(0))
        >>> rules.command(0, 1500, NOTHING_NEAR, Orders(drive=(1.0, 0.0)))
        (10.0, 10.0)
        """
        self._count_flags(k, tick, p)
        if orders.drive is not None:
            x, y = orders.drive
        else:
            x, y = self.vec[k]
            x, y = x * DRIVE_DECAY, y * DRIVE_DECAY
        self.vec[k] = (x, y)
        uav = self.uav_command(k, tick, x, y)
        front = p[0] + p[1] + p[2] + p[3] + p[9] + p[10] + p[11] > 0
        if front:
            if orders.avoid and not orders.normal:
                return AVOID_LEFT if p[11] > 0 else (AVOID_RIGHT if p[1] > 0 else STOP)
            if self.turn_through_contact and self.turning(k, tick, uav):
                return uav
            if orders.normal or (not orders.avoid2 and tick >= self.warmup):
                cmd = self.normal_rules(k, tick, p)
            elif orders.avoid2 and tick > self.warmup:
                cmd = self.avoid2_rules(k, p)
            else:  # initialisation: the normal table stands in for the init-phase rules
                cmd = self.normal_rules(k, tick, p)
            if cmd is None:
                return uav
            self.prev_obstacle[k] = cmd
            return cmd
        if not self.nudge_interrupts_turn and tick - self.turn_start[k] <= BEHIND_SPIN_TICKS:
            return uav  # a robot turning round is not in its lane: nudges wait
        if orders.adjust_left and tick > self.left_hold[k]:
            self.left_hold[k] = tick + NUDGE_LEFT_HOLD
            return NUDGE_LEFT
        if orders.adjust_right and tick > self.right_hold[k]:
            self.right_hold[k] = tick + NUDGE_RIGHT_HOLD
            return NUDGE_RIGHT
        return uav


NOTHING_NEAR = (0.0,) * 12
"""The proximity row of a robot that senses nothing (shared, read only)."""


def prox_rows(prox: np.ndarray, n: int) -> list:
    """Proximity rows as lists; beyond SMALL_N robots the rows of robots that sense
    nothing (most of them) share one row of zeros instead of being converted.

    Parameters
    ----------
    prox : numpy.ndarray
        (n, 12) proximity readings in [0, 1], one row per robot, sensor k at index k - 1.
    n : int
        Number of robots (rows of ``prox``).

    Returns
    -------
    list
        n rows of 12 floats: lists, or the shared read-only :data:`NOTHING_NEAR` tuple for
        robots that sense nothing (only beyond :data:`SMALL_N` robots).

    Examples
    --------
    >>> rows = prox_rows(np.zeros((100, 12)), 100)
    >>> rows[0] is rows[1], rows[0][:2]
    (True, (0.0, 0.0))
    """
    if n <= SMALL_N:
        return prox.tolist()
    rows = [NOTHING_NEAR] * n
    near = np.flatnonzero(prox.any(axis=1)).tolist()
    for k, row in zip(near, prox[near].tolist(), strict=True):
        rows[k] = row
    return rows
