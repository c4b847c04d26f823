"""Numbers shared by every part of both formations (reference 1, 5.3.7), and the rule
by which an option that scaling needs defaults by the field."""

from commsim.config.scenario import STUDY_FIELD

__all__ = ["LOST_TICKS", "SMALL_N", "WARMUP_TICKS", "on_larger_fields"]

WARMUP_TICKS = 1000
"""Unrecorded initialisation ticks of both formations (reference 1, 5.3.2)."""
LOST_TICKS = 3
"""A parent dismisses a child unseen, and a child leaves a parent unheard, this long (5.3.7)."""
SMALL_N = 64
"""Below this many robots plain loops are cheaper than array calls (a speed choice)."""


def on_larger_fields(option: bool | None, field_width: float) -> bool:
    """A bool option that, unset, is off on the study's field and on beyond it.

    Parameters
    ----------
    option : bool or None
        The option as the scenario sets it; None: by the field.
    field_width : float
        The field's width (m).

    Returns
    -------
    bool
        The option when it is set, else whether the field is larger than the study's.

    Examples
    --------
    >>> on_larger_fields(None, 4.0), on_larger_fields(None, 32.0)
    (False, True)
    >>> on_larger_fields(True, 4.0)
    True
    """
    return field_width > STUDY_FIELD if option is None else option
