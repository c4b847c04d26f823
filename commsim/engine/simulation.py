"""The simpy engine: one fixed-step tick process plus timed events (faults, schedules).

A tick mirrors the original simulator's order (reference 1):

1. apply the commands decided in the previous tick;
2. integrate the kinematics without penetration;
3. sense (proximity rays; approaches add camera sensing in their control step);
4. deliver the messages due this tick;
5. run every controller's step;
6. run the loop-function rules, record the metrics, then check termination.

Time is measured in ticks. Faults and network changes declared for recorded step s are
simpy events at time ``warmup + s + 0.5``: they take effect after tick s completes, as a
pinned robot in the original keeps the pose it had after that tick's physics.
"""

from __future__ import annotations

import time

import simpy

from commsim.config.rng import make_rng
from commsim.config.scenario import Scenario
from commsim.engine import registry
from commsim.engine.approach import Installation
from commsim.engine.collector import trial_collector
from commsim.engine.faults import schedule_faults
from commsim.engine.recorder import Recorder
from commsim.engine.result import TrialResult
from commsim.network.network import Network
from commsim.physics.field import Field
from commsim.physics.jit import compile_seconds
from commsim.physics.obstacles import Layout, generate_layout, load_layout
from commsim.physics.world import World

__all__ = ["DEFAULT_RADIO_RANGE", "Simulation"]

DEFAULT_RADIO_RANGE = 1.5
"""Radio range of a node whose approach sets none (m): the original's robots and UAVs in
three of the five approaches."""


class Simulation:
    """One trial of a scenario: world, network, approach, recorder and the simpy clock.

    Parameters
    ----------
    scenario : Scenario
        The trial.
    approach : str or type, optional
        An approach name or an :class:`~commsim.engine.approach.Approach` subclass (which
        need not be registered), used instead of ``scenario.approach``.

    Raises
    ------
    ConfigError
        Naming ``approach`` for an unknown approach, ``options.<key>`` for an option
        the approach does not allow, ``layout`` for a layout file that cannot be read
        or placed, ``obstacles`` for a layout that cannot be generated, ``robots`` for
        robots that cannot be placed, or the fault's field for a fault naming a node
        that does not exist.

    Examples
    --------
    >>> from commsim import Scenario
    >>> sim = Simulation(Scenario(approach="random_walk", seed=1, max_ticks=20))
    >>> sim.node_range("r0"), sim.node_failed("r0")
    (1.5, False)
    >>> sim.at_step(5, lambda: None, "mark")
    >>> result = sim.run()
    >>> sim.step, sim.finished, sim.events
    (20, False, [(5, 'mark')])
    """

    def __init__(self, scenario: Scenario, approach: str | type | None = None):
        self._compile_start = compile_seconds()
        # an approach given as a class (or a name) overrides the scenario's name
        approach_cls = registry.resolve(scenario.approach if approach is None else approach)
        if approach_cls.name != scenario.approach:
            scenario = scenario.replace(approach=approach_cls.name)
        self.scenario = scenario
        self.field = Field(scenario.field_width, scenario.field_height)
        self.rngs = {name: make_rng(scenario.seed, name)
                     for name in ("layout", "placement", "behaviour", "faults", "network")}
        self.layout = self._layout()
        self.env = simpy.Environment()
        self.approach = approach_cls(self)
        robots, uavs = self.approach.place()
        self.world = World(self.field, self.layout, robots, uavs, approach_cls.ray_length,
                           scenario.wheel_friction)
        self.warmup = approach_cls.warmup_ticks
        self.recorder = Recorder(self.field, scenario.max_ticks)
        self.radio_ranges: dict[str, float] = {}
        self.default_range = DEFAULT_RADIO_RANGE
        self.network = Network(scenario.network, self.rngs["network"], self.node_position,
                               self.node_range, locate_many=self.node_geometry,
                               locate_all=self.all_node_geometry)
        self.tick = 0
        self._position_rows: dict | None = None  # node id -> (position array, row)
        self._range_groups: tuple | None = None  # all_node_geometry's ids and ranges
        self.finished = False
        """Whether the approach's termination rule ended the trial (False: cut at
        ``max_ticks``, a censored trial)."""
        self.events: list[tuple[int, str]] = []
        self.observers: list = []
        """Callables ``f(sim)`` run at the end of every tick (tracing, snapshots, checks)."""
        self.topology = None
        self.install(self.approach.setup())
        self.fault_schedule = schedule_faults(self)

    def install(self, installation: Installation | None) -> None:
        """Install what the approach's ``setup`` returned: its topology becomes the
        network's link test, and its radio ranges override the default.

        Parameters
        ----------
        installation : Installation or None
            None installs nothing (no topology: every link exists).
        """
        installation = installation or Installation()
        self.topology = installation.topology
        if self.topology is not None:
            self.network.link = self.topology.has_link
            self.network.link_all = getattr(self.topology, "links_all", None)
        self.radio_ranges.update(installation.radio_ranges)
        self._range_groups = None

    # ------------------------------------------------------------------ construction
    def _layout(self) -> Layout:
        s = self.scenario
        if s.layout is not None:
            return load_layout(s.layout, field=self.field)
        return generate_layout(s.obstacles, self.rngs["layout"], self.field.half_w,
                               self.field.half_h, s.cluster_max)

    def _rows(self) -> dict:
        rows = self._position_rows
        if rows is None:
            w = self.world
            rows = self._position_rows = {
                **{n: (w.robots.pos, k) for k, n in enumerate(w.robots.ids)},
                **{n: (w.uavs.pos, k) for k, n in enumerate(w.uavs.ids)}}
        return rows

    def node_geometry(self, nodes: list[str]) -> dict[str, tuple[float, float, float]]:
        """:meth:`node_position` and :meth:`node_range` of many nodes in one call.

        Parameters
        ----------
        nodes : list of str
            Node ids; those that are not nodes of this world are left out.

        Returns
        -------
        dict
            Node id -> ``(x, y, range)`` (m), each position array read once.
        """
        rows, lists, out = self._rows(), {}, {}
        ranges, default = self.radio_ranges, self.default_range
        for node in nodes:
            found = rows.get(node)
            if found is not None:
                arr, k = found
                xy = lists.get(id(arr))
                if xy is None:
                    xy = lists[id(arr)] = arr.tolist()
                x, y = xy[k]
                out[node] = (x, y, ranges.get(node, default))
        return out

    def all_node_geometry(self) -> dict[str, tuple[float, float, float]]:
        """:meth:`node_geometry` of every robot and UAV, each position array read once
        (the ranges are those of the last :meth:`install`).

        Returns
        -------
        dict
            Node id -> ``(x, y, range)`` (m), robots first, then UAVs.
        """
        fixed = self._range_groups
        if fixed is None:  # the ids and their ranges, robots first, until the next install
            w, ranges, default = self.world, self.radio_ranges, self.default_range
            ids = [*w.robots.ids, *w.uavs.ids]
            fixed = self._range_groups = (ids, [ranges.get(node, default) for node in ids])
        ids, ranges = fixed
        rows = self.world.robots.pos.tolist() + self.world.uavs.pos.tolist()
        return {node: (x, y, r) for node, (x, y), r in zip(ids, rows, ranges, strict=True)}

    def node_position(self, node: str) -> tuple[float, float]:
        """Current planar position of a network node (``r<k>`` robot, ``u<k>`` UAV).

        Parameters
        ----------
        node : str
            A node id.

        Returns
        -------
        x, y : float
            World coordinates (m) after this tick's physics.
        """
        found = self._rows().get(node)
        if found is None:  # not a node of this world: the id's own index, as ever
            arr = self.world.robots.pos if node[0] == "r" else self.world.uavs.pos
            found = (arr, int(node[1:]))
        arr, k = found
        x, y = arr[k].tolist()
        return x, y

    def node_failed(self, node: str) -> bool:
        """Whether node ``node`` (``r<k>`` or ``u<k>``) has failed.

        Parameters
        ----------
        node : str
            A node id.

        Returns
        -------
        bool
            The world's failure flag for that robot or UAV.
        """
        idx = int(node[1:])
        arr = self.world.robots.failed if node[0] == "r" else self.world.uavs.failed
        return bool(arr[idx])

    def node_range(self, node: str) -> float:
        """Radio range of a node (m).

        Parameters
        ----------
        node : str
            A node id.

        Returns
        -------
        float
            The range the approach installed for it, else :data:`DEFAULT_RADIO_RANGE`.
        """
        return self.radio_ranges.get(node, self.default_range)

    def at_step(self, step: float, action, label: str) -> None:
        """Run ``action()`` after recorded step ``step`` completes (a simpy event).

        Parameters
        ----------
        step : float
            Recorded step (the warm-up not counted); the action runs at simpy time
            ``warmup + step + 0.5``, or at once if that has passed.
        action : callable
            Called with no arguments.
        label : str
            Appended with ``int(step)`` to :attr:`events` once the action has run.
        """
        when = self.warmup + step + 0.5

        def proc():
            yield self.env.timeout(max(when - self.env.now, 0))
            action()
            self.events.append((int(step), label))

        self.env.process(proc())

    @property
    def failed_ground(self) -> list[int]:
        """Ground robots that have failed so far, in the order they failed."""
        return self.fault_schedule.ground_failures

    # -------------------------------------------------------------------------- ticks
    @property
    def step(self) -> int:
        """Recorded step of the current tick (0 during the warm-up)."""
        return max(self.tick - self.warmup, 0)

    def _ticks(self):
        # The stages are bound once: a tick is this loop body and one simpy timeout.
        world, app, rec = self.world, self.approach, self.recorder
        timeout = self.env.timeout
        physics, deliver, control = world.step, self.network.deliver, app.control
        end_tick, post_step = self.network.end_tick, app.post_step
        record, finished, observers = rec.record, app.finished, self.observers
        pos = world.robots.pos
        warmup = self.warmup
        limit = warmup + self.scenario.max_ticks
        tick = self.tick
        while True:
            yield timeout(1)
            self.tick = tick = tick + 1  # env.now == tick: the process wakes on integers
            physics()
            deliver(tick)
            control(tick)
            end_tick(tick)
            post_step(tick)
            if observers:
                for observe in observers:
                    observe(self)
            if tick > warmup:
                record(pos)
                if finished(rec.steps):
                    self.finished = True
                    return
                if tick >= limit:
                    return

    def run(self) -> TrialResult:
        """Run the trial to termination and return its results.

        The summary's ``wall_s`` leaves out the time spent compiling kernels (or loading
        them from the cache) during the run; the result's ``compile_s`` is that time,
        counted from the construction of this simulation.

        Returns
        -------
        TrialResult
            The summary, the series and the cell-time matrix of the trial.

        Raises
        ------
        FaultError
            Naming the fault's field, if a role-based UAV fault finds no UAV with that
            role when it falls due.
        """
        t0, c0 = time.perf_counter(), compile_seconds()
        with trial_collector():
            self.env.run(until=self.env.process(self._ticks()))
        wall = time.perf_counter() - t0 - (compile_seconds() - c0)
        result = TrialResult.from_simulation(self, wall)
        result.compile_s = compile_seconds() - self._compile_start
        return result
