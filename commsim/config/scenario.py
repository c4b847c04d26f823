"""The scenario: everything that defines one trial, validated on construction.

A scenario is plain data. It loads from TOML (``Scenario.from_toml``), from a mapping
(``Scenario.from_dict``, which the CLI and the sweep runner use) and round-trips through
``to_dict``. Every check raises :class:`~commsim.config.errors.ConfigError` naming the field,
using dotted paths for nested tables (``network.loss``, ``faults.uav[0].tick``).
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from commsim.config.errors import ConfigError
from commsim.config.limits import check_size

__all__ = ["DEFAULT_WHEEL_FRICTION", "INT_MAX", "LATENCY_KINDS", "LOSS_KINDS", "QUEUE_ORDERS",
           "STUDY_FIELD", "STUDY_ROBOTS", "UAV_ROLES", "Blackout", "Faults", "NetworkChange",
           "NetworkConfig", "Scenario", "UavFailure", "load_toml", "read_text", "set_dotted"]

LATENCY_KINDS = ("fixed", "uniform", "exponential")
LOSS_KINDS = ("bernoulli", "gilbert_elliott")
QUEUE_ORDERS = ("fifo", "uavs_first")
UAV_ROLES = ("brain", "inner", "hub", "beacon")
STUDY_ROBOTS = 8
STUDY_FIELD = 4.0
"""The study's setup: 8 ground robots on a 4 x 4 m field; the original's code is written
for exactly this size (docs/model.md, "Derived rules for other sizes")."""
DEFAULT_WHEEL_FRICTION = 1.0
"""Wheel-floor Coulomb friction: the original's dynamics3d default friction, 1.0 for
every body, combined by product (1 x 1); see docs/model.md, "Wheel traction"."""


def _require(cond: bool, path: str, msg: str) -> None:
    if not cond:
        raise ConfigError(path, msg)


INT_MAX = 2**63 - 1
"""Largest integer a scenario holds: results are stored as 64-bit integers."""


def _int(value: Any, path: str, minimum: int | None = 0, allow_none: bool = False,
         maximum: int = INT_MAX) -> int | None:
    if value is None and allow_none:
        return None
    _require(isinstance(value, int) and not isinstance(value, bool), path,
             f"must be an integer (got {_show(value)})")
    if minimum is not None:
        _require(value >= minimum, path, f"must be >= {minimum} (got {value})")
    _require(value <= maximum, path, f"must be <= {maximum} (got {value})")
    return value


def _show(value: Any, width: int = 60) -> str:
    """``repr(value)``, shortened to one readable piece of a one-line error."""
    text = repr(value)
    return text if len(text) <= width else text[:width - 3] + "..."


def _number(value: Any, path: str, what: str = "a number") -> float:
    _require(isinstance(value, int | float) and not isinstance(value, bool), path,
             f"must be {what} (got {_show(value)})")
    try:
        return float(value)
    except OverflowError:
        raise ConfigError(path, f"must be finite (got an integer of {len(str(value))} "
                                "digits)") from None


def _float(value: Any, path: str, lo: float | None = None, hi: float | None = None,
           finite: bool = True) -> float:
    value = _number(value, path)
    if finite:
        _require(math.isfinite(value), path, f"must be finite (got {value})")
    if lo is not None:
        _require(value >= lo, path, f"must be >= {lo} (got {value})")
    if hi is not None:
        _require(value <= hi, path, f"must be <= {hi} (got {value})")
    return value


def _prob(value: Any, path: str) -> float:
    value = _number(value, path, "a probability in [0, 1]")
    _require(0.0 <= value <= 1.0, path, f"must be a probability in [0, 1] (got {value})")
    return value


def _node_id(value: Any, path: str) -> None:
    _require(isinstance(value, str), path,
             f"must be a node id such as r0 or u1 (got {_show(value)})")


@dataclass
class NetworkConfig:
    """Parameters of the modelled network (``docs/network.md``).

    The defaults reproduce the original: 1-tick latency, no loss, unlimited bandwidth.
    Times are in ticks (1/25 s), probabilities in [0, 1], capacities per node or link
    per tick.

    Examples
    --------
    >>> bursty = NetworkConfig(loss_kind="gilbert_elliott", ge_p_good_bad=0.01,
    ...                        ge_p_bad_good=0.2, capacity_msgs=4)
    >>> Scenario(network=bursty).network.capacity_msgs
    4
    """

    latency: int = 1
    """Fixed latency, or the floor of a random latency, in ticks (>= 1)."""
    latency_kind: str = "fixed"
    """``fixed``, ``uniform`` (on [latency, latency_max]) or ``exponential``."""
    latency_max: int = 1
    """Upper bound of the uniform latency (ticks)."""
    latency_mean: float = 0.0
    """Mean of the exponential extra delay above the floor (ticks)."""
    loss: float = 0.0
    """Bernoulli drop probability per message."""
    loss_kind: str = "bernoulli"
    """``bernoulli`` or ``gilbert_elliott`` (bursty, per directed link)."""
    ge_p_good_bad: float = 0.0
    """Gilbert-Elliott: probability per message of going from the good to the bad state."""
    ge_p_bad_good: float = 1.0
    """Gilbert-Elliott: probability per message of going from the bad to the good state."""
    ge_loss_good: float = 0.0
    """Gilbert-Elliott: drop probability in the good state."""
    ge_loss_bad: float = 1.0
    """Gilbert-Elliott: drop probability in the bad state."""
    capacity_msgs: int | None = None
    """Per-node send capacity in messages per tick (None: unlimited)."""
    capacity_bytes: int | None = None
    """Per-node send capacity in bytes per tick (None: unlimited)."""
    link_capacity_msgs: int | None = None
    """Per directed link capacity in messages per tick (None: unlimited)."""
    queue_limit: int = 1000
    """Length of each node's bounded send queue (order: ``queue_order``); overflow is dropped."""
    queue_order: str = "fifo"
    """``fifo``: a send queue transmits in sending order. ``uavs_first``: the messages
    addressed to UAVs go ahead of those to ground robots (each class in its own sending
    order), so the drop-tail drops robots' messages first."""
    range_check: bool = True
    """Require the receiver within the sender's radio range at the send tick."""

    def validate(self, path: str = "network") -> None:
        """Raise ConfigError for the first invalid parameter.

        Parameters
        ----------
        path : str, default ``"network"``
            Dotted prefix of the fields in error messages, e.g.
            ``"faults.network_changes[0].set"`` for a network after a change.

        Raises
        ------
        ConfigError
            Naming ``<path>.<parameter>``: a latency below 1 tick, an unknown
            ``latency_kind``, ``loss_kind`` or ``queue_order``, a uniform ``latency_max`` below
            ``latency``, a negative ``latency_mean``, a probability outside [0, 1], a
            capacity below 1, a negative ``queue_limit`` or a ``range_check`` that is
            not a bool.

        Examples
        --------
        >>> NetworkConfig(loss=1.5).validate()
        Traceback (most recent call last):
        ...
        commsim.config.errors.ConfigError: network.loss: ...
        """
        _int(self.latency, f"{path}.latency", 1)
        _require(self.latency_kind in LATENCY_KINDS, f"{path}.latency_kind",
                 f"must be one of {', '.join(LATENCY_KINDS)} (got {self.latency_kind!r})")
        _int(self.latency_max, f"{path}.latency_max", 1)
        if self.latency_kind == "uniform":
            _require(self.latency_max >= self.latency, f"{path}.latency_max",
                     f"must be >= latency ({self.latency}) (got {self.latency_max})")
        _float(self.latency_mean, f"{path}.latency_mean", 0.0)
        _prob(self.loss, f"{path}.loss")
        _require(self.loss_kind in LOSS_KINDS, f"{path}.loss_kind",
                 f"must be one of {', '.join(LOSS_KINDS)} (got {self.loss_kind!r})")
        for name in ("ge_p_good_bad", "ge_p_bad_good", "ge_loss_good", "ge_loss_bad"):
            _prob(getattr(self, name), f"{path}.{name}")
        _int(self.capacity_msgs, f"{path}.capacity_msgs", 1, allow_none=True)
        _int(self.capacity_bytes, f"{path}.capacity_bytes", 1, allow_none=True)
        _int(self.link_capacity_msgs, f"{path}.link_capacity_msgs", 1, allow_none=True)
        _int(self.queue_limit, f"{path}.queue_limit", 0)
        _require(self.queue_order in QUEUE_ORDERS, f"{path}.queue_order",
                 f"must be one of {', '.join(QUEUE_ORDERS)} (got {self.queue_order!r})")
        _require(isinstance(self.range_check, bool), f"{path}.range_check", "must be true or false")


@dataclass
class UavFailure:
    """A UAV that fails at a recorded step, chosen by id or by role."""

    step: int
    """Recorded step after which the UAV fails (>= 0; ``docs/network.md``, "Faults")."""
    id: str | None = None
    """The UAV's node id, e.g. ``"u1"`` (give ``id`` or ``role``, not both)."""
    role: str | None = None
    """A role the approach resolves at ``step``: one of :data:`UAV_ROLES`."""

    def validate(self, path: str) -> None:
        """Raise ConfigError for the first invalid parameter.

        Parameters
        ----------
        path : str
            The declaration's field, e.g. ``"faults.uav[0]"``.

        Raises
        ------
        ConfigError
            Naming ``<path>.step`` (negative), ``<path>`` (neither or both of ``id``
            and ``role``), ``<path>.id`` (not a string) or ``<path>.role`` (not one of
            :data:`UAV_ROLES`). Whether the id exists is checked when the trial is
            built.
        """
        _int(self.step, f"{path}.step", 0)
        _require((self.id is None) != (self.role is None), path, "give exactly one of id or role")
        if self.id is not None:
            _node_id(self.id, f"{path}.id")
        if self.role is not None:
            _require(isinstance(self.role, str) and self.role in UAV_ROLES, f"{path}.role",
                     f"must be one of {', '.join(UAV_ROLES)} (got {_show(self.role)})")


@dataclass
class Blackout:
    """A node (``node``) or a link (``link = [a, b]``) that is silent over [start, end)."""

    start: int
    """Recorded step after which the blackout begins (>= 0)."""
    end: int
    """Recorded step after which it ends (> ``start``)."""
    node: str | None = None
    """Node id that can neither send nor receive (give ``node`` or ``link``)."""
    link: list[str] | None = None
    """Pair of node ids whose link is dark in both directions."""

    def validate(self, path: str) -> None:
        """Raise ConfigError for the first invalid parameter.

        Parameters
        ----------
        path : str
            The declaration's field, e.g. ``"faults.blackouts[2]"``.

        Raises
        ------
        ConfigError
            Naming ``<path>.start``/``<path>.end`` (negative, or ``end <= start``),
            ``<path>`` (neither or both of ``node`` and ``link``), ``<path>.node``,
            ``<path>.link`` (not a pair) or ``<path>.link[k]`` (not a string).
        """
        _int(self.start, f"{path}.start", 0)
        _int(self.end, f"{path}.end", 0)
        _require(self.end > self.start, f"{path}.end", f"must be > start (got {self.end})")
        _require((self.node is None) != (self.link is None), path,
                 "give exactly one of node or link")
        if self.node is not None:
            _node_id(self.node, f"{path}.node")
        if self.link is not None:
            _require(isinstance(self.link, list | tuple) and len(self.link) == 2,
                     f"{path}.link", f"must be a pair of node ids (got {_show(self.link)})")
            for k, node in enumerate(self.link):
                _node_id(node, f"{path}.link[{k}]")


@dataclass
class NetworkChange:
    """Network parameters that take new values from a recorded step on."""

    step: int
    """Recorded step after which the new values hold (>= 0)."""
    set: dict[str, Any] = field(default_factory=dict)
    """:class:`NetworkConfig` field names and their new values."""

    def validate(self, path: str) -> None:
        """Raise ConfigError for the first invalid parameter.

        The values themselves are checked by :meth:`Scenario.validate`, on the network
        that results from stacking the changes in step order.

        Parameters
        ----------
        path : str
            The declaration's field, e.g. ``"faults.network_changes[1]"``.

        Raises
        ------
        ConfigError
            Naming ``<path>.step`` (negative), ``<path>.set`` (not a table) or
            ``<path>.set.<key>`` (not a network parameter, with the nearest name).
        """
        _int(self.step, f"{path}.step", 0)
        _require(isinstance(self.set, dict), f"{path}.set",
                 f"must be a table of network parameters (got {_show(self.set)})")
        names = [f.name for f in dataclasses.fields(NetworkConfig)]
        for key in self.set:
            _require(key in names, f"{path}.set.{key}",
                     f"unknown network parameter{_near(key, names)}")


@dataclass
class Faults:
    """Faults declared in the scenario (``docs/model.md`` and ``docs/network.md``, "Faults").

    Examples
    --------
    >>> f = Faults(ground=2, blackouts=[Blackout(start=100, end=200, node="u0")])
    >>> f.failing_ground_robots, Faults(ground_ids=[0, 3, 5]).failing_ground_robots
    (2, 3)
    """

    ground: int = 0
    """Number of ground robots that fail, drawn by the seed."""
    ground_ids: list[int] = field(default_factory=list)
    """Explicit ground-robot indices that fail (instead of a random draw)."""
    ground_step: int = 500
    """Recorded step at which the ground robots fail (reference 8: 500)."""
    uav: list[UavFailure] = field(default_factory=list)
    """UAV failures (``[[faults.uav]]``)."""
    blackouts: list[Blackout] = field(default_factory=list)
    """Node and link blackouts (``[[faults.blackouts]]``)."""
    network_changes: list[NetworkChange] = field(default_factory=list)
    """Network parameter changes (``[[faults.network_changes]]``)."""

    def validate(self, robots: int, path: str = "faults") -> None:
        """Raise ConfigError for the first invalid parameter.

        Parameters
        ----------
        robots : int
            The scenario's number of ground robots (bounds ``ground`` and
            ``ground_ids``).
        path : str, default ``"faults"``
            Dotted prefix of the fields in error messages.

        Raises
        ------
        ConfigError
            Naming ``faults.ground`` (more than ``robots``), ``faults.ground_ids[k]``
            (negative or not below ``robots``), ``faults.ground_ids`` (repeated ids),
            ``faults.ground_step``, or a field of one of the UAV failures, blackouts
            or network changes.
        """
        _int(self.ground, f"{path}.ground", 0)
        _require(self.ground <= robots, f"{path}.ground",
                 f"cannot fail {self.ground} of {robots} robots")
        _require(isinstance(self.ground_ids, list), f"{path}.ground_ids",
                 f"must be a list of robot indices (got {_show(self.ground_ids)})")
        for k, rid in enumerate(self.ground_ids):
            _int(rid, f"{path}.ground_ids[{k}]", 0)
            _require(rid < robots, f"{path}.ground_ids[{k}]",
                     f"must be < robots ({robots}) (got {rid})")
        _require(len(set(self.ground_ids)) == len(self.ground_ids), f"{path}.ground_ids",
                 "must not repeat an id")
        _int(self.ground_step, f"{path}.ground_step", 0)
        for name in ("uav", "blackouts", "network_changes"):
            _require(isinstance(getattr(self, name), list), f"{path}.{name}",
                     "must be a list of tables")
        for k, u in enumerate(self.uav):
            u.validate(f"{path}.uav[{k}]")
        for k, b in enumerate(self.blackouts):
            b.validate(f"{path}.blackouts[{k}]")
        for k, c in enumerate(self.network_changes):
            c.validate(f"{path}.network_changes[{k}]")

    @property
    def failing_ground_robots(self) -> int:
        """How many ground robots fail."""
        return len(self.ground_ids) if self.ground_ids else self.ground


@dataclass
class Scenario:
    """One trial: approach, sizes, layout, seed, faults, network and options.

    Examples
    --------
    >>> s = Scenario(approach="random_walk", robots=8, obstacles=100, seed=1)
    >>> s.field_width, s.max_ticks
    (4.0, 30000)
    >>> Scenario.from_dict({"robots": -1})
    Traceback (most recent call last):
    ...
    commsim.config.errors.ConfigError: robots: must be >= 1 (got -1)
    """

    approach: str = "random_walk"
    """Registered approach name (``commsim.engine.registry.names()``)."""
    robots: int = 8
    """Number of ground robots (>= 1); the study uses 8."""
    obstacles: int = 100
    """Number of obstacles the seed's generated layout places (>= 0)."""
    layout: str | None = None
    """Path of an obstacle layout CSV (reference 3.3). Overrides ``obstacles``."""
    seed: int = 0
    """Seed of every random stream of the trial (>= 0; :mod:`commsim.config.rng`)."""
    max_ticks: int = 30000
    """Guard: stop after this many ticks whatever the termination rule says."""
    field_width: float = 4.0
    """Field width in metres (>= 1, a multiple of the 0.25 m cell)."""
    field_height: float = 4.0
    """Field height in metres (>= 1, a multiple of the 0.25 m cell)."""
    cluster_max: int = 2
    """k2: largest obstacle cluster the layout generator builds."""
    wheel_friction: float = DEFAULT_WHEEL_FRICTION
    """Coulomb friction coefficient between the wheels and the floor (the original's
    dynamics3d default, 1.0). ``inf`` gives ideal wheels that never slip, so every
    command is reached within the tick."""
    faults: Faults = field(default_factory=Faults)
    """Ground, UAV and network faults (none by default)."""
    network: NetworkConfig = field(default_factory=NetworkConfig)
    """The modelled network (the original's by default)."""
    options: dict[str, Any] = field(default_factory=dict)
    """Approach options, including the named fixes for the original's bugs."""

    def __post_init__(self) -> None:
        # Accept plain tables for the nested parts (friendly from a notebook).
        if isinstance(self.faults, dict):
            self.faults = _build_faults(self.faults)
        if isinstance(self.network, dict):
            self.network = _build(NetworkConfig, self.network, "network")
        self.validate()

    def validate(self) -> None:
        """Raise ConfigError for the first invalid field (approach names are checked by the
        registry in :func:`commsim.engine.runner.run_trial` and the CLI).

        Runs on construction, so a :class:`Scenario` that exists is valid; call it again
        after changing a field in place.

        Raises
        ------
        ConfigError
            Naming the field: a count or seed that is not a non-negative integer (or
            below 1 for ``robots`` and ``max_ticks``), a missing ``layout`` file, a field
            size below 1 m or off the 0.25 m grid, ``wheel_friction <= 0``, a bad fault
            or network parameter (dotted path), or a scenario too large for the field
            or for memory (:func:`commsim.config.limits.check_size`).
        """
        _require(isinstance(self.approach, str) and self.approach != "", "approach",
                 "must be a non-empty string")
        _int(self.robots, "robots", 1)
        _int(self.obstacles, "obstacles", 0)
        if self.layout is not None:
            _require(isinstance(self.layout, str) and self.layout != "", "layout",
                     f"must be a file path (got {_show(self.layout)})")
            _require(_is_file(self.layout), "layout", f"no such file: {self.layout}")
        _int(self.seed, "seed", 0)
        _int(self.max_ticks, "max_ticks", 1)
        _float(self.field_width, "field_width", 1.0)
        _float(self.field_height, "field_height", 1.0)
        for name in ("field_width", "field_height"):
            v = getattr(self, name)
            _require(abs(v / 0.25 - round(v / 0.25)) < 1e-9, name,
                     f"must be a multiple of the 0.25 m cell (got {v})")
        _int(self.cluster_max, "cluster_max", 1)
        mu = _float(self.wheel_friction, "wheel_friction", finite=False)
        _require(mu > 0, "wheel_friction", f"must be > 0 or inf (got {mu})")
        _require(isinstance(self.options, dict), "options",
                 f"must be a table (got {_show(self.options)})")
        self.faults.validate(self.robots)
        self.network.validate()
        # network changes stack in step order: each must leave a valid network
        net = self.network
        changes = sorted(enumerate(self.faults.network_changes), key=lambda kc: kc[1].step)
        for k, change in changes:
            net = dataclasses.replace(net, **change.set)
            net.validate(f"faults.network_changes[{k}].set")
        check_size(self)

    def warnings(self) -> list[tuple[str, str]]:
        """Inputs that are valid but will have no effect, as ``(field, message)``.

        An event declared for recorded step s takes effect after step s, so a fault at
        or after the last step (``max_ticks``) never happens.

        Returns
        -------
        list of (str, str)
            The field (e.g. ``"faults.uav[0].step"``) and a sentence for each late
            fault; empty if every declared fault can happen.

        Examples
        --------
        >>> Scenario(max_ticks=30, faults={"ground": 2}).warnings()
        [('faults.ground_step', 'step 500 is not before the last step (max_ticks 30): the 2 \
ground-robot failures will not happen')]
        """
        last, f, out = self.max_ticks, self.faults, []

        def late(step, path, what):
            if step >= last:
                out.append((path, f"step {step} is not before the last step (max_ticks "
                                  f"{last}): {what} will not happen"))

        if f.failing_ground_robots:
            late(f.ground_step, "faults.ground_step",
                 f"the {f.failing_ground_robots} ground-robot failure"
                 + ("s" if f.failing_ground_robots > 1 else ""))
        for k, u in enumerate(f.uav):
            late(u.step, f"faults.uav[{k}].step", "this UAV failure")
        for k, b in enumerate(f.blackouts):
            late(b.start, f"faults.blackouts[{k}].start", "this blackout")
        for k, c in enumerate(f.network_changes):
            late(c.step, f"faults.network_changes[{k}].step", "this network change")
        return out

    def is_study_size(self) -> bool:
        """Whether this is the study's reference setup: 8 robots on the 4 x 4 m field.

        Examples
        --------
        >>> Scenario().is_study_size(), Scenario(robots=16).is_study_size()
        (True, False)
        """
        return (self.robots == STUDY_ROBOTS and self.field_width == STUDY_FIELD
                and self.field_height == STUDY_FIELD)

    # ----------------------------------------------------------------- (de)serialisation
    def to_dict(self) -> dict[str, Any]:
        """Plain-data form, the inverse of :meth:`from_dict`.

        Returns
        -------
        dict
            Every field, nested tables and lists of tables as dicts and lists (what a
            scenario TOML file holds).

        Examples
        --------
        >>> d = Scenario(robots=4).to_dict()
        >>> d["robots"], d["network"]["latency"], Scenario.from_dict(d) == Scenario(robots=4)
        (4, 1, True)
        """
        d = dataclasses.asdict(self)
        return d

    def replace(self, **changes: Any) -> Scenario:
        """A copy with fields changed (dotted keys reach nested tables).

        Parameters
        ----------
        **changes
            Field names and new values; a dotted name such as ``"network.loss"`` cannot
            be a keyword, so pass it as ``replace(**{"network.loss": 0.1})``.

        Returns
        -------
        Scenario
            A new, validated scenario; ``self`` is unchanged.

        Raises
        ------
        ConfigError
            Naming the field, if a key is unknown or a value invalid.

        Examples
        --------
        >>> s = Scenario().replace(robots=16, **{"network.loss": 0.1})
        >>> s.robots, s.network.loss
        (16, 0.1)
        """
        d = self.to_dict()
        for key, value in changes.items():
            set_dotted(d, key, value)
        return Scenario.from_dict(d)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Scenario:
        """Build and validate a scenario from a mapping; unknown keys are errors.

        Parameters
        ----------
        data : dict
            Keys as in :meth:`to_dict`; missing keys take their defaults, ``faults``
            and ``network`` are tables and ``faults.uav``, ``faults.blackouts`` and
            ``faults.network_changes`` lists of tables.

        Returns
        -------
        Scenario
            The validated scenario.

        Raises
        ------
        ConfigError
            Naming the field: ``scenario`` if ``data`` is not a table, an unknown key
            (with the nearest known name), a missing required key or an invalid value.

        Examples
        --------
        >>> s = Scenario.from_dict({"approach": "beacons", "network": {"loss": 0.1},
        ...                         "faults": {"uav": [{"step": 100, "role": "beacon"}]}})
        >>> s.network.loss, s.faults.uav[0].role
        (0.1, 'beacon')
        >>> Scenario.from_dict({"netwrok": {"loss": 0.1}})
        Traceback (most recent call last):
        ...
        commsim.config.errors.ConfigError: netwrok: unknown key; did you mean 'network'?
        """
        if not isinstance(data, dict):
            raise ConfigError("scenario", "must be a table")
        data = dict(data)
        faults = _build_faults(data.pop("faults", {}) or {})
        network = _build(NetworkConfig, data.pop("network", {}) or {}, "network")
        return _build(cls, data, "", extra={"faults": faults, "network": network})

    @classmethod
    def from_toml(cls, path: str | Path) -> Scenario:
        """Load a scenario file (keys as in :meth:`to_dict`).

        Parameters
        ----------
        path : str or Path
            A UTF-8 TOML file.

        Returns
        -------
        Scenario
            The validated scenario.

        Raises
        ------
        ConfigError
            Naming the file if it cannot be read or is not TOML (:func:`load_toml`),
            else as :meth:`from_dict`.

        Examples
        --------
        >>> import tempfile, pathlib
        >>> with tempfile.TemporaryDirectory() as folder:
        ...     path = pathlib.Path(folder) / "trial.toml"
        ...     _ = path.write_text('network = { latency = 3, loss = 0.1 }')
        ...     s = Scenario.from_toml(path)
        >>> s.robots, s.network.latency, s.network.loss
        (8, 3, 0.1)
        """
        return cls.from_dict(load_toml(path))


def _is_file(path: str) -> bool:
    try:
        return Path(path).is_file()
    except (OSError, ValueError):  # a name too long, a NUL byte
        return False


def _near(key: str, known) -> str:
    near = difflib.get_close_matches(key, list(known), n=1)
    return f"; did you mean {near[0]!r}?" if near else ""


def read_text(path: str | Path, what: str = "file") -> str:
    """The text of a UTF-8 file; ConfigError naming the file if it cannot be read.

    Parameters
    ----------
    path : str or Path
        The file to read.
    what : str, default ``"file"``
        What the file should be, for the message about a folder (``"TOML file"``).

    Returns
    -------
    str
        The decoded text.

    Raises
    ------
    ConfigError
        For a missing file, a folder, an unreadable file or one that is not UTF-8.
    """
    path = Path(path)
    if path.is_dir():
        raise ConfigError(str(path), f"is a folder, not a {what}")
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        raise ConfigError(str(path), "no such file") from None
    except OSError as exc:
        raise ConfigError(str(path), f"cannot read: {exc.strerror}") from None
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(str(path), f"not UTF-8 text (byte 0x{data[exc.start]:02x} at offset "
                                     f"{exc.start}); save it as UTF-8") from None


def load_toml(path: str | Path) -> dict[str, Any]:
    """Read a TOML file, turning syntax errors into a ConfigError naming the file.

    Parameters
    ----------
    path : str or Path
        A UTF-8 TOML file.

    Returns
    -------
    dict
        The parsed tables.

    Raises
    ------
    ConfigError
        Naming the file: unreadable or not UTF-8 (:func:`read_text`), or invalid TOML
        (with the parser's line and column).
    """
    text = read_text(path, "TOML file")
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(str(path), f"invalid TOML: {exc}") from None


def set_dotted(d: dict[str, Any], key: str, value: Any) -> None:
    """Set ``d["a"]["b"] = value`` for ``key = "a.b"``, creating tables as needed.

    Parameters
    ----------
    d : dict
        The nested tables to change in place.
    key : str
        Dotted path of the entry, e.g. ``"network.loss"``.
    value : object
        The new value.

    Raises
    ------
    ConfigError
        Naming the prefix of ``key`` that holds a value that is not a table.

    Examples
    --------
    >>> d = {"robots": 8}
    >>> set_dotted(d, "network.loss", 0.1)
    >>> d
    {'robots': 8, 'network': {'loss': 0.1}}
    """
    parts = key.split(".")
    for k, p in enumerate(parts[:-1]):
        d = d.setdefault(p, {})
        if not isinstance(d, dict):
            raise ConfigError(".".join(parts[:k + 1]), f"is {_show(d)}, not a table, so "
                                                       f"{key} cannot be set")
    d[parts[-1]] = value


def _build_faults(data: Any) -> Faults:
    return _build(Faults, data, "faults", nested={
        "uav": UavFailure, "blackouts": Blackout, "network_changes": NetworkChange})


def _build(cls, data: Any, path: str, nested: dict | None = None, extra: dict | None = None):
    prefix = f"{path}." if path else ""
    if not isinstance(data, dict):
        raise ConfigError(path or "scenario", f"must be a table (got {_show(data)})")
    fields = dataclasses.fields(cls)
    names = [f.name for f in fields]
    for key in data:
        if key not in names:
            shown = key if isinstance(key, str) and key.strip() and key.isprintable() \
                else repr(key)
            raise ConfigError(f"{prefix}{shown}", f"unknown key{_near(str(key), names)}")
    kwargs = dict(data)
    for key, sub in (nested or {}).items():
        items = kwargs.get(key, [])
        if not isinstance(items, list):
            raise ConfigError(f"{prefix}{key}", f"must be a list of tables (got {_show(items)})")
        kwargs[key] = [_build(sub, it, f"{prefix}{key}[{k}]") for k, it in enumerate(items)]
    kwargs.update(extra or {})
    for f in fields:
        if f.name not in kwargs and f.default is dataclasses.MISSING \
                and f.default_factory is dataclasses.MISSING:
            raise ConfigError(f"{prefix}{f.name}", "is required")
    return cls(**kwargs)
