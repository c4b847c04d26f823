"""The formations' loop-function reflection window (reference 5.3.5)."""

from __future__ import annotations

import numpy as np

from commsim.config.scenario import STUDY_FIELD

from .brain import BrainSweep
from .constants import SMALL_N, WARMUP_TICKS

__all__ = ["REFLECT_FROM", "SOUTH_EXEMPT_DELAY", "SOUTH_EXIT", "FormationBoundary",
           "south_exit_every_pass"]

REFLECT_FROM = 300
"""Reflection starts at tick warm-up + 300 = 1300 (reference 5.3.5)."""
SOUTH_EXEMPT_DELAY = 1308
"""The south exception starts after tick 4760 = 1308 ticks after the last (southward) pass
starts at tick 3452 for 8 robots (reference 5.3.5); generalised as that delay."""

SOUTH_EXIT = ("auto", "last", "every")
"""Which southward passes may leave the field south and come back in: ``"last"`` (the
original's loop function: only the last pass leaves), ``"every"`` (every southward pass,
through the turn into the next northward pass) or ``"auto"`` (``"last"`` on the study's
4 m field, ``"every"`` on larger fields)."""


def south_exit_every_pass(rule: str, field_width: float) -> bool:
    """Whether every southward pass may leave south, for the option ``south_exit``.

    Parameters
    ----------
    rule : {"auto", "last", "every"}
        The option's value (:data:`SOUTH_EXIT`).
    field_width : float
        The field's width (m).

    Returns
    -------
    bool
        True for ``"every"``, and for ``"auto"`` on a field wider than the study's 4 m.

    Examples
    --------
    >>> south_exit_every_pass("auto", 4.0), south_exit_every_pass("auto", 8.0)
    (False, True)
    """
    if rule == "auto":
        return field_width > STUDY_FIELD
    return rule == "every"


class FormationBoundary:
    """The formations' loop-function reflection window (reference 5.3.5).

    Every robot is reflected from tick 1300 on (REFLECT_FROM ticks after the sweep
    starts, which is tick 1000 unless a hybrid brain waits for its formation). Once a
    pass is southward and has run SOUTH_EXEMPT_DELAY ticks (after tick 4760 for 8 robots,
    whose only southward pass is the last), the south edge no longer reflects robots at
    x <= the east edge of that lane (x <= 0 for 8 robots), so the formation can leave the
    field at the south end.

    A formation that turns at the south end (4 robots: passes north, south, north,
    south) needs the same there: it hovers, shifts and starts north again with its line
    0.11 m south of the field, where the reflection would re-head its robots every tick
    and strand them while the brain shifts away (derived; the original reflects nobody
    before tick 1300, the first 300 ticks of its first northward pass, and nobody of the
    last lane at the end). So the exception of a southward pass lasts through the
    manoeuvre and the first REFLECT_FROM ticks of the northward pass that follows.
    """

    def __init__(self, sweep: BrainSweep, lanes: np.ndarray, width: float,
                 start: int = WARMUP_TICKS + REFLECT_FROM, delay: int = SOUTH_EXEMPT_DELAY,
                 every_southward_pass: bool = True):
        self.every_southward_pass = every_southward_pass
        """Whether every southward pass (not only the last) lets its lane out south and
        back in (False: only the last pass, as the original's loop function does)."""
        self.sweep = sweep
        self.lanes = lanes
        self.width = width
        self.start = start
        self.delay = delay

    def south_exempt_x(self, tick: int) -> float | None:
        """Robots at x <= this value may leave south now (None: no exception).

        Parameters
        ----------
        tick : int
            The current tick.

        Returns
        -------
        float or None
            World x (m) of the east edge of the lane whose exception holds: the current lane
            once a southward pass has run ``delay`` ticks, or the previous lane in the first
            ticks of the northward pass after it; ``None`` otherwise.
        """
        s = self.sweep
        if not self.every_southward_pass:
            if not s.last_pass or s.direction != -1 or tick <= s.pass_start_tick + self.delay:
                return None
            return float(self.lanes[s.pass_index]) + self.width / 2
        if s.direction == -1:
            if tick <= s.pass_start_tick + self.delay:
                return None
            return float(self.lanes[s.pass_index]) + self.width / 2
        # a northward pass after a southward one: back into the field
        if s.pass_index == 0 or tick > s.pass_start_tick + self.start - WARMUP_TICKS:
            return None
        return float(self.lanes[s.pass_index - 1]) + self.width / 2

    def apply(self, reflect, pos, yaw, skip, half_w, half_h, rng, tick: int) -> int:
        """Run ``reflect`` (commsim.behaviors.boundary.reflect) with this tick's window.

        Nobody is reflected before ``start`` ticks into the sweep (tick 1300 when the line
        leaves at tick 1000; later when a hybrid brain waits for its formation, so that the
        robots still south of the field are not re-headed while they catch up); from then
        on the south edge spares the robots that :meth:`south_exempt_x` lets out.

        Parameters
        ----------
        reflect : callable
            :func:`commsim.behaviors.boundary.reflect` (or one with its signature).
        pos : numpy.ndarray
            (n, 2) robot positions (m), changed in place by ``reflect``.
        yaw : numpy.ndarray
            (n,) robot headings (radians), changed in place by ``reflect``.
        skip : numpy.ndarray
            (n,) booleans: robots the rule ignores (failed ones).
        half_w, half_h : float
            Half the field's width and height (m).
        rng : numpy.random.Generator
            The stream of the reflection draws.
        tick : int
            The current tick.

        Returns
        -------
        int
            How many robots were turned (0 before the start of the reflection or with nobody
            outside).
        """
        if tick < self.start + self.sweep.start_tick - WARMUP_TICKS:
            return 0  # REFLECT_FROM ticks after the line leaves (a waiting brain: later)
        if len(pos) <= SMALL_N and not any(
                x > half_w or x < -half_w or y > half_h or y < -half_h for x, y in pos.tolist()):
            return 0  # nobody is outside: skip the array calls (no draws either way)
        x_max = self.south_exempt_x(tick)
        allowed = None if x_max is None else pos[:, 0] <= x_max
        return reflect(pos, yaw, skip, half_w, half_h, rng, south_allowed=allowed)
