import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from behaviors.placement import scatter
from commsim.field import Field
from commsim.kinematics import DT, ROBOT_RADIUS, body_velocity
from commsim.obstacles import Layout, generate_layout
from commsim.world import GroundRobots, World


def world_with(pos, yaw, layout=None, wheels=None):
    layout = layout or Layout(np.zeros((0, 2)), np.zeros(0))
    r = GroundRobots(pos=np.array(pos, float), yaw=np.array(yaw, float))
    if wheels is not None:
        r.wheels[:] = wheels
    return World(Field(), layout, r)


def test_body_velocity_table():
    assert body_velocity(7, 7) == (0.07, 0.0)
    v, w = body_velocity(-7, 7)
    assert v == 0 and math.isclose(w, 4.6667, rel_tol=1e-4)
    v, w = body_velocity(-4.5, 7)
    assert math.isclose(v, 0.0125) and math.isclose(w, 3.8333, rel_tol=1e-4)


def test_straight_line_at_7_cm_per_second():
    w = world_with([[0.0, 0.0]], [math.pi / 4], wheels=(7, 7))
    for _ in range(25):
        w.move()
    d = np.hypot(*w.robots.pos[0])
    assert math.isclose(d, 0.07, rel_tol=1e-12)
    assert math.isclose(w.robots.pos[0, 0], w.robots.pos[0, 1])


def test_spin_in_place_rate():
    w = world_with([[0.5, 0.5]], [0.0], wheels=(-7, 7))
    w.move()
    assert np.allclose(w.robots.pos[0], [0.5, 0.5])
    assert math.isclose(w.robots.yaw[0], 14 * 0.01 / 0.03 * DT)  # 10.7 deg per tick


def test_arc_is_exact():
    # pivot about the left wheel: (0, 7) -> v = 0.035, w = 7/3, radius 0.015
    w = world_with([[0.0, 0.0]], [0.0], wheels=(0, 7))
    n = 100
    for _ in range(n):
        w.move()
    th = 7 / 3 * DT * n
    r = 0.035 / (7 / 3)
    expect = (r * math.sin(th), r * (1 - math.cos(th)))
    assert np.allclose(w.robots.pos[0], expect, atol=1e-12)


def test_failed_robot_is_pinned_and_pushes_nobody_through():
    w = world_with([[0.0, 0.0], [0.06, 0.0]], [0.0, math.pi], wheels=[(7, 7), (7, 7)])
    w.robots.failed[1] = True
    for _ in range(50):
        w.move()
    assert np.allclose(w.robots.pos[1], [0.06, 0.0])
    assert np.hypot(*(w.robots.pos[0] - w.robots.pos[1])) >= 2 * ROBOT_RADIUS - 1e-9


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 10_000), n=st.integers(2, 70), steps=st.integers(1, 80))
def test_no_penetration_property(seed, n, steps):
    """Robots driven with random commands through a dense generated layout never
    penetrate a box or each other beyond 1 mm (brute-force and grid paths both)."""
    rng = np.random.default_rng(seed)
    layout = generate_layout(60, rng, half_w=1.0, half_h=1.0)
    robots = scatter(n, rng, (-1.0, 1.0, -1.0, 1.0), layout.xy, 0.06, 0.06, centre_disc=False)
    w = World(Field(2.0, 2.0), layout, robots)
    w.robots.failed[:] = rng.random(n) < 0.1
    for _ in range(steps):
        w.robots.wheels[:] = rng.uniform(-10, 10, (n, 2))
        w.move()
        assert w.max_penetration < 1e-3
        live = ~w.robots.failed
        d = np.hypot(*(w.robots.pos[:, None, :] - w.robots.pos[None, :, :]).transpose(2, 0, 1))
        d[np.diag_indices(n)] = np.inf
        both_frozen = ~live[:, None] & ~live[None, :]
        assert np.all(d[~both_frozen] > 2 * ROBOT_RADIUS - 1e-3)


def test_yaw_rate_step_limits_yaw_acceleration():
    """With a yaw-rate step of 1 rad/s per tick, a spin command ramps up, and reversing a
    spin takes as many ticks as the change divided by the step; None keeps it instant."""
    w = world_with([[0.0, 0.0]], [0.0], wheels=(-7, 7))
    w.yaw_rate_step = 1.0
    yaws = []
    for _ in range(6):
        w.move()
        yaws.append(w.robots.yaw[0])
    assert np.allclose(np.diff(np.r_[0.0, yaws]), np.array([1, 2, 3, 4, 4.6667, 4.6667]) * DT,
                       atol=1e-4)
    w.robots.wheels[:] = (7, -7)
    steps = 0
    while w.robots.omega[0] > -14 * 0.01 / 0.03 + 1e-9:
        w.move()
        steps += 1
    assert steps == 10  # from +4.667 to -4.667 rad/s in steps of 1
    fast = world_with([[0.0, 0.0]], [0.0], wheels=(-7, 7))
    fast.move()
    assert np.isclose(fast.robots.yaw[0], 14 * 0.01 / 0.03 * DT)
