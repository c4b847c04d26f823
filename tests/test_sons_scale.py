"""The SoNS rules that keep a formation's robots at scale, on hand-built states: when a
tree is assembled, when an unseen robot must still be in view, two robots of one column
swapping slots, and every need of a child UAV served at once (docs/model.md,
"Formations at any size")."""

import math

import numpy as np
import pytest

from commsim import Scenario
from commsim.behaviors.formation.brain import (
    FRONT_WINDOW_HYBRID,
    REAR_WINDOW_HYBRID,
    BrainSweep,
    assembly_wait,
)
from commsim.behaviors.formation.reflection import FormationBoundary
from commsim.behaviors.formation.slots import detour
from commsim.behaviors.hybrid_formation import SHORT_HOLD, TAG_MARGIN
from commsim.engine.simulation import Simulation
from commsim.topologies.caterpillar import caterpillar_gene, line_gene
from commsim.topologies.gene import ROBOT, UAV
from commsim.topologies.sons.nodes import LOST_TICKS, Child
from commsim.topologies.sons.pose import HIDDEN_DRIFT, RECRUIT_MARGIN, ROBOT_DRIFT
from commsim.topologies.sons.protocol import SoNS
from commsim.topologies.sons.rebalance import HANDUP_REACH, HANDUP_WAIT
from commsim.topologies.sons.slots import ASSEMBLED_REACH, view_margin


class FakeNet:
    def __init__(self):
        self.sent = []

    def send(self, a, b, kind, payload=None):
        self.sent.append((a, b, kind, payload))


def holding(s, u, robots):
    """Give UAV ``u`` the robot children ``robots`` (id -> (slot key, pose))."""
    st = s.uav[u]
    for c, (key, pose) in robots.items():
        st.children[c] = Child(ROBOT, key=key, pose=pose)
        if key is not None:
            st.holder[key] = c
            st.rev += 1  # as the protocol does: the slot table is rebuilt


def slot_xy(s, u, key):
    return s.slots(u)[key][1]


# ------------------------------------------------------------------------- assembled
def test_a_tree_is_assembled_when_every_slot_is_held_by_a_robot_in_it():
    s = SoNS(FakeNet(), ["u0"], [f"r{k}" for k in range(4)], line_gene(4))
    keys = [k for k, (kind, _) in s.slots("u0").items() if kind == ROBOT]
    assert len(keys) == 4
    holding(s, "u0", {f"r{k}": (key, (*slot_xy(s, "u0", key), 0.0))
                      for k, key in enumerate(keys[:3])})
    holding(s, "u0", {"r3": (None, (0.0, 0.0, 0.0))})
    assert not s.assembled("u0")  # a slot is free and a spare could fill it
    del s.uav["u0"].children["r3"]
    x, y = slot_xy(s, "u0", keys[3])
    holding(s, "u0", {"r3": (keys[3], (x - 2 * ASSEMBLED_REACH, y, 0.0))})
    assert not s.assembled("u0")  # held, but the robot is not there yet
    s.uav["u0"].children["r3"].pose = (x - 0.5 * ASSEMBLED_REACH, y, 0.0)
    assert s.assembled("u0")


def test_a_tree_is_not_assembled_while_a_branch_is_empty_or_a_child_says_so():
    s = SoNS(FakeNet(), ["u0", "u1", "u2"], [f"r{k}" for k in range(8)], line_gene(8))
    slots = s.slots("u0")
    own = {f"r{k}": (key, (*slots[key][1], 0.0))
           for k, key in enumerate(k for k, (kind, _) in slots.items() if k[0] == "R")}
    holding(s, "u0", own)
    assert not s.assembled("u0")  # two UAV branches without their UAV
    st = s.uav["u0"]
    for v, key in zip(("u1", "u2"), [k for k in slots if k[0] == "U"], strict=True):
        st.children[v] = Child(UAV, key=key, complete=True)
        st.holder[key] = v
        st.rev += 1
    assert s.assembled("u0")
    st.children["u2"].complete = False  # its last report: something below it is missing
    assert not s.assembled("u0")


def test_a_tree_short_of_robots_is_assembled_once_no_robot_can_fill_its_free_slots():
    s = SoNS(FakeNet(), ["u0", "u1"], [f"r{k}" for k in range(8)], line_gene(8))
    slots = s.slots("u0")
    st = s.uav["u0"]
    own = [k for k in slots if k[0] == "R"]
    holding(s, "u0", {f"r{k}": (key, (*slots[key][1], 0.0)) for k, key in enumerate(own[1:])})
    for v, key in zip(("u1", "u2"), [k for k in slots if k[0] == "U"], strict=True):
        st.children[v] = Child(UAV, key=key, complete=True)
        st.holder[key] = v
        st.rev += 1
    assert s.short_of_robots("u0")  # one own slot free, and no robot to fill it
    assert s.assembled("u0")
    holding(s, "u0", {"r7": (None, (0.5, 0.0, 0.0))})
    st.children["r7"].handoff = "u1"  # on its way to the child UAV's slot
    assert not s.assembled("u0")
    st.children["r7"].handoff = None  # a spare of its own: it should take the free slot
    assert not s.assembled("u0")
    del st.children["r7"]
    st.children["u1"].spare = 1  # a spare below it: it should be asked up
    assert not s.assembled("u0")
    st.children["u1"].spare = 0
    holding(s, "u0", {"r0": (own[0], (*slots[own[0]][1], 0.0))})
    st.children["u1"].need = [(0.0, 0.25)]  # the child UAV is the one short of a robot
    assert s.short_of_robots("u0") and s.assembled("u0")
    st.children["u1"].need = []
    assert not s.short_of_robots("u0") and s.assembled("u0")


def test_the_report_carries_the_assembled_flag_and_the_parent_reads_it():
    s = SoNS(FakeNet(), ["u0", "u1"], [], line_gene(4))
    assert s._report("u1")[4] is s.assembled("u1")


# ---------------------------------------------------------------------------- hidden
def test_an_unseen_robot_far_inside_the_view_is_hidden_and_kept():
    s = SoNS(FakeNet(), ["u0"], ["r0", "r1"], line_gene(4))
    s.view["u0"] = (1.136, 0.846, 1.004)
    inner = Child(ROBOT, lost=LOST_TICKS, pose=(0.0, 0.4, 0.0))
    edge = Child(ROBOT, lost=LOST_TICKS, pose=(0.0, 0.83, 0.0))
    assert s.hidden("u0", inner)
    assert not s.hidden("u0", edge)  # it may have left across the edge
    # a robot last seen 0.446 m inside the across-track edge is given up once it and the
    # UAV could have moved that far apart
    ticks = math.floor(0.446 / HIDDEN_DRIFT)
    assert s.hidden("u0", Child(ROBOT, lost=ticks, pose=(0.0, 0.4, 0.0)))
    assert not s.hidden("u0", Child(ROBOT, lost=ticks + 1, pose=(0.0, 0.4, 0.0)))
    assert not s.hidden("u0", Child(ROBOT, lost=0, pose=(0.0, 0.4, 0.0)))  # it is seen


def test_without_a_view_an_unseen_robot_is_dismissed_after_three_ticks():
    net = FakeNet()
    s = SoNS(net, ["u0"], ["r0"], line_gene(4))
    key = next(iter(s.slots("u0")))
    holding(s, "u0", {"r0": (key, (0.0, 0.1, 0.0))})
    for tick in range(1, LOST_TICKS + 1):
        s.sense(tick, {"u0": {}})
        s.uav_step("u0", [])
    assert "r0" not in s.uav["u0"].children
    assert ("u0", "r0", "lost_dismiss", None) in net.sent


def test_with_a_view_a_hidden_robot_stays_a_child():
    net = FakeNet()
    s = SoNS(net, ["u0"], ["r0"], line_gene(4))
    s.view["u0"] = (1.136, 0.846, 1.004)
    key = next(iter(s.slots("u0")))
    holding(s, "u0", {"r0": (key, (0.0, 0.1, 0.0))})
    for tick in range(1, 3 * LOST_TICKS):
        s.sense(tick, {"u0": {}})
        s.uav_step("u0", [])
    assert s.uav["u0"].children["r0"].key == key


def test_a_uav_that_knows_its_step_shifts_a_hidden_robot_by_it_and_keeps_it_longer():
    net = FakeNet()
    s = SoNS(net, ["u0"], ["r0"], line_gene(4))
    s.view["u0"] = (1.136, 0.846, 1.004)
    key = next(iter(s.slots("u0")))
    holding(s, "u0", {"r0": (key, (0.0, 0.4, 0.0))})
    s.own_step = {"u0": (0.0028, 0.0)}  # the brain travels 2.8 mm a tick along body x
    for tick in range(1, 6):
        s.sense(tick, {"u0": {}})
        s.uav_step("u0", [])
    ch = s.uav["u0"].children["r0"]
    assert ch.lost == 5
    assert ch.pose[0] == -5 * 0.0028 and ch.pose[1] == 0.4  # where it is if it stood still
    # only the robot's own speed is unknown now: kept beyond the bound without the step
    ticks = math.floor(0.446 / HIDDEN_DRIFT) + 1
    assert ticks * ROBOT_DRIFT < 0.446
    assert s.hidden("u0", Child(ROBOT, lost=ticks, pose=(0.0, 0.4, 0.0)))
    s.own_step = {}
    assert not s.hidden("u0", Child(ROBOT, lost=ticks, pose=(0.0, 0.4, 0.0)))


@pytest.mark.parametrize("yaw", [0.0, math.pi / 2, -2.0])
def test_a_uavs_own_step_is_its_body_frame_motion_whatever_its_heading(yaw):
    """The step a hidden robot is shifted by is what the UAV really moved, in the frame its
    camera sees the robot in (UAV velocities are body-frame commands, world.move_uavs)."""
    from commsim.physics.kinematics import DT
    from commsim.physics.world import move_uavs
    sim = Simulation(Scenario(approach="hybrid_formation", robots=32, obstacles=0, seed=1,
                              field_width=8.0, field_height=8.0, max_ticks=1))
    app, u = sim.approach, sim.world.uavs
    assert app.keep_hidden
    u.yaw[:] = yaw
    u.vel[:] = (0.14, -0.05, 0.0)
    app._sense(1)
    before = u.pos.copy()
    move_uavs(u.pos, u.yaw, u.vel, u.failed, DT)
    dx, dy = (u.pos - before)[0]
    c, s_ = math.cos(yaw), math.sin(yaw)
    fx, fy = app.sons.own_step[app.unodes[0]]
    assert math.isclose(fx, c * dx + s_ * dy, abs_tol=1e-12)
    assert math.isclose(fy, -s_ * dx + c * dy, abs_tol=1e-12)


def _recruits(net):
    return sorted(b for a, b, kind, _ in net.sent if kind == "recruit")


def test_a_uav_with_a_recruit_box_takes_a_robot_handed_on_only_inside_its_view():
    """A robot handed on to the UAV and seen on the edge of its view is left to the UAV that
    holds it (recruit_inside); one inside the margin is recruited, and so is a free robot
    on the edge, and every robot for a UAV without a box."""
    view = (1.136, 0.846, 1.004)
    rim = (-(1.004 - RECRUIT_MARGIN / 2), 0.0, 0.0)  # on the rear rim of the box
    sightings = {"r0": (0.0, 0.2, 0.0),  # handed on, well inside
                 "r1": rim,  # handed on, on the rim
                 "r2": (0.0, 0.846 - RECRUIT_MARGIN - 0.001, 0.0),  # handed on, just inside
                 "r3": rim}  # free, on the rim
    box = (view[0] - RECRUIT_MARGIN, view[1] - RECRUIT_MARGIN, view[2] - RECRUIT_MARGIN)
    for with_box, expected in [(False, ["r0", "r1", "r2", "r3"]), (True, ["r0", "r2", "r3"])]:
        net = FakeNet()
        s = SoNS(net, ["u0"], ["r0", "r1", "r2", "r3"], line_gene(4))
        if with_box:
            s.recruit_box["u0"] = box
        s.uav["u0"].incoming.update({"r0", "r1", "r2"})
        s.sense(1, {"u0": sightings})
        s.uav_step("u0", [])
        assert _recruits(net) == expected


def test_a_hand_off_is_announced_to_a_uav_with_a_recruit_box():
    net = FakeNet()
    s = SoNS(net, ["u0", "u1"], ["r0"], line_gene(8))
    s._hand_on("u0", "r0", "u1")
    assert ("u0", "u1", "incoming", "r0") not in net.sent  # no box, no reach: unannounced
    s.recruit_box["u1"] = (1.0, 0.8, 0.9)
    s._hand_on("u0", "r0", "u1")
    assert ("u0", "r0", "assign", "u1") in net.sent
    assert ("u0", "u1", "incoming", "r0") in net.sent


def test_the_recruit_box_is_on_by_default_only_beyond_the_study_field():
    big = Simulation(Scenario(approach="hybrid_formation", robots=32, obstacles=0, seed=1,
                              field_width=8.0, field_height=8.0, max_ticks=1)).approach
    assert big.recruit_inside and set(big.sons.recruit_box) == set(big.unodes)
    hx, hy, disc = big.cameras[0].footprint(float(big.sim.world.uavs.z[0]))
    bx, by, bdisc = big.sons.recruit_box[big.unodes[0]]
    for whole, part in [(hx, bx), (hy, by), (disc, bdisc)]:  # less the tag's margin too
        assert math.isclose(whole - part, TAG_MARGIN + RECRUIT_MARGIN)
    study = Simulation(Scenario(approach="hybrid_formation", seed=1, max_ticks=1)).approach
    assert not study.recruit_inside and not study.sons.recruit_box
    off = Simulation(Scenario(approach="hybrid_formation", robots=32, obstacles=0, seed=1,
                              field_width=8.0, field_height=8.0, max_ticks=1,
                              options={"recruit_inside": False})).approach
    assert not off.sons.recruit_box


def test_a_hidden_robot_a_child_uav_sees_is_placed_from_that_sighting():
    s = SoNS(FakeNet(), ["u0", "u1"], ["r0"], line_gene(8))
    st = s.uav["u0"]
    st.children["u1"] = Child(UAV, pose=(0.0, -0.75, math.pi / 2))
    ch = st.children["r0"] = Child(ROBOT, lost=4, pose=(0.3, -0.4, 0.0))
    report = ({"r0": (0.1, 0.05, 0.25)}, [], 0, 0, True)
    s._locate_below(st, ch, "r0", {"u1": report})
    # u1's frame is turned a quarter turn: its (0.1, 0.05) is (-0.05, 0.1) in u0's frame
    assert np.allclose(ch.pose, (-0.05, -0.65, math.pi / 2 + 0.25))
    assert ch.lost == 1
    other = Child(ROBOT, lost=4, pose=(0.3, -0.4, 0.0))
    s._locate_below(st, other, "r1", {"u1": report})  # not reported: left as it was
    assert other.pose == (0.3, -0.4, 0.0) and other.lost == 4



def test_a_hidden_robot_the_parent_sees_is_placed_from_the_parents_sighting():
    """The inverse of the child UAV case: u1 lies at (0, -0.75) in its parent's frame, a
    quarter turn left, so the parent's (-0.05, -0.65) is (0.1, 0.05) in u1's frame, and the
    robot's heading is the parent's less that quarter turn; then u1's own step since."""
    s = SoNS(FakeNet(), ["u0", "u1"], ["r0", "r1"], line_gene(8))
    s.own_step = {"u1": (0.004, 0.0)}
    s.above["u1"] = ((0.0, -0.75, math.pi / 2), {"r0": (-0.05, -0.65, math.pi / 2 + 0.25)})
    ch = Child(ROBOT, lost=4, pose=(0.3, -0.4, 0.0))
    s._locate_above("u1", ch, "r0")
    assert np.allclose(ch.pose, (0.1 - 0.004, 0.05, 0.25))
    assert ch.lost == 1
    other = Child(ROBOT, lost=4, pose=(0.3, -0.4, 0.0))
    s._locate_above("u1", other, "r1")  # the parent does not see it: left as it was
    assert other.pose == (0.3, -0.4, 0.0) and other.lost == 4
    s._locate_above("u0", other, "r0")  # nothing came from above
    assert other.lost == 4


def test_a_robot_on_the_rim_the_parent_sees_is_kept_from_the_parents_sighting():
    net = FakeNet()
    s = SoNS(net, ["u0", "u1"], ["r0"], line_gene(8))
    s.view["u1"] = (0.4, 0.3, 0.45)
    s.own_step = {"u1": (0.0, 0.0)}
    s.uav["u1"].parent = "u0"
    holding(s, "u1", {"r0": (None, (-0.39, 0.0, 0.0))})  # on its rear rim: soon given up
    for tick in range(1, 2 * LOST_TICKS):
        s.above["u1"] = ((0.5, 0.0, 0.0), {"r0": (0.5, 0.1, 0.3)})  # the parent sees it
        s.sense(tick, {"u1": {}})
        s.uav_step("u1", [])
        ch = s.uav["u1"].children["r0"]
        assert ch.lost == 1 and np.allclose(ch.pose, (0.0, 0.1, 0.3))
    s.above.clear()  # nothing from above: unseen ticks count on from the parent's sighting
    for tick in range(2 * LOST_TICKS, 3 * LOST_TICKS):
        s.sense(tick, {"u1": {}})
        s.uav_step("u1", [])
    ch = s.uav["u1"].children["r0"]
    assert ch.lost == 1 + LOST_TICKS and ch.pose == (0.0, 0.1, 0.3)


def test_a_child_uav_hears_its_parents_sightings_with_its_drive():
    """Beyond the study's field the drive a parent sends a child UAV carries the parent's
    sightings of that tick, and the child reads them before its own step; a tick without
    a drive from the parent leaves it nothing; on the study's field nothing is sent."""
    from commsim.network.network import Message
    sim = Simulation(Scenario(approach="hybrid_formation", robots=32, obstacles=0, seed=1,
                              field_width=8.0, field_height=8.0, max_ticks=1050))
    sim.run()
    app, sons = sim.approach, sim.approach.sons
    assert app.parent_sightings
    children = [u for u, st in sons.uav.items() if st.parent is not None]
    assert children and all(u in sons.above for u in children)
    for u in children:  # sent last tick, so the parent's frame before this one
        assert sons.above[u][1] is sons.prev_seen[sons.uav[u].parent]
    u = children[0]
    parent = sons.uav[u].parent
    drive = Message(parent, u, "drive", ((0.0, 0.0), (0.1, 0.2, 0.3), None, {"r5": (0, 0, 0)}),
                    16, 1)
    app._heard_above(u, [Message("u9", u, "drive", drive.payload, 16, 1), drive])
    assert sons.above[u] == ((0.1, 0.2, 0.3), {"r5": (0, 0, 0)})
    app._heard_above(u, [Message("u9", u, "drive", drive.payload, 16, 1)])
    assert u not in sons.above
    study = Simulation(Scenario(approach="hybrid_formation", seed=1, max_ticks=1)).approach
    assert not study.parent_sightings


def _handed_up(handup_wait):
    """u1 (child of u0) holds r0, handed up to u0 and sitting at the point u0 asked for."""
    net = FakeNet()
    s = SoNS(net, ["u0", "u1"], ["r0"], line_gene(8))
    s.handup_wait = handup_wait
    s.uav["u1"].parent = "u0"
    s.uav["u1"].children["r0"] = Child(ROBOT, pose=(0.05, 0.3, 0.0), handoff="u0",
                                       point=(0.0, 0.3))
    return s, net


def test_a_robot_handed_up_and_not_taken_becomes_a_spare_again():
    s, net = _handed_up(HANDUP_WAIT)
    ch = s.uav["u1"].children["r0"]
    for _ in range(HANDUP_WAIT):
        s._rebalance("u1")
    assert ch.handoff == "u0" and s._spare("u1") == 0  # still waiting: not a spare
    s._rebalance("u1")
    assert ch.handoff is None and ch.point is None and s._spare("u1") == 1
    assert ("u1", "r0", "assign", None) in net.sent


def test_without_a_hand_up_wait_a_robot_handed_up_waits_for_the_parent():
    s, _ = _handed_up(None)
    for _ in range(3 * HANDUP_WAIT):
        s._rebalance("u1")
    assert s.uav["u1"].children["r0"].handoff == "u0"


def test_a_robot_handed_up_still_on_its_way_keeps_going():
    s, _ = _handed_up(HANDUP_WAIT)
    ch = s.uav["u1"].children["r0"]
    ch.pose = (0.0, 0.3 + 2 * HANDUP_REACH, 0.0)
    for _ in range(2 * HANDUP_WAIT):
        s._rebalance("u1")
    assert ch.handoff == "u0" and ch.waited == 0


# ------------------------------------------------------------------------ rank swap
def two_rank_gene():
    """One UAV with one column of two ranks (front x = 0.125, rear x = -0.125)."""
    return caterpillar_gene([(0.125, 0.0), (-0.125, 0.0)], brain_columns=1)


def test_a_robot_right_behind_the_rear_rank_swaps_slots_with_it():
    s = SoNS(FakeNet(), ["u0"], ["r0", "r1"], two_rank_gene())
    slots = s.slots("u0")
    front = next(k for k, (_, t) in slots.items() if t[0] > 0)
    rear = next(k for k, (_, t) in slots.items() if t[0] < 0)
    # r0 holds the front slot but is behind r1, which holds the rear slot: in its way
    holding(s, "u0", {"r0": (front, (-0.2, 0.0, 0.0)), "r1": (rear, (-0.12, 0.01, 0.0))})
    s.sense(1, {"u0": {"r0": (-0.2, 0.0, 0.0), "r1": (-0.12, 0.01, 0.0)}})
    s._assign_slots("u0")
    kids = s.uav["u0"].children
    assert kids["r0"].key == rear and kids["r1"].key == front
    assert s.uav["u0"].holder == {rear: "r0", front: "r1"}


def test_robots_of_one_column_apart_or_in_place_keep_their_slots():
    s = SoNS(FakeNet(), ["u0"], ["r0", "r1"], two_rank_gene())
    slots = s.slots("u0")
    front = next(k for k, (_, t) in slots.items() if t[0] > 0)
    rear = next(k for k, (_, t) in slots.items() if t[0] < 0)
    holding(s, "u0", {"r0": (front, (-0.4, 0.0, 0.0)), "r1": (rear, (-0.12, 0.0, 0.0))})
    s.sense(1, {"u0": {"r0": (-0.4, 0.0, 0.0), "r1": (-0.12, 0.0, 0.0)}})
    s._assign_slots("u0")
    assert s.uav["u0"].children["r0"].key == front  # 0.28 m apart: not in its way
    s.sense(2, {"u0": {"r0": (0.12, 0.0, 0.0), "r1": (-0.12, 0.0, 0.0)}})
    s._assign_slots("u0")
    assert s.uav["u0"].children["r0"].key == front


def test_a_single_rank_has_no_columns_to_swap():
    s = SoNS(FakeNet(), ["u0"], [], line_gene(4))
    assert s._columns("u0", s.slots("u0")) == []


# ---------------------------------------------------------------------- rebalancing
def test_every_own_need_of_a_child_uav_gets_its_nearest_spare_at_once():
    net = FakeNet()
    s = SoNS(net, ["u0", "u1"], ["r0", "r1", "r2"], line_gene(4))
    st = s.uav["u0"]
    st.children["u1"] = Child(UAV, key=("U", 9), pose=(0.0, -1.0, 0.0),
                              need=[(0.0, 0.125), (0.0, -0.125)], own=2)
    holding(s, "u0", {"r0": (None, (0.0, -0.9, 0.0)), "r1": (None, (0.0, -1.2, 0.0)),
                      "r2": (None, (0.0, 2.0, 0.0))})
    s.seen["u0"] = {c: ch.pose for c, ch in st.children.items() if ch.kind == ROBOT}
    s._rebalance("u0")
    kids = st.children
    assert kids["r0"].handoff == kids["r1"].handoff == "u1"  # both needs served at once
    assert kids["r2"].handoff is None  # the far spare stays
    # each was matched with the slot nearest to it, in u1's frame
    assert kids["r0"].point == (0.0, 0.125) and kids["r1"].point == (0.0, -0.125)
    assert s.target_of("u0", "r1") == (0.0, -1.125)
    assert ("u0", "r0", "assign", "u1") in net.sent and ("u0", "r1", "assign", "u1") in net.sent
    # the child's need filled otherwise: the spare on its way is released
    st.children["u1"].need = [(0.0, 0.125)]
    st.children["u1"].own = 1
    s._rebalance("u0")
    assert [kids[c].handoff for c in ("r0", "r1")].count("u1") == 1
    assert ("u0", "r1", "assign", None) in net.sent


# ------------------------------------------------------------------ start and path
def test_a_postponed_sweep_starts_later_and_so_does_the_reflection():
    sweep = BrainSweep([714], FRONT_WINDOW_HYBRID, REAR_WINDOW_HYBRID)
    for tick in range(1000, 1100):
        sweep.postpone(tick)
        assert sweep.command(tick, False, False) == (0.0, 0.0)
    assert sweep.command(1100, False, False) == (0.07, 0.0)
    assert sweep.pass_start_tick == 1100 and sweep.rear_after == 1600
    boundary = FormationBoundary(sweep, np.array([0.0]), 4.0)
    pos, yaw = np.array([[0.0, -2.5]]), np.array([0.0])
    rng = np.random.default_rng(0)
    from commsim.behaviors.boundary import reflect
    assert boundary.apply(reflect, pos, yaw, np.array([False]), 2.0, 2.0, rng, 1350) == 0
    assert boundary.apply(reflect, pos, yaw, np.array([False]), 2.0, 2.0, rng, 1400) == 1


def test_the_wait_is_the_time_to_cross_the_formation():
    assert assembly_wait(8.0) == round(8.0 / 0.07 * 25)


def test_a_robot_far_along_the_line_passes_behind_it():
    # travelling north (+x): one pitch behind the rear rank, level with the slot
    assert detour((0.1, 1.0), (0.0, -1.0), -0.125, 0.125, 1) == (-0.375, -1.0)
    # travelling south: behind is +x
    assert detour((0.1, 1.0), (0.0, -1.0), -0.125, 0.125, -1) == (0.375, -1.0)
    assert detour((0.1, 0.1), (0.0, -0.1), -0.125, 0.125, 1) == (0.0, -0.1)


# ------------------------------------------------------------------ leaving the start
class CountingSweep:
    def __init__(self):
        self.held = []

    def postpone(self, tick):
        self.held.append(tick)


def test_a_brain_short_of_robots_leaves_once_it_has_stayed_so_for_the_hold():
    sim = Simulation(Scenario(approach="hybrid_formation", robots=32, obstacles=0, seed=1,
                              field_width=8.0, field_height=8.0, max_ticks=1))
    app = sim.approach
    state = {"assembled": False, "short": True}
    app.sons.assembled = lambda u: state["assembled"]
    app.sons.short_of_robots = lambda u: state["short"]
    sweep, t0 = CountingSweep(), app.warmup_ticks
    app._hold_start(0, sweep, t0)
    assert sweep.held == [t0] and app.left_at is None  # not assembled: it waits
    state["assembled"] = True
    for t in range(t0 + 1, t0 + 1 + SHORT_HOLD):
        app._hold_start(0, sweep, t)
    assert app.left_at is None and len(sweep.held) == 1 + SHORT_HOLD
    state["assembled"] = False  # a robot turned up on its way: the run starts again
    app._hold_start(0, sweep, t0 + 1 + SHORT_HOLD)
    state["assembled"] = True
    for t in range(t0 + 2 + SHORT_HOLD, t0 + 2 + 2 * SHORT_HOLD):
        app._hold_start(0, sweep, t)
    assert app.left_at is None
    app._hold_start(0, sweep, t0 + 2 + 2 * SHORT_HOLD)
    assert app.left_at == t0 + 2 + 2 * SHORT_HOLD


def test_a_full_tree_leaves_the_start_at_once():
    sim = Simulation(Scenario(approach="hybrid_formation", robots=32, obstacles=0, seed=1,
                              field_width=8.0, field_height=8.0, max_ticks=1))
    app = sim.approach
    app.sons.assembled = lambda u: True
    app.sons.short_of_robots = lambda u: False
    sweep = CountingSweep()
    app._hold_start(0, sweep, app.warmup_ticks)
    assert sweep.held == [] and app.left_at == app.warmup_ticks


def _detour_waypoint(inside):
    """The point UAV u0 drives a robot to when that robot is far along the line from its
    slot and the rearmost rank lies 0.9 m behind the UAV (so that the waypoint one pitch
    behind it lies outside the view)."""
    sim = Simulation(Scenario(approach="hybrid_formation", robots=32, obstacles=0, seed=1,
                              field_width=8.0, field_height=8.0, max_ticks=1,
                              options={"detour_inside": inside}))
    sim.run()
    app = sim.approach
    node, sons = app.unodes[0], app.sons
    st = sons.uav[node]
    key, (_, (sx, sy)) = max(((k, v) for k, v in sons.slots(node).items() if v[0] == ROBOT),
                             key=lambda kv: abs(kv[1][1][1]))
    st.children.clear()
    st.holder.clear()
    holding(sons, node, {"r0": (key, (sx, -sy, 0.0))})
    sons.seen[node] = {"r0": (sx, -sy, 0.0)}
    app._ranks_x = lambda table: (-0.9, 0.0)
    got = []
    driver = app.driver_of[0]
    real = driver.drive_lists

    def spy(px, rel, slot, direction, nudges):
        got.extend(slot)
        return real(px, rel, slot, direction, nudges)

    driver.drive_lists = spy
    app._drive_children(0, 2)
    mpp = app.mpp_of[0]
    hx, hy, disc = app.cameras[0].footprint(float(sim.world.uavs.z[0]))
    return (got[0][0] * mpp, got[0][1] * mpp), sy, (hx, hy, disc)


def test_a_detour_behind_the_line_runs_inside_the_view_beyond_the_study_field():
    (x, y), sy, (hx, hy, disc) = _detour_waypoint(None)
    box = (hx - TAG_MARGIN - RECRUIT_MARGIN, hy - TAG_MARGIN - RECRUIT_MARGIN,
           disc - TAG_MARGIN - RECRUIT_MARGIN)
    assert abs(view_margin(x, y, box)) < 1e-9  # moved onto the edge of the box
    (x, y), _, _ = _detour_waypoint(False)
    assert math.isclose(x, -0.9 - 0.25) and math.isclose(y, sy)  # one pitch behind the rank
    assert view_margin(x, y, (hx, hy, disc)) < 0  # outside the view


def _acked(frames, view):
    """UAV u0 hears r0's ack after the sightings ``frames`` (oldest first)."""
    from commsim.network.network import Message
    net = FakeNet()
    s = SoNS(net, ["u0"], ["r0"], line_gene(4))
    if view:
        s.view["u0"] = (1.136, 0.846, 1.004)
    for tick, frame in enumerate(frames, 1):
        s.sense(tick, {"u0": frame})
    s._read("u0", [Message("r0", "u0", "ack", None, 16, len(frames))])
    return s, net


def test_a_robot_that_acks_is_placed_where_the_uav_last_saw_it():
    seen = {"r0": (-0.9, 0.5, 0.2)}
    for frames, lost in [([{}, {}, seen], 0), ([{}, seen, {}], 0), ([seen, {}, {}], 1)]:
        s, net = _acked(frames, view=True)
        ch = s.uav["u0"].children["r0"]
        assert ch.pose == seen["r0"] and ch.lost == lost
        assert ("u0", "r0", "brain", s.uav["u0"].brain) in net.sent


def test_a_robot_that_acks_unseen_is_given_up_by_a_uav_that_keeps_hidden_robots():
    s, net = _acked([{"r0": (0.0, 0.1, 0.0)}, {}, {}, {}], view=True)
    assert "r0" not in s.uav["u0"].children
    assert net.sent == [("u0", "r0", "lost_dismiss", None)]
    # without a view it is taken at the UAV's own place, as the original does
    s, net = _acked([{"r0": (0.0, 0.1, 0.0)}, {}, {}, {}], view=False)
    assert s.uav["u0"].children["r0"].pose == (0.0, 0.0, 0.0)

