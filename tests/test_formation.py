"""The shared formation machinery: slot geometry, VNS mapping, rules, drive, brain sweep."""

import math

import numpy as np
import pytest

from commsim import Scenario
from commsim.behaviors.formation.brain import (
    FRONT_WINDOW_CENTRALIZED,
    REAR_WINDOW_CENTRALIZED,
    BrainSweep,
    border_seen,
    brain_start,
    led_lines,
    led_u,
    shift_ticks,
    sweep_for,
)
from commsim.behaviors.formation.drive import SlotDriver
from commsim.behaviors.formation.reflection import FormationBoundary
from commsim.behaviors.formation.robot import (
    AVOID2_WHEELS,
    NORMAL_WHEELS,
    FormationRules,
    Orders,
    parse_orders,
    vns_move,
)
from commsim.behaviors.formation.slots import (
    CENTRALIZED_SLOTS_PX_8,
    assign_by_columns,
    assign_nearest_first,
    formation_slots_px,
    formation_width,
    lane_centres,
    line_abreast_px,
    rank_sizes,
    slot_world,
    start_box,
)
from commsim.engine.simulation import Simulation
from commsim.network.network import Message
from commsim.physics.camera import HIGH_CAMERA
from commsim.physics.field import Field

MPP = HIGH_CAMERA.metres_per_pixel(3.0)
YAW = math.pi / 2
FIELD = Field()


def columns(xs, fld=FIELD):
    return sorted(fld.cells(np.asarray(xs), np.zeros(len(xs)))[1].tolist())


# ------------------------------------------------------------------------ slot geometry
def test_metres_per_pixel_of_the_centralized_uav():
    assert MPP == pytest.approx(0.014845)


def test_centralized_slot_table_world_offsets():
    xy = slot_world(1.0, -2.08, YAW, np.array(CENTRALIZED_SLOTS_PX_8), MPP)
    expected = [0.8664, 1.1336, 0.6289, 1.3711, 0.3765, 1.6235, 0.1093, 1.8907]
    assert xy[:, 0] == pytest.approx(expected, abs=1e-4)
    assert xy[:, 1] == pytest.approx(-2.08)


@pytest.mark.parametrize("n, lanes", [(4, 4), (8, 2), (16, 1)])
def test_one_robot_per_column_over_all_lanes(n, lanes):
    fld = Field()
    centres = lane_centres(n, fld)
    assert len(centres) == lanes
    slots = line_abreast_px(n, fld.width, MPP)
    cols = []
    for x in centres:
        lane_cols = columns(slot_world(x, 0.0, YAW, slots, MPP)[:, 0])
        assert len(set(lane_cols)) == n  # one robot per column within a lane
        cols += lane_cols
    assert sorted(cols) == list(range(16))  # and every column exactly once


def test_eight_robots_first_lane_is_the_east_half():
    x = slot_world(1.0, 0.0, YAW, line_abreast_px(8, 4.0, MPP), MPP)[:, 0]
    assert columns(x) == list(range(8, 16))


def test_generic_geometry_numbers():
    assert formation_width(4, 4.0) == 1.0
    assert formation_width(100, 4.0) == 4.0
    assert lane_centres(8, Field(8.0, 8.0)).tolist() == [3.0, 1.0, -1.0, -3.0]
    assert shift_ticks(2.0) == 714
    assert brain_start(Field(), lane_centres(8, Field())) == (1.0, -2.08)
    assert start_box(Field(), 1.0, 2.0, (0.5, 0.0)) == pytest.approx((0.1, 1.9, -2.5, -2.0))


def test_gene_order_alternates_from_the_inside_out():
    px = line_abreast_px(6, 4.0, 0.01)
    assert np.abs(px).tolist() == sorted(np.abs(px).tolist())
    assert px[0] > 0 > px[1]


def test_assign_nearest_first_in_branch_order():
    slots = np.array([[0.0, 0.0], [0.1, 0.0], [0.2, 0.0]])
    robots = np.array([[0.19, 0.0], [0.05, 0.0], [0.01, 0.0]])
    # slot 0 takes robot 2 (nearest), slot 1 then robot 1, slot 2 robot 0
    assert assign_nearest_first(slots, robots) == {0: 2, 1: 1, 2: 0}


@pytest.mark.parametrize("n, side, sizes", [
    (512, 32.0, [128, 128, 128, 128]), (64, 11.5, [46, 18]), (128, 16.0, [64, 64]),
    (256, 22.75, [91, 91, 74]), (32, 8.0, [32]), (17, 4.0, [16, 1])])
def test_multi_rank_slots_cover_every_column_once_per_rank(n, side, sizes):
    """A line that does not fit the field becomes ranks one cell apart (bottleneck fields)."""
    fld = Field(side, side)
    assert rank_sizes(n, side) == sizes
    lanes = lane_centres(n, fld)
    assert len(lanes) == 1 and lanes[0] == 0.0  # as wide as the field: a single pass
    mpp = HIGH_CAMERA.metres_per_pixel(3.0 * side / 4.0)
    px = formation_slots_px(n, side, mpp)
    assert px.shape == (n, 2)
    xy = slot_world(0.0, 0.0, YAW, px[:, 1], mpp, slots_bx_px=px[:, 0])
    # ranks one cell apart behind the brain (south: body -x is south at yaw 90 deg)
    ranks = sorted(set(np.round(xy[:, 1], 9).tolist()), reverse=True)
    assert ranks == pytest.approx([-0.25 * r for r in range(len(sizes))])
    ncols = fld.shape[1]
    for r, (y, m) in enumerate(zip(ranks, sizes, strict=True)):
        in_rank = np.isclose(xy[:, 1], y)
        cols = columns(xy[in_rank, 0], fld)
        assert len(cols) == m and len(set(cols)) == m  # one robot per column
        if m == sizes[0]:
            assert cols == list(range(ncols))  # a full rank: every column exactly once
        if r == 0:
            assert np.flatnonzero(in_rank).tolist() == list(range(m))  # front rank first


def test_partial_rank_spreads_over_the_field():
    px = formation_slots_px(64, 11.5, 0.01)
    rear = np.sort(px[46:, 1]) * 0.01
    gaps = np.diff(rear)
    assert gaps.min() >= 0.5 and gaps.max() <= 0.75  # 18 of 46 columns, evenly spread


def test_single_rank_slots_keep_the_gene_table():
    px = formation_slots_px(8, 4.0, MPP)
    assert px[:, 0].tolist() == [0.0] * 8
    assert px[:, 1].tolist() == list(CENTRALIZED_SLOTS_PX_8)
    assert px[:, 1].tolist() == line_abreast_px(8, 4.0, MPP).tolist()
    assert formation_slots_px(16, 4.0, MPP)[:, 1].tolist() == \
        line_abreast_px(16, 4.0, MPP).tolist()


def test_assign_by_columns_keeps_lateral_order():
    rng = np.random.default_rng(3)
    slots = formation_slots_px(64, 11.5, 0.01)
    robots = np.column_stack([rng.uniform(-80, -20, 64), rng.uniform(-570, 570, 64)])
    picks = assign_by_columns(slots, robots)
    assert sorted(picks) == list(range(64))
    # order preserving: a robot further along body +y never gets a slot further along -y
    by_robot_y = np.argsort(robots[:, 1])
    slot_y = slots[np.array(picks)[by_robot_y], 1]
    assert (np.diff(slot_y) >= 0).all()
    # within a column the front rank goes to the robot furthest along body +x
    for y in set(slots[:, 1].tolist()):
        ks = [k for k in range(64) if slots[picks[k], 1] == y]
        if len(ks) == 2:
            front, rear = sorted(ks, key=lambda k: -slots[picks[k], 0])
            assert robots[front, 0] > robots[rear, 0]


# ------------------------------------------------------------------------ VNS mapping
@pytest.mark.parametrize("deg, wheels", [
    (0, (10.0, 10.0)), (10, (10.0, 10.0)), (30, (4.3, 10.0)), (70, (-10.0, 10.0)),
    (90, (-10.0, 10.0)), (-30, (10.0, 4.3))])
def test_vns_mapping_table(deg, wheels):
    th = math.radians(deg)
    left, right, behind = vns_move(math.cos(th), math.sin(th))
    assert (round(left, 1), round(right, 1)) == wheels
    assert not behind


def test_vns_mapping_left_wheel_stops_near_38_degrees():
    assert vns_move(math.cos(math.radians(37)), math.sin(math.radians(37)))[0] > 0
    assert vns_move(math.cos(math.radians(39)), math.sin(math.radians(39)))[0] <= 0


def test_vns_target_behind_beyond_about_135_degrees():
    for deg in (145, 180, -150):
        th = math.radians(deg)
        assert vns_move(math.cos(th), math.sin(th))[2]
    assert not vns_move(math.cos(math.radians(120)), math.sin(math.radians(120)))[2]


def test_vns_random_walk_scale():
    assert vns_move(0.5, 0.0, 20.0, 7.0)[:2] == (7.0, 7.0)


# ------------------------------------------------------------------------ robot rules
def prox(*sensors, value=0.975):
    p = [0.0] * 12
    for s in sensors:
        p[s - 1] = value
    return p


def rules():
    return FormationRules(1, np.random.default_rng(0))


@pytest.mark.parametrize("sensor, wheels, flag", [
    (12, (-7.0, 10.0), 1), (2, (10.0, -7.0), 0), (3, (7.0, -1.0), 0), (11, (-1.0, 7.0), 1)])
def test_normal_rules(sensor, wheels, flag):
    r = rules()
    got = r.command(0, 2000, prox(sensor), Orders(drive=(1.0, 0.0)))
    assert got == pytest.approx(wheels) and r.flag_turn[0] == flag


def test_normal_rule_priority_12_over_2():
    assert rules().command(0, 2000, prox(2, 12), Orders()) == pytest.approx((-7.0, 10.0))


def test_count_flag_wraps_then_drifts():
    r = rules()
    cmds = [r.command(0, 2000 + t, prox(4), Orders()) for t in range(12)]
    assert cmds[0] == pytest.approx((4.5, 10.0))  # fresh contact: arc around
    assert cmds[9] == pytest.approx((4.5, 10.0))
    assert cmds[10] == pytest.approx((8.1, 6.9))  # countFlag used up: slight drift away
    # still firing: no fresh contact, so no new countFlag
    assert r.command(0, 2020, prox(4), Orders()) == pytest.approx((8.1, 6.9))
    # 31 quiet ticks later the contact is fresh again
    assert r.command(0, 2052, prox(4), Orders()) == pytest.approx((4.5, 10.0))


def test_sensor_11_within_a_centimetre_spins():
    r = rules()
    assert r.command(0, 2000, prox(11, value=0.995), Orders()) == pytest.approx((-10.0, 10.0))


def test_avoid2_mode_and_front_reuse():
    r = rules()
    assert r.command(0, 2000, prox(4), Orders(avoid2=True)) == AVOID2_WHEELS["s4"]
    assert r.command(0, 2001, prox(1), Orders(avoid2=True)) == AVOID2_WHEELS["s4"]
    # "normal" wins over avoid2
    assert r.command(0, 2002, prox(2), Orders(avoid2=True, normal=True)) == pytest.approx(
        (10.0, -7.0))


def test_avoid_spins_away_only_when_the_front_senses_something():
    r = rules()
    assert r.command(0, 2000, prox(12), Orders(avoid=True)) == (-10.0, 10.0)
    assert r.command(0, 2001, prox(1), Orders(avoid=True)) == (0.0, 0.0)
    assert r.command(0, 2002, prox(), Orders(drive=(1.0, 0.0), avoid=True)) == (10.0, 10.0)


def test_nudges_and_their_hold():
    r = rules()
    o = Orders(drive=(1.0, 0.0), adjust_left=True)
    got = [r.command(0, 2000 + t, prox(), o) for t in range(6)]
    assert got == [(3.0, 10.0), (10.0, 10.0), (10.0, 10.0), (10.0, 10.0), (10.0, 10.0),
                   (3.0, 10.0)]


def test_target_behind_turn_sequence():
    r = rules()
    behind = Orders(drive=(-1.0, 0.0))
    got = [r.command(0, 2000 + t, prox(), behind) for t in range(8)]
    assert got[0] == (-3.0, 10.0)
    assert got[1:7] == [(-10.0, 10.0)] * 6
    assert got[7] == (-3.0, 10.0)  # still behind: a new turn
    r.flag_turn[0] = 1
    r.turn_start[0] = -10 ** 9
    assert r.command(0, 3000, prox(), behind) == (10.0, -3.0)


@pytest.mark.parametrize("through", [False, True])
def test_turn_through_contact(through):
    """A robot beside another (sensor 4) turning to a target behind it: the original's
    rule drives it on round the other (arc left), the option lets it finish its spin."""
    r = FormationRules(1, np.random.default_rng(0), turn_through_contact=through)
    behind, side = Orders(drive=(-1.0, 0.0)), prox(4)
    got = [r.command(0, 2000 + t, side, behind) for t in range(7)]
    if through:
        assert got == [(-3.0, 10.0)] + [(-10.0, 10.0)] * 6
    else:
        assert got == [NORMAL_WHEELS["s4_wrap"]] * 7  # the obstacle rule every tick
    # the turn over and the target ahead, the obstacle rules override again either way
    assert r.command(0, 2010, side, Orders(drive=(1.0, 0.0))) == NORMAL_WHEELS["s4_wrap"]
    # the traffic rule's "avoid" still comes first
    r.turn_start[0] = 2020
    assert r.command(0, 2021, prox(12), Orders(drive=(-1.0, 0.0), avoid=True)) == (-10.0, 10.0)


def test_turn_through_contact_during_initialisation():
    r = FormationRules(1, np.random.default_rng(0), turn_through_contact=True)
    assert r.command(0, 500, prox(10), Orders(drive=(-1.0, 0.0))) == (-40.0, 40.0)
    off = FormationRules(1, np.random.default_rng(0))
    assert off.command(0, 500, prox(10), Orders(drive=(-1.0, 0.0))) == NORMAL_WHEELS["s10_wrap"]


@pytest.mark.parametrize("approach", ["hybrid_formation", "centralized_formation"])
def test_turn_through_contact_is_on_beyond_the_study_field(approach):
    small = Simulation(Scenario(approach=approach, robots=8, seed=1))
    large = Simulation(Scenario(approach=approach, robots=32, seed=1, obstacles=400,
                                field_width=8.0, field_height=8.0))
    forced = Simulation(Scenario(approach=approach, robots=8, seed=1,
                                 options={"turn_through_contact": True}))
    assert not small.approach.rules.turn_through_contact
    assert large.approach.rules.turn_through_contact
    assert forced.approach.rules.turn_through_contact


def test_target_behind_during_initialisation():
    assert rules().command(0, 500, prox(), Orders(drive=(-1.0, 0.0))) == (-40.0, 40.0)


def test_missing_drive_decays_the_last_command():
    r = rules()
    r.command(0, 2000, prox(), Orders(drive=(0.6, 0.8)))
    r.command(0, 2001, prox(), Orders())
    assert r.vec[0] == pytest.approx((0.06, 0.08))


def test_parse_orders_keeps_only_the_parent():
    msgs = [Message("u0", "r0", "drive", (1.0, 0.0), 16, 1),
            Message("u1", "r0", "avoid", None, 16, 1),
            Message("u0", "r0", "adjust_left", None, 16, 1),
            Message("u0", "r0", "recruit", None, 16, 1)]
    o = parse_orders(msgs, "u0")
    assert o.drive == (1.0, 0.0) and o.adjust_left and not o.avoid and o.heard
    assert [m.kind for m in o.other] == ["avoid", "recruit"]


# ------------------------------------------------------------------------ parent side
def test_drive_vector_deadband_and_rotation():
    d = SlotDriver()
    slots = np.array([[0.0, 9.0], [0.0, -9.0]])
    px = np.array([[0.0, 8.0], [-10.0, -9.0]])  # first within 2 px; second 10 px behind
    o = d.drive(np.array([0, 1]), px, np.array([0.0, math.pi / 2]), slots, 1, True)
    assert o.vectors[0].tolist() == [0.0, 0.0]
    # the target is along parent +x; the child faces parent +y, so it is to its right
    assert o.vectors[1] == pytest.approx([0.0, -1.0])
    assert o.nudge.tolist() == [0, 0]


def test_adjust_nudges_flip_when_reversed():
    d = SlotDriver()
    slots = np.array([[0.0, 20.0]])
    px = np.array([[0.0, 10.0]])  # slot 10 px towards parent +y
    assert d.drive(np.array([0]), px, np.zeros(1), slots, 1, True).nudge.tolist() == [1]
    assert d.drive(np.array([0]), px, np.zeros(1), slots, -1, True).nudge.tolist() == [-1]
    assert d.drive(np.array([0]), px, np.zeros(1), slots, 1, False).nudge.tolist() == [0]


def test_traffic_rule_follower_gets_avoid():
    d = SlotDriver(traffic_px=5.7)
    robots = np.array([3, 5, 7])
    px = np.array([[0.0, 0.0], [4.0, 1.0], [40.0, 0.0]])
    child = np.array([True, True, True])
    assert d.traffic(robots, px, child, 1) == [(3, 5)]
    assert d.traffic(robots, px, child, -1) == [(5, 3)]
    assert d.traffic(robots, px, np.array([False, True, True]), 1) == []


@pytest.mark.parametrize("seed", range(20))
def test_grid_close_pairs_equal_the_sort_and_sweep(seed):
    from commsim.behaviors.formation.drive import _sweep_pairs, close_pairs

    rng = np.random.default_rng(seed)
    n = int(rng.integers(2, 300))
    spread = float(rng.choice([5.0, 30.0, 300.0]))
    xs, ys = rng.uniform(-spread, spread, n), rng.uniform(-spread, spread, n)
    if seed % 3 == 0:  # ranks: many robots sharing one body x, and ties
        xs = np.round(xs / 20.0) * 20.0
    if seed % 4 == 1:  # coordinates on the cell boundaries
        xs, ys = np.round(xs / 5.7) * 5.7, np.round(ys / 5.7) * 5.7
    xs, ys = xs.tolist(), ys.tolist()
    assert close_pairs(xs, ys, 5.7) == _sweep_pairs(xs, ys, 5.7)


def test_traffic_rule_at_hundreds_of_robots_uses_the_grid_with_the_same_pairs():
    d = SlotDriver(traffic_px=5.7)
    rng = np.random.default_rng(0)
    xy = np.column_stack([np.repeat([0.0, -8.0, -16.0, -24.0], 128), rng.uniform(-9, 9, 512)])
    xy[::7, 0] += rng.uniform(-6, 6, len(xy[::7]))
    child = rng.random(512) < 0.9
    pairs = d.traffic(np.arange(512), xy, child, 1)
    from commsim.behaviors.formation.drive import _sweep_pairs

    expected = [(i, j) for i, j in _sweep_pairs(xy[:, 0].tolist(), xy[:, 1].tolist(), 5.7)
                if child[i]]
    assert pairs == expected and len(pairs) > 0


# ------------------------------------------------------------------------ brain sweep
def run_sweep(n=8, fld=FIELD, ticks=20000):
    sweep, lanes, _ = sweep_for(n, fld, FRONT_WINDOW_CENTRALIZED, REAR_WINDOW_CENTRALIZED)
    x, y = brain_start(fld, lanes)
    leds = led_lines(fld)
    vx = vy = 0.0
    for tick in range(1, ticks):
        x += (math.cos(YAW) * vx - math.sin(YAW) * vy) * 0.04
        y += (math.sin(YAW) * vx + math.cos(YAW) * vy) * 0.04
        vx, vy = sweep.sense(HIGH_CAMERA, x, y, 3.0, YAW, leds, tick)
        if sweep.done:
            return sweep, tick, (x, y)
    raise AssertionError("sweep did not finish")


def test_eight_robot_timeline_reproduces_4101():
    sweep, tick, (x, y) = run_sweep(8)
    assert [d - 1000 for d in sweep.detections] == [1438, 3902]
    assert tick - 1000 == 4101
    assert x == pytest.approx(-1.0, abs=2e-3) and y == pytest.approx(-2.113, abs=1e-3)


def test_sixteen_robots_one_northward_pass():
    sweep, tick, (x, y) = run_sweep(16)
    assert sweep.passes == 1 and tick - 1000 == 1438 + 199
    assert y == pytest.approx(1.944, abs=3e-3)


def test_four_robots_four_passes():
    sweep, tick, (x, _) = run_sweep(4)
    assert sweep.passes == 4 and len(sweep.detections) == 4
    assert sweep.shifts == [357, 357, 357]
    assert x == pytest.approx(-1.5, abs=3e-3)


def test_border_windows_in_world_terms():
    leds = led_lines(Field())
    u = led_u(HIGH_CAMERA, 1.0, 1.945, 3.0, YAW, leds)
    assert border_seen(u, FRONT_WINDOW_CENTRALIZED)
    u = led_u(HIGH_CAMERA, 1.0, 1.94, 3.0, YAW, leds)
    assert not border_seen(u, FRONT_WINDOW_CENTRALIZED)
    u = led_u(HIGH_CAMERA, -1.0, -2.114, 3.0, YAW, leds)
    assert border_seen(u, REAR_WINDOW_CENTRALIZED)


def test_manoeuvre_phases():
    b = BrainSweep([714], FRONT_WINDOW_CENTRALIZED, REAR_WINDOW_CENTRALIZED)
    cmds = [b.command(1000, False, False), b.command(1001, True, False)]
    cmds += [b.command(1001 + t, False, False) for t in range(1, 200)]
    assert cmds[0] == (0.07, 0.0) and set(cmds[1:]) == {(0.0, 0.0)}
    shift = [b.command(1201 + t, False, False) for t in range(714)]
    assert set(shift) == {(0.0, 0.07)}
    hover = [b.command(1915 + t, False, False) for t in range(100)]
    assert set(hover) == {(0.0, 0.0)} and b.just_reversed
    assert b.command(2015, True, True) == (-0.07, 0.0)  # re-arm delay: detections ignored


def test_boundary_south_exception_after_tick_4760():
    sweep, _, _ = run_sweep(8)
    sweep.pass_start_tick = 3452
    fb = FormationBoundary(sweep, lane_centres(8, Field()), 2.0)
    assert fb.south_exempt_x(4760) is None
    assert fb.south_exempt_x(4761) == pytest.approx(0.0, abs=1e-12)


def test_south_exit_rule_last_pass_only_or_every_pass():
    """'last' (the original's loop function) lets only the last southward pass leave the
    field; 'every' also the southward passes that turn north again (4 robots)."""
    from types import SimpleNamespace

    import numpy as np

    from commsim.behaviors.formation.reflection import FormationBoundary, south_exit_every_pass

    lanes = np.array([-1.5, -0.5, 0.5, 1.5])
    # a southward pass (index 1) that is not the last, well past the delay
    sweep = SimpleNamespace(direction=-1, pass_index=1, pass_start_tick=1000, last_pass=False)
    every = FormationBoundary(sweep, lanes, 1.0, every_southward_pass=True)
    last = FormationBoundary(sweep, lanes, 1.0, every_southward_pass=False)
    tick = 1000 + every.delay + 1
    assert every.south_exempt_x(tick) == 0.0 and last.south_exempt_x(tick) is None
    sweep.last_pass = True
    assert last.south_exempt_x(tick) == 0.0
    # 'auto' is the original's rule on the study's 4 m field, the derived one beyond
    assert not south_exit_every_pass("auto", 4.0) and south_exit_every_pass("auto", 8.0)
    assert south_exit_every_pass("every", 4.0) and not south_exit_every_pass("last", 8.0)
