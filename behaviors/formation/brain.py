"""The brain's reactive boustrophedon (reference 5.3.5, 5.4).

:class:`BrainSweep` travels along body x at 0.07 m/s; on a border detection (a yellow LED
of :func:`led_lines` in an image window, :func:`border_seen`) it hovers 200 ticks, shifts
one formation width, hovers 100, reverses and keeps detection off for 1000 ticks.
:func:`sweep_for` gives the sweep, lanes and width of an N-robot line.
"""

from __future__ import annotations

import numpy as np

from commsim.physics.camera import IMAGE_HALF_U, IMAGE_HALF_V, Camera, to_body
from commsim.physics.field import Field
from commsim.physics.kinematics import TICKS_PER_SECOND

from .constants import WARMUP_TICKS
from .slots import formation_width, lane_centres

__all__ = [
    "BRAIN_START_Y_OFFSET", "DONE", "FRONT_WINDOW_CENTRALIZED", "FRONT_WINDOW_HYBRID",
    "HOVER1", "HOVER2", "HOVER_AFTER", "HOVER_BEFORE", "LED_SPACING", "LED_Z",
    "NORTH_LINE_OFFSET", "REARM_TICKS", "REAR_ENABLE_AFTER", "REAR_WINDOW_CENTRALIZED",
    "REAR_WINDOW_HYBRID", "SHIFT", "SOUTH_LINE_OFFSET", "SWEEP_SPEED", "TRAVEL",
    "BrainSweep", "assembly_wait", "border_seen", "brain_start", "led_lines", "led_u",
    "shift_ticks", "sweep_for",
]

SWEEP_SPEED = 0.07
"""Brain speed along and across the lanes (m/s) (reference 5.3.5)."""
HOVER_BEFORE = 200
"""Hover after a border detection, letting robots catch up (reference 5.3.5)."""
HOVER_AFTER = 100
"""Hover after the lateral shift (reference 5.3.5)."""
REARM_TICKS = 1000
"""Border detection is disabled this long after a reversal (reference 5.3.5)."""
REAR_ENABLE_AFTER = 500
"""Rear detection only when stepCounter > warm-up + 500 = 1500 (reference 5.3.5)."""
LED_Z = 0.05
"""Height of the yellow LED lines (reference 2.2)."""
NORTH_LINE_OFFSET = 0.2
"""North LED line at y = half_h + 0.2 = 2.2 (reference 2.2)."""
SOUTH_LINE_OFFSET = 0.4
"""South LED line at y = -(half_h + 0.4) = -2.4 (reference 2.2)."""
LED_SPACING = 0.25
"""Spacing of the LEDs along each line (reference 2.2)."""
FRONT_WINDOW_CENTRALIZED = (325.0, 337.4)
"""Image u of a yellow LED that counts as the front border, centralized (reference 5.4)."""
REAR_WINDOW_CENTRALIZED = (300.5, 307.0)
"""Image u of a yellow LED that counts as the rear border, centralized (reference 5.4)."""
FRONT_WINDOW_HYBRID = (395.0, 400.0)
"""Image u of a yellow LED that counts as the front border, hybrid (reference 5.3.5)."""
REAR_WINDOW_HYBRID = (230.0, 258.0)
"""Image u of a yellow LED that counts as the rear border, hybrid (reference 5.3.5)."""
BRAIN_START_Y_OFFSET = 0.08
"""Brain starts at y = -(half_h + 0.08) = -2.08 (reference 5.3.1, 5.4)."""

def shift_ticks(distance: float, speed: float = SWEEP_SPEED) -> int:
    """Ticks of a lateral shift of ``distance`` metres at ``speed`` (714 for 2 m).

    Parameters
    ----------
    distance : float
        Shift length (m).
    speed : float, default SWEEP_SPEED
        Brain speed (m/s), 0.07.

    Returns
    -------
    int
        ``distance / speed`` seconds in ticks (25 per second), rounded to the nearest.

    Examples
    --------
    >>> shift_ticks(2.0), shift_ticks(1.0)
    (714, 357)
    """
    return round(distance / speed * TICKS_PER_SECOND)


def led_lines(fld: Field) -> np.ndarray:
    """Positions of the yellow LEDs north and south of the field (reference 2.2).

    One LED every :data:`LED_SPACING` (0.25 m) from the west to the east edge, on a line
    :data:`NORTH_LINE_OFFSET` north of the field and one :data:`SOUTH_LINE_OFFSET` south.

    Parameters
    ----------
    fld : Field
        The field.

    Returns
    -------
    numpy.ndarray
        (k, 2) world (x, y) in metres, the north line first.

    Examples
    --------
    >>> leds = led_lines(Field())
    >>> leds.shape, leds[0].tolist(), leds[-1].tolist()
    ((34, 2), [-2.0, 2.2], [2.0, -2.4])
    """
    xs = np.arange(-fld.half_w, fld.half_w + 1e-9, LED_SPACING)
    north = np.column_stack([xs, np.full_like(xs, fld.half_h + NORTH_LINE_OFFSET)])
    south = np.column_stack([xs, np.full_like(xs, -fld.half_h - SOUTH_LINE_OFFSET)])
    return np.vstack([north, south])


def led_u(camera: Camera, ux: float, uy: float, uz: float, uyaw: float,
          leds: np.ndarray) -> np.ndarray:
    """Image u of each LED in the frustum (NaN outside); LEDs are never occluded here.

    Parameters
    ----------
    camera : Camera
        The UAV's downward camera (focal length in px, mount offset, near/far in m).
    ux, uy, uz : float
        UAV position and body altitude (m).
    uyaw : float
        UAV heading (radians); image u grows along body +x.
    leds : numpy.ndarray
        (k, 2) LED positions (m), as from :func:`led_lines`.

    Returns
    -------
    numpy.ndarray
        (k,) image u (pixels) per LED, NaN where the LED is outside the image or the LED
        plane is outside the camera's near/far range.
    """
    depth = uz - camera.mount - LED_Z
    bx, by = to_body(ux, uy, uyaw, leds[:, 0], leds[:, 1])
    scale = camera.focal / depth
    u = IMAGE_HALF_U + bx * scale
    inside = (np.abs(bx) * scale <= IMAGE_HALF_U) & (np.abs(by) * scale <= IMAGE_HALF_V)
    inside &= (camera.near <= depth) & (depth <= camera.far)
    return np.where(inside, u, np.nan)


def border_seen(u: np.ndarray, window: tuple[float, float]) -> bool:
    """Whether any LED's image u lies in ``window`` (NaNs never do).

    Parameters
    ----------
    u : numpy.ndarray
        Image u (px) of each LED, as from :func:`led_u`.
    window : tuple of float
        Closed interval (u_min, u_max) in pixels.

    Returns
    -------
    bool

    Examples
    --------
    >>> border_seen(np.array([np.nan, 396.0]), FRONT_WINDOW_HYBRID)
    True
    >>> border_seen(np.array([np.nan, 380.0]), FRONT_WINDOW_HYBRID)
    False
    """
    return bool(((u >= window[0]) & (u <= window[1])).any())


TRAVEL, HOVER1, SHIFT, HOVER2, DONE = "travel", "hover1", "shift", "hover2", "done"


class BrainSweep:
    """The brain's reactive boustrophedon (reference 5.3.5) over ``len(shifts) + 1`` passes.

    Travel along body +x at 0.07 m/s (reversed on even passes); on a border detection
    hover 200 ticks, shift along body +y for ``shifts[i]`` ticks, hover 100, reverse and
    keep detection off for 1000 ticks. After the detection that ends the last pass the
    brain hovers; :attr:`done` becomes True on the tick of its 200th hover command.

    Parameters
    ----------
    shifts : list of int
        Shift ticks of each manoeuvre (one fewer than the passes).
    front, rear : tuple of float
        Image-u windows of the front and rear border detections.
    start_tick : int
        First tick with a travel command (stepCounter >= 1000).

    Examples
    --------
    >>> b = BrainSweep([714], FRONT_WINDOW_CENTRALIZED, REAR_WINDOW_CENTRALIZED)
    >>> b.command(1000, False, False), b.command(1001, True, False), b.phase
    ((0.07, 0.0), (0.0, 0.0), 'hover1')
    """

    def __init__(self, shifts: list[int], front: tuple[float, float],
                 rear: tuple[float, float], start_tick: int = WARMUP_TICKS,
                 speed: float = SWEEP_SPEED, hover_before: int = HOVER_BEFORE,
                 hover_after: int = HOVER_AFTER, rearm: int = REARM_TICKS,
                 rear_after: int = WARMUP_TICKS + REAR_ENABLE_AFTER):
        self.shifts = list(shifts)
        self.passes = len(self.shifts) + 1
        self.front, self.rear = front, rear
        self.start_tick = start_tick
        self.speed = speed
        self.hover_before, self.hover_after = hover_before, hover_after
        self.rearm_ticks = rearm
        self.rear_after = rear_after
        self.phase = TRAVEL
        self.direction = 1
        self.pass_index = 0
        self.pass_start_tick = start_tick
        self.counter = 0
        self.rearm = 0
        self.just_reversed = False
        self.detections: list[int] = []
        self._leds = None

    def postpone(self, tick: int) -> None:
        """Hold the start until ``tick + 1`` (a brain waiting for its formation): the first
        pass and the rear-detection delay start that much later.

        Parameters
        ----------
        tick : int
            The current tick; nothing changes if the sweep starts after it anyway.

        Examples
        --------
        >>> b = BrainSweep([714], FRONT_WINDOW_HYBRID, REAR_WINDOW_HYBRID)
        >>> b.postpone(1000); b.command(1000, False, False), b.command(1001, False, False)
        ((0.0, 0.0), (0.07, 0.0))
        """
        shift = tick + 1 - self.start_tick
        if shift > 0:
            self.start_tick += shift
            self.pass_start_tick += shift
            self.rear_after += shift

    @property
    def done(self) -> bool:
        """The last pass has ended and the final hover is complete."""
        return self.phase == DONE

    @property
    def shifting(self) -> bool:
        """Moving sideways between lanes."""
        return self.phase == SHIFT

    @property
    def last_pass(self) -> bool:
        """In the last pass (or its final hover)."""
        return self.pass_index == self.passes - 1

    def sense(self, camera: Camera, ux: float, uy: float, uz: float, uyaw: float,
              leds: np.ndarray, tick: int) -> tuple[float, float]:
        """Border test with the camera, then :meth:`command`.

        The camera is read only when a detection could start a manoeuvre (travelling,
        re-arm delay over), which gives the same commands at a fraction of the cost.

        Parameters
        ----------
        camera : Camera
            The brain UAV's camera.
        ux, uy, uz : float
            Brain position and body altitude (m).
        uyaw : float
            Brain heading (radians).
        leds : numpy.ndarray
            (k, 2) LED positions (m), as from :func:`led_lines`; the same array every tick.
        tick : int
            The current tick.

        Returns
        -------
        tuple of float
            Body-frame velocity (vx, vy) in m/s, as :meth:`command`.
        """
        if self.phase != TRAVEL or self.rearm > 0 or tick < self.start_tick:
            return self.command(tick, False, False)
        if not self._leds_within_reach(camera, ux, uy, uz, leds):
            return self.command(tick, False, False)
        u = led_u(camera, ux, uy, uz, uyaw, leds)
        return self.command(tick, border_seen(u, self.front), border_seen(u, self.rear))

    def _leds_within_reach(self, camera: Camera, ux: float, uy: float, uz: float,
                           leds: np.ndarray) -> bool:
        """Whether some LED is near enough to fall in a window (an exact cull).

        An LED in a window is at most ``reach`` = max |u - 320| x depth / f ahead or
        behind, and its body-x offset never exceeds its distance.
        """
        if self._leds is None or self._leds[0] is not leds:
            rows: dict[float, list[tuple[float, float]]] = {}
            for x, y in leds.tolist():
                rows.setdefault(y, []).append((x, y))
            self._leds = (leds, list(rows.items()))
        depth = uz - camera.mount - LED_Z
        reach = max(abs(u - IMAGE_HALF_U) for u in (*self.front, *self.rear))
        reach = reach * depth / camera.focal * (1 + 1e-9) + 1e-12
        r2 = reach * reach
        # LEDs grouped by y (the two lines): a row further than reach in y has none in reach
        return any(any((x - ux) ** 2 + (y - uy) ** 2 <= r2 for x, y in row)
                   for line_y, row in self._leds[1] if (line_y - uy) ** 2 <= r2)

    def command(self, tick: int, front: bool, rear: bool) -> tuple[float, float]:
        """Body-frame velocity (vx, vy) m/s for this tick, given the border readings.

        Advances the phase machine (travel, hover, shift, hover, reverse) by one tick.

        Parameters
        ----------
        tick : int
            The current tick; before ``start_tick`` the brain holds still.
        front, rear : bool
            Whether an LED is in the front or rear window this tick (rear counts only after
            ``rear_after``).

        Returns
        -------
        tuple of float
            (vx, vy) in m/s; (0.0, 0.0) while hovering, before the start and once done.
        """
        self.just_reversed = False
        if tick < self.start_tick or self.phase == DONE:
            return 0.0, 0.0
        if self.phase == TRAVEL:
            if self.rearm > 0:
                self.rearm -= 1
                return self.direction * self.speed, 0.0
            if not (front or (rear and tick > self.rear_after)):
                return self.direction * self.speed, 0.0
            self.phase, self.counter = HOVER1, 0
            self.detections.append(tick)
        self.counter += 1
        if self.phase == HOVER1:
            if self.counter >= self.hover_before:
                if self.last_pass:
                    self.phase = DONE
                else:
                    self.phase, self.counter = SHIFT, 0
            return 0.0, 0.0
        if self.phase == SHIFT:
            if self.counter >= self.shifts[self.pass_index]:
                self.phase, self.counter = HOVER2, 0
            return 0.0, self.speed
        # HOVER2
        if self.counter >= self.hover_after:
            self.phase = TRAVEL
            self.direction = -self.direction
            self.pass_index += 1
            self.pass_start_tick = tick + 1
            self.rearm = self.rearm_ticks
            self.just_reversed = True
        return 0.0, 0.0


def sweep_for(n: int, fld: Field, front: tuple[float, float],
              rear: tuple[float, float]) -> tuple[BrainSweep, np.ndarray, float]:
    """The brain sweep of an ``n``-robot line: (sweep, lane centres, formation width).

    Parameters
    ----------
    n : int
        Robots in the line abreast.
    fld : Field
        The field.
    front, rear : tuple of float
        Image-u windows (px) of the front and rear border detections.

    Returns
    -------
    sweep : BrainSweep
        One shift between each pair of neighbouring lanes.
    lanes : numpy.ndarray
        Lane centres (m), :func:`lane_centres`.
    width : float
        Formation width (m), :func:`formation_width`.

    Examples
    --------
    >>> sweep, lanes, width = sweep_for(8, Field(), FRONT_WINDOW_HYBRID, REAR_WINDOW_HYBRID)
    >>> sweep.shifts, lanes.tolist(), width
    ([714], [1.0, -1.0], 2.0)
    """
    lanes = lane_centres(n, fld)
    shifts = [shift_ticks(a - b) for a, b in zip(lanes[:-1], lanes[1:], strict=True)]
    return BrainSweep(shifts, front, rear), lanes, formation_width(n, fld.width)


def assembly_wait(width: float, speed: float = SWEEP_SPEED) -> int:
    """Ticks a brain may wait at the start for its formation: as long as a robot takes to
    cross the whole formation at the line's speed, which is also a following robot's
    average speed (reference 5.3.4; a bound, derived: a formation that is assembled
    leaves at once).

    Parameters
    ----------
    width : float
        The formation's width (m).
    speed : float, default SWEEP_SPEED
        0.07 m/s.

    Returns
    -------
    int
        Ticks (25 per second).

    Examples
    --------
    >>> assembly_wait(8.0), assembly_wait(32.0)
    (2857, 11429)
    """
    return shift_ticks(width, speed)


def brain_start(fld: Field, lanes: np.ndarray) -> tuple[float, float]:
    """Brain start (x, y): the first lane, 0.08 m south of the field ((1.0, -2.08)).

    Parameters
    ----------
    fld : Field
        The field.
    lanes : numpy.ndarray
        Lane centres (m); the first is the start lane.

    Returns
    -------
    tuple of float
        World (x, y) in metres.

    Examples
    --------
    >>> brain_start(Field(), np.array([1.0, -1.0]))
    (1.0, -2.08)
    """
    return float(lanes[0]), -fld.half_h - BRAIN_START_Y_OFFSET
