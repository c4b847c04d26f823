"""The SoNS node records: what each UAV and each robot knows (reference 5.3.2, 5.3.7)."""

from __future__ import annotations

from dataclasses import dataclass, field

from ..gene import Branch

__all__ = ["LOST_TICKS", "Child", "RobotNode", "Sighting", "UavNode"]

LOST_TICKS = 3
"""Ticks unseen / unheard before a link is given up (5.3.7, LostCounter.lua)."""


@dataclass
class Child:
    """A parent's record of one child."""

    kind: str
    lost: int = 0
    key: tuple | None = None
    pose: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """Child pose in the parent's body frame (x, y, yaw), from sightings or reports."""
    need: list = field(default_factory=list)
    """UAV children: unfilled robot slots (own body frame), from the last report."""
    handoff: str | None = None
    """Robot children: the child UAV this robot has been assigned to ("assign")."""
    spare: int = 0
    """UAV children: robots it holds without a slot, from the last report."""
    point: tuple[float, float] | None = None
    """Robot children handed up to the parent: where to drive it (own body frame); handed
    straight to a child UAV's slot: that slot (the child's body frame)."""
    hold: tuple[float, float] | None = None
    """Robot children without a slot or a hand-off (spares): the body-frame place they
    keep, so that they move with the formation and stay in view."""
    own: int = 0
    """UAV children: how many of the reported needs are its own unfilled slots (the rest
    are its sub-tree's)."""
    complete: bool = False
    """UAV children: whether its sub-tree reported every slot and branch held."""
    waited: int = 0
    """Robot children handed up to the parent: ticks they have waited at the point."""
    told: tuple | None = None
    """UAV children: the (brain, heirs) last sent in "brain" (sent again on change)."""


@dataclass
class UavNode:
    """One UAV's SoNS state."""

    id: str
    rank: int
    gene: Branch
    parent: str | None = None
    brain: str = ""
    heirs: tuple[str, ...] = ()
    silence: int = 0
    children: dict[str, Child] = field(default_factory=dict)
    holder: dict[tuple, str] = field(default_factory=dict)
    pending: str | None = None
    reported: dict[str, int] = field(default_factory=dict)
    """Parents this root reported for duty to, and when."""
    reporters: dict[str, tuple] = field(default_factory=dict)
    """UAVs that reported for duty to this UAV lately: (tick, pose in this UAV's frame)."""
    candidates: list[str] = field(default_factory=list)
    """Brains an orphan may join, in election order (empty: only the init rule)."""
    waiting: int = 0
    grace_until: int = 0
    may_rejoin: bool = False
    lost_brain: str = ""
    """The brain an orphan lost (for the election record)."""
    slot_memo: tuple | None = None
    rev: int = 0
    """Bumped whenever ``holder`` changes (keys the slot memo)."""
    settled: dict | None = None
    """The slot table under which every child last had a slot (skip re-assigning)."""
    asked: int = -(1 << 30)
    """Tick this UAV last asked a child UAV for a spare robot."""
    invited: dict[str, int] = field(default_factory=dict)
    """Former siblings this (new) brain recruited, and when."""
    incoming: set[str] = field(default_factory=set)
    """Robots another UAV said it handed on to this one ("incoming"): recruited wherever
    this UAV sees them, past its recruiting reach, until they ack or deny."""
    kin: dict[str, int] = field(default_factory=dict)
    """Robot -> tick of its last deny naming this UAV's own brain."""
    recruited: dict[str, int] = field(default_factory=dict)
    """Robot -> tick of this UAV's last recruit to it while its send queue was backed up."""
    origin: tuple[float, float] = (0.0, 0.0)
    """Formation origin in the body frame: where the brain's slots are centred (a new brain
    flies there, the old brain's place)."""

    def __post_init__(self):
        if not self.brain:
            self.brain = self.id


@dataclass
class RobotNode:
    """One ground robot's SoNS state."""

    id: str
    parent: str | None = None
    brain: str | None = None
    silence: int = 0
    assign_to: str | None = None


Sighting = tuple[float, float, float]
"""A robot seen by a UAV: body-frame x, y (m) and the tag's yaw relative to the UAV."""
