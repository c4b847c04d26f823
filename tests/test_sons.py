"""The SoNS caterpillar tree: gene geometry, invariants, links, the message protocol,
brain election and re-formation (commsim.topologies.sons, commsim.topologies.caterpillar)."""

import math

import networkx as nx
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from commsim import Scenario
from commsim.engine.simulation import Simulation
from commsim.topologies.caterpillar import MPP_HYBRID, line_gene, original_gene
from commsim.topologies.gene import ROBOT, UAV, uav_count
from commsim.topologies.hierarchy import InvariantError, check_caterpillar
from commsim.topologies.sons.election import HEIR_TIMEOUT, JOIN_GRACE
from commsim.topologies.sons.nodes import LOST_TICKS
from commsim.topologies.sons.protocol import RECRUIT_BACKOFF, SoNS

REFORM_BOUND = 40
"""Documented bound on re-formation after a brain failure at 8 robots (docs/approaches/
hybrid.md): LOST_TICKS + 1 silence, max(JOIN_GRACE, RECRUIT_BACKOFF), a 4-tick
deny/recruit/ack handshake, up to RECRUIT_BACKOFF more for the old brain's robots and 2 for
slot assignment = 30, plus margin."""


def scenario(**kw) -> Scenario:
    base = dict(approach="hybrid_formation", robots=8, obstacles=100, seed=1)
    base.update(kw)
    return Scenario.from_dict(base)


def spine(gene, depth=0):
    """(UAV branches per UAV node) over the gene, for the caterpillar shape."""
    out = [sum(1 for c in gene.children if c.kind == UAV)]
    for c in gene.children:
        if c.kind == UAV:
            out.extend(spine(c, depth + 1))
    return out


# ---------------------------------------------------------------------------- gene
def test_original_gene_reproduces_the_reference_slot_table():
    # reference 5.3.3: world x of every robot slot with the brain at x = 1.0 (body y = -x)
    xs = sorted(round(1.0 - y, 4) for _, y in original_gene().robot_offsets())
    assert xs == pytest.approx([0.0854, 0.3544, 0.5965, 0.8655, 1.1345, 1.4035, 1.6456,
                                1.9146], abs=2e-4)
    uav_x = sorted(round(1.0 - y, 4) for _, y in original_gene().uav_offsets())
    assert uav_x == pytest.approx([0.2468, 1.0, 1.7532], abs=2e-4)
    assert MPP_HYBRID == pytest.approx(3.587e-3, abs=1e-6)


@pytest.mark.parametrize("n", [4, 8, 16, 32])
def test_line_gene_is_a_caterpillar_line_abreast_at_one_cell(n):
    g = line_gene(n)
    ys = sorted(y for _, y in g.robot_offsets())
    assert len(ys) == n and g.count(UAV) == uav_count(n)
    assert all(b - a == pytest.approx(0.25) for a, b in zip(ys, ys[1:], strict=False))
    assert g.width() == pytest.approx(n * 0.25)
    assert all(x == 0.0 for x, _ in g.robot_offsets())  # a line across the travel direction
    counts = spine(g)
    assert counts[0] <= 2 and all(c <= 1 for c in counts[1:])  # UAVs on one path
    # every child UAV sees a robot its parent sees (the 0.86 m across-track half-width)
    for (_, uy) in g.uav_offsets()[1:]:
        assert any(abs(ry - uy) < 0.86 and abs(ry - (uy - math.copysign(0.5, uy))) < 0.86
                   for _, ry in g.robot_offsets())


def test_uav_count_rule():
    assert [uav_count(n) for n in (1, 4, 5, 8, 16)] == [1, 1, 2, 3, 7]


# ---------------------------------------------------------------------- invariants
def _graph(edges, uavs):
    g = nx.Graph(edges)
    nx.set_node_attributes(g, {v: ("inner" if v in uavs else "robot") for v in g}, "role")
    return g


def test_invariant_checker_rejects_cycles_robot_parents_and_branching_spines():
    with pytest.raises(InvariantError, match="forest"):
        check_caterpillar(_graph([("u0", "u1"), ("u1", "u2"), ("u2", "u0")], {"u0", "u1", "u2"}))
    with pytest.raises(InvariantError, match="leaf"):
        check_caterpillar(_graph([("u0", "r0"), ("r0", "r1")], {"u0"}))
    with pytest.raises(InvariantError, match="one path"):
        check_caterpillar(_graph([("u0", "u1"), ("u0", "u2"), ("u0", "u3")],
                                 {"u0", "u1", "u2", "u3"}))
    check_caterpillar(_graph([("u0", "u1"), ("u0", "u2"), ("u1", "r0")], {"u0", "u1", "u2"}))


# ---------------------------------------------------------------------------- links
class FakeNet:
    def __init__(self):
        self.sent = []

    def send(self, a, b, kind, payload=None):
        self.sent.append((a, b, kind, payload))


def test_links_are_tree_edges_camera_sight_and_shared_robots():
    s = SoNS(FakeNet(), ["u0", "u1", "u2"], ["r0", "r1", "r2"], original_gene())
    s.sense(1, {"u0": {"r0": (0.1, 0.0, 0.0)}, "u1": {"r0": (0.2, 0.0, 0.0)},
                "u2": {"r2": (0.0, 0.0, 0.0)}})
    assert s.has_link("u0", "r0") and s.has_link("r0", "u0")
    assert not s.has_link("u0", "r1") and not s.has_link("r0", "r1")
    assert s.has_link("u0", "u1") and not s.has_link("u0", "u2")  # u0, u1 both see r0
    s.robot["r1"].parent = "u2"
    assert s.has_link("r1", "u2")  # a tree edge survives losing sight
    s.fail("u0")
    assert not s.has_link("u0", "r0") and not s.has_link("u1", "u0")


def test_unparented_robot_acks_the_first_recruit_and_denies_the_rest():
    net = FakeNet()
    s = SoNS(net, ["u0", "u1"], ["r0"], original_gene())

    class M:
        def __init__(self, sender, kind, payload):
            self.sender, self.kind, self.payload = sender, kind, payload

    s.robot_step("r0", [M("u0", "recruit", "u0"), M("u1", "recruit", "u1")])
    assert s.robot["r0"].parent == "u0"
    assert ("r0", "u0", "ack", None) in net.sent
    assert ("r0", "u1", "deny", ("u0", "u0")) in net.sent


class QueuedNet(FakeNet):
    """A fake network whose nodes in ``backed_up`` have messages waiting in their queue."""

    def __init__(self, backed_up=()):
        super().__init__()
        self.backed_up = set(backed_up)

    def backlog(self, node):
        return 5 if node in self.backed_up else 0


class Msg:
    def __init__(self, sender, kind, payload=None):
        self.sender, self.kind, self.payload = sender, kind, payload


def _recruits_to(net, robot):
    return [t for t in range(len(net.sent)) if net.sent[t][1:3] == (robot, "recruit")]


@pytest.mark.parametrize("backed_up", [False, True])
def test_a_backed_up_uav_recruits_a_robot_once_per_backoff(backed_up):
    net = QueuedNet(["u0"] if backed_up else [])
    s = SoNS(net, ["u0"], ["r0"], original_gene())
    counts = []
    for tick in range(1, 5):  # r0 in view, never answering
        s.sense(tick, {"u0": {"r0": (0.1, 0.0, 0.0)}})
        s.uav_step("u0", [])
        counts.append(len(_recruits_to(net, "r0")))
    assert counts == ([1, 1, 1, 1] if backed_up else [1, 2, 3, 4])
    if not backed_up:
        return
    # a deny naming another brain does not bring it forward: again at tick 1 + backoff
    for tick in range(5, 1 + RECRUIT_BACKOFF):
        s.sense(tick, {"u0": {"r0": (0.1, 0.0, 0.0)}})
        s.uav_step("u0", [Msg("r0", "deny", ("u9", "u9"))])
    assert len(_recruits_to(net, "r0")) == 1
    s.sense(1 + RECRUIT_BACKOFF, {"u0": {"r0": (0.1, 0.0, 0.0)}})
    s.uav_step("u0", [])
    assert len(_recruits_to(net, "r0")) == 2


def test_a_backed_up_uav_recruits_a_robot_the_tick_it_comes_within_reach():
    # a robot seen out of a high UAV's reach is not recruited, so it is not held back
    # once it comes within reach
    net = QueuedNet(["u0"])
    s = SoNS(net, ["u0"], ["r0"], original_gene())
    s.recruit_reach["u0"] = 0.3
    s.sense(1, {"u0": {"r0": (2.0, 0.0, 0.0)}})
    s.uav_step("u0", [])
    assert _recruits_to(net, "r0") == []
    s.sense(2, {"u0": {"r0": (0.1, 0.0, 0.0)}})
    s.uav_step("u0", [])
    assert len(_recruits_to(net, "r0")) == 1


def test_a_high_uav_recruits_a_robot_handed_on_to_it_wherever_it_sees_it():
    # without "incoming" a UAV with a reach waits until the robot is within reach of the
    # slot; the robot, driven there by another UAV, may leave that UAV's view first
    net = FakeNet()
    s = SoNS(net, ["u0"], ["r0", "r1"], original_gene())
    s.recruit_reach["u0"] = 0.3
    far = {"u0": {"r0": (0.0, 5.0, 0.0), "r1": (0.0, -5.0, 0.0)}}
    s.sense(1, far)
    s.uav_step("u0", [])
    assert _recruits_to(net, "r0") == []
    s.sense(2, far)
    s.uav_step("u0", [Msg("u1", "incoming", "r0")])
    assert len(_recruits_to(net, "r0")) == 1 and _recruits_to(net, "r1") == []
    s.sense(3, far)
    s.uav_step("u0", [Msg("r0", "deny", ("u1", "u1"))])  # not handed on to it after all
    assert len(_recruits_to(net, "r0")) == 1


def test_handing_a_robot_on_tells_only_a_uav_with_a_reach():
    net = FakeNet()
    s = SoNS(net, ["u0", "u1", "u2"], ["r0"], original_gene())
    s.recruit_reach["u1"] = 0.3
    s._hand_on("u0", "r0", "u1")
    s._hand_on("u0", "r0", "u2")
    assert [m for m in net.sent if m[2] in ("assign", "incoming")] == [
        ("u0", "r0", "assign", "u1"), ("u0", "u1", "incoming", "r0"),
        ("u0", "r0", "assign", "u2")]


def test_congestion_backoff_off_recruits_every_tick_even_when_backed_up():
    net = QueuedNet(["u0"])
    s = SoNS(net, ["u0"], ["r0"], original_gene(), congestion_backoff=False)
    for tick in range(1, 4):
        s.sense(tick, {"u0": {"r0": (0.1, 0.0, 0.0)}})
        s.uav_step("u0", [])
    assert len(_recruits_to(net, "r0")) == 3


@pytest.mark.parametrize("box, held", [(None, (-1.0, 0.2)), ((0.9, 0.6, 0.75), (-0.7321, 0.1627))])
def test_a_spare_found_at_the_edge_of_view_is_held_inside_it(box, held):
    from commsim.topologies.sons.nodes import Child

    s = SoNS(FakeNet(), ["u0"], ["r0"], original_gene())
    if box is not None:  # clamped to x = -0.9, then pulled onto the 0.75 m disc
        s.hold_box["u0"] = box
    s.uav["u0"].children["r0"] = Child(ROBOT, pose=(-1.0, 0.2, 0.0))  # no slot: a spare
    assert s.target_of("u0", "r0") == pytest.approx(held, abs=1e-4)
    s.uav["u0"].children["r0"].pose = (0.0, 0.0, 0.0)
    assert s.target_of("u0", "r0") == pytest.approx(held, abs=1e-4)  # where it was first held


def test_uavs_hold_spares_inside_their_view_only_beyond_the_study_field():
    study = Simulation(scenario(max_ticks=1))
    assert study.approach.sons.hold_box == {}  # the study's field: where found, as before
    big = Simulation(scenario(robots=32, field_width=8.0, field_height=8.0, obstacles=400,
                              max_ticks=1))
    boxes = big.approach.sons.hold_box
    assert set(boxes) == set(big.approach.sons.uav)
    assert all(0 < hx and 0 < hy and 0 < d for hx, hy, d in boxes.values())
    off = Simulation(scenario(robots=32, field_width=8.0, field_height=8.0, obstacles=400,
                              max_ticks=1, options={"spare_margin": 0.0}))
    assert off.approach.sons.hold_box == {}


# ---------------------------------------------------------------- protocol in a run
def check_every_tick(sim):
    sim.observers.append(lambda s: s.approach.sons.check_invariants())


def test_tree_is_built_by_messages_with_u0_as_brain():
    sim = Simulation(scenario(seed=2, max_ticks=1))
    check_every_tick(sim)
    sim.run()
    sons = sim.approach.sons
    assert sons.brains() == ["u0"]
    assert sons.members("u0") == set(sons.uav) | set(sons.robot)
    kinds = sim.network.sent_by_kind
    for kind in ("recruit", "ack", "deny", "reportForDuty", "brain", "branch", "drive"):
        assert kinds[kind] > 0, kind
    g = sim.approach.topology_graph()
    assert g.nodes["u0"]["role"] == "brain" and g.nodes["u1"]["role"] == "inner"
    assert {d["kind"] for _, _, d in g.edges(data=True)} == {"tree", "uav"}
    assert nx.is_tree(g)


@settings(max_examples=3, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 10_000))
def test_caterpillar_invariants_hold_every_tick(seed):
    sim = Simulation(scenario(seed=seed, max_ticks=300))
    check_every_tick(sim)
    sim.run()


def test_invariants_hold_through_a_brain_failure_and_re_formation():
    sim = Simulation(scenario(seed=4, max_ticks=400, faults={"uav": [{"step": 100,
                                                                       "role": "brain"}]}))
    check_every_tick(sim)
    s = sim.run().summary
    assert s["brain_changes"] == 1


def test_a_failed_uav_sends_nothing():
    sim = Simulation(scenario(seed=3, max_ticks=200, faults={"uav": [{"step": 50, "id": "u1"}]}))
    senders = []
    send = sim.network.send

    def spy(a, b, kind, payload=None, size=16):
        if sim.tick > sim.warmup + 50:
            senders.append(a)
        return send(a, b, kind, payload, size)

    sim.network.send = spy
    sim.run()
    assert senders and "u1" not in senders


@pytest.mark.parametrize("step", [200, 1600])
def test_brain_failure_elects_a_new_brain_within_the_bound(step):
    # 200: first pass northward; 1600: during the hover/shift manoeuvre at the north edge
    sim = Simulation(scenario(seed=6, max_ticks=step + 400,
                              faults={"uav": [{"step": step, "role": "brain"}]}))
    res = sim.run()
    s = res.summary
    sons = sim.approach.sons
    assert s["brain_changes"] == 1
    assert sons.brain_changes[0][1:] == ("u0", "u1")  # the lowest-ranked heir
    assert 0 < s["reform_ticks"] <= REFORM_BOUND
    assert sons.brains() == ["u1"] and sons.members("u1") >= {"u1", "u2"}
    assert sim.approach.uav_for_role("brain") == "u1"
    # the sweep carries on: coverage keeps rising after the re-formation
    a = res.alpha
    assert a[-1] > a[step + s["reform_ticks"] + 5]


def test_bound_constants_are_what_the_bound_is_made_of():
    assert LOST_TICKS + 1 + max(JOIN_GRACE, RECRUIT_BACKOFF) + 4 + RECRUIT_BACKOFF + 2 \
        <= REFORM_BOUND < HEIR_TIMEOUT


def test_orphan_waits_then_elects_the_next_heir_when_the_heir_is_dead_too():
    sim = Simulation(scenario(seed=5, max_ticks=100 + HEIR_TIMEOUT + 60, faults={"uav": [
        {"step": 100, "id": "u0"}, {"step": 100, "id": "u1"}]}))
    sim.run()
    sons = sim.approach.sons
    assert [b for _, _, b in sons.brain_changes] == ["u2"]
    assert sons.brains() == ["u2"]


def test_robots_of_a_failed_child_uav_fall_back_to_the_random_walk():
    sim = Simulation(scenario(seed=7, max_ticks=160, faults={"uav": [{"step": 100, "id": "u1"}]}))
    kids = {}
    fallen = {}

    def watch(s):
        app = s.approach
        if s.tick == s.warmup + 100:
            kids.update({c: None for c, ch in app.sons.uav["u1"].children.items()
                         if ch.kind == ROBOT})
        elif kids and s.tick <= s.warmup + 100 + LOST_TICKS + 2:
            for c in kids:
                k = int(c[1:])
                if app.sons.robot[c].parent is None:
                    fallen[c] = tuple(s.world.robots.wheels[k])

    sim.observers.append(watch)
    sim.run()
    assert kids and set(fallen) == set(kids)
    rw = {(7.0, 7.0), (7.0, -7.0), (-7.0, 7.0), (-7.0, -7.0), (7.0, 0.0), (0.0, 7.0)}
    assert all(w in rw for w in fallen.values())  # rule set RW, s = 20, clamp 7
    assert sim.approach.extra_results()["fallback_robots"] >= len(kids)


def test_a_false_alarm_brain_steps_down_when_the_old_brain_is_heard_of():
    # a 6-tick blackout of the u0-u1 link: u1 hears nothing, elects itself, then is denied
    # by a robot of u0's tree and re-joins it
    sim = Simulation(scenario(seed=3, max_ticks=250, faults={"blackouts": [
        {"start": 100, "end": 106, "link": ["u0", "u1"]}]}))
    check_every_tick(sim)
    brains = []
    sim.observers.append(lambda s: brains.append(tuple(s.approach.sons.brains())))
    sim.run()
    sons = sim.approach.sons
    assert [(old, new) for _, old, new in sons.brain_changes] == [("u0", "u1")]
    assert ("u0", "u1") in brains and brains[-1] == ("u0",)
    assert sons.members("u0") == set(sons.uav) | set(sons.robot)


def test_hierarchy_measures_on_a_hand_built_tree():
    """u0 (brain) - u1 - u3 - r0 and u0 - u2 - r1, u0 - r2: two UAV levels below the
    brain, three hops to r0; the meter keeps the largest per-node count of one tick and
    averages the order ages."""
    from commsim.behaviors.formation.meter import HierarchyMeter
    from commsim.topologies.hierarchy import hierarchy_sizes
    g = nx.Graph([("u0", "u1"), ("u1", "u3"), ("u3", "r0"), ("u0", "u2"), ("u2", "r1"),
                  ("u0", "r2")])
    nx.set_node_attributes(g, "inner", "role")
    g.nodes["u0"]["role"] = "brain"
    for r in ("r0", "r1", "r2"):
        g.nodes[r]["role"] = "robot"
    assert hierarchy_sizes(g, "u0") == (2, 3)
    assert hierarchy_sizes(g, "u1") == (2, 3)  # measured from u1: u0 - u2 - r1 is 3 hops
    m = HierarchyMeter()
    for tick in ({"u0": 4, "u1": 7}, {"u0": 6}):
        for node, count in tick.items():
            m.sent(node, count)
        m.end_tick()
    for age in (1, 2, 3, 4):
        m.acted(age)
    m.measure(g, "u0")
    m.measure(nx.Graph([("u0", "r2")]), "u0")  # a later, flatter tree keeps the maximum
    assert m.results() == {"tree_depth": 2, "hops_max": 3, "msgs_node_tick_max": 7,
                           "order_age_mean": 2.5}
