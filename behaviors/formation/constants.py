"""Numbers shared by every part of both formations (reference 1, 5.3.7)."""

__all__ = ["LOST_TICKS", "SMALL_N", "WARMUP_TICKS"]

WARMUP_TICKS = 1000
"""Unrecorded initialisation ticks of both formations (reference 1, 5.3.2)."""
LOST_TICKS = 3
"""A parent dismisses a child unseen, and a child leaves a parent unheard, this long (5.3.7)."""
SMALL_N = 64
"""Below this many robots plain loops are cheaper than array calls (a speed choice)."""
