"""Chapter 6's task and hierarchical learner by hand: states, motions, cells, the inner search, the search."""

import math
import re
from dataclasses import replace

import numpy as np
import pytest

from briq.agents.hierarchical import (
    HierConfig,
    behavior_value_sums,
    hier_step,
    init_hier,
    start_cell,
)
from briq.geometry.camera import aim
from briq.rl.qtable import zero_table
from briq.tasks.ch6 import (
    CHOOSE,
    GO_AHEAD,
    LEFT_GO,
    RIGHT_GO,
    TURN_LEFT,
    TURN_RIGHT,
    Act,
    Ch6Error,
    Ch6Observation,
    Ch6Params,
    Search,
    Sighting,
    action_cell,
    action_position,
    behavior_state,
    cell_centre,
    ch6_params_from_dict,
    classify_motion,
    goal_rates,
    inner_search,
    load_ch6_params,
    move,
    search_command,
    search_cycle,
)

P = Ch6Params()


@pytest.mark.parametrize(
    ("heading", "goal_dir", "dist", "state"),
    [
        (0.0, 0.0, 0.0, 1),
        (0.0, 15.0, 49.9, 1),  # the central section is closed: |δ| = 15 is central
        (0.0, 15.0, 50.0, 2),  # near is strict: < near_mm
        (0.0, 15.1, 10.0, 3),
        (0.0, 45.0, 10.0, 3),
        (0.0, 45.1, 10.0, 4),
        (0.0, 90.0, 10.0, 4),
        (0.0, 90.1, 10.0, 5),
        (0.0, 180.0, 10.0, 5),  # straight behind counts to the left
        (0.0, -15.1, 10.0, 6),
        (350.0, 300.0, 10.0, 7),  # δ = -50
        (10.0, 190.1, 10.0, 8),  # δ = -179.9
        (720.0, -350.0, 80.0, 2),  # wrapped: δ = 10
    ],
)
def test_behavior_state_table(heading, goal_dir, dist, state):
    assert behavior_state(heading, goal_dir, dist, P) == state


def test_behavior_state_refuses_a_bad_distance():
    with pytest.raises(
        Ch6Error, match=re.escape("goal_dist must be a finite distance >= 0, got -1.0")
    ):
        behavior_state(0.0, 0.0, -1.0, P)


@pytest.mark.parametrize(
    ("before", "after", "motion"),
    [
        ((0, 0, 0), (30, 0, 0), GO_AHEAD),
        ((0, 0, 0), (30, 10.9, 0), GO_AHEAD),  # 19.97 degrees: within ahead_deg = 20
        ((0, 0, 0), (30, 11.0, 0), LEFT_GO),  # 20.14 degrees
        ((0, 0, 90), (-30, 30, 90), LEFT_GO),  # 45 degrees left of heading 90
        ((0, 0, 0), (10, -25, 300), RIGHT_GO),
        ((0, 0, 0), (-30, 0, 0), None),  # backward
        ((0, 0, 0), (5, 5, 25), TURN_LEFT),
        ((0, 0, 350), (0, 0, 320), TURN_RIGHT),
        ((0, 0, 0), (5, 0, 19.9), None),  # neither went nor turned enough
    ],
)
def test_classify_motion_table(before, after, motion):
    assert classify_motion(before, after, P) == motion


def test_action_cells_and_centres():
    # section width 360 / 7 = 51.43; section 0 is [-25.71, 25.71) around the heading;
    # ranges [70, 110), [110, 150), [150, 190]
    assert action_cell((0.0, 0.0, 0.0), (80.0, 0.0), P) == 0
    assert action_cell((0.0, 0.0, 0.0), (120.0, 0.0), P) == 1
    assert action_cell((0.0, 0.0, 0.0), (190.0, 0.0), P) == 2  # the last range is closed
    assert action_cell((0.0, 0.0, 0.0), (191.0, 0.0), P) is None
    assert action_cell((0.0, 0.0, 0.0), (69.0, 0.0), P) is None
    assert action_cell((0.0, 0.0, 0.0), (80.0, 37.0), P) == 0  # 24.8 degrees: still section 0
    assert action_cell((0.0, 0.0, 0.0), (80.0, 40.0), P) == 3  # 26.6 degrees: section 1
    assert action_cell((0.0, 0.0, 90.0), (-80.0, 0.0), P) == 6  # 90 left of the heading: section 2
    assert action_cell((0.0, 0.0, 0.0), (80.0, -40.0), P) == 18  # -26.6 degrees: section 6
    assert cell_centre(0, P) == (0.0, 90.0)
    assert cell_centre(20, P) == pytest.approx((6 * 360 / 7, 170.0))
    x, y = action_position((100.0, 100.0, 90.0), 1, P)
    assert (x, y) == pytest.approx((100.0, 230.0))
    for c in range(21):
        assert action_cell((7.0, -3.0, 33.0), action_position((7.0, -3.0, 33.0), c, P), P) == c
    with pytest.raises(Ch6Error, match=re.escape("cell must be an integer in [0, 21), got 21")):
        cell_centre(21, P)


def test_move_wraps_sections_and_stops_at_ranges():
    assert move(0, 0) == 1  # up: farther
    assert move(2, 0) == 2  # already the farthest
    assert move(0, 3) == 18  # right of section 0 is section 6
    assert move(19, 2) == 1  # left of section 6 is section 0
    assert move(4, 7) == 0  # down-right from (1, 1)


def test_inner_search_by_hand():
    # A greedy walk (ε = 0) on a table that says: from cell 0 go up, then choose.
    q = np.zeros((21, 9))
    q[0, 0] = 0.5
    q[1, CHOOSE] = 0.8
    p = replace(P, epsilon_action=0.0)
    res = inner_search(q, {}, 0, np.random.default_rng(0), p)
    assert (res.cell, res.walk, res.chose) == (1, (0, 1), True)
    # the updates: Q(0, up) = 0.1 * 0.5 + 0.9 * (0 + 0.85 * 0.8); Q(1, choose) = 0.1 * 0.8 (terminal, r 0)
    assert res.q[0, 0] == pytest.approx(0.05 + 0.9 * 0.85 * 0.8)
    assert res.q[1, CHOOSE] == pytest.approx(0.08)
    assert q[1, CHOOSE] == 0.8  # the argument is unchanged
    # a goal there: choosing it earns 1
    res = inner_search(q, {1: 0.5}, 0, np.random.default_rng(0), p)
    assert res.q[1, CHOOSE] == pytest.approx(0.08 + 0.9)


def test_inner_search_picks_the_best_goal_met():
    q = np.zeros((21, 9))
    q[0, 0] = q[1, 0] = q[2, 1] = 1.0  # up, up, down, up, ...: it never chooses
    p = replace(P, epsilon_action=0.0, sub_steps=4)
    res = inner_search(q, {0: 0.25, 1: 0.75, 2: 0.5, 5: 1.0}, 0, np.random.default_rng(0), p)
    assert res.walk == (0, 1, 2, 1, 2) and not res.chose
    assert res.cell == 1  # cell 5 was never met


def test_goal_rates():
    assert goal_rates([0, 4, 2, 3], [0, 1, 0, 3]) == {1: 0.25, 3: 1.0}


def test_search_schedule():
    cmds = [search_command(k, 10.0, P) for k in range(search_cycle(P) + 1)]
    assert search_cycle(P) == 8 * 4
    headings = [c.heading_deg for c in cmds[:9]]
    assert headings == [10.0, 55.0, 100.0, 145.0, 190.0, 235.0, 280.0, 325.0, 10.0]
    assert [c.elevation_deg for c in cmds[::8]] == [20.0, 35.0, 50.0, 65.0, 20.0]
    with pytest.raises(Ch6Error, match=re.escape("k must be an integer >= 0, got -1")):
        search_command(-1, 0.0, P)


def test_shipped_params_are_the_defaults_and_the_thesis_rates():
    p = load_ch6_params()
    assert p == Ch6Params()
    assert (p.alpha, p.gamma) == (0.9, 0.85)


def test_params_errors_are_all_reported():
    msg = "m_mm: expected a number, got 'x'; nope: unknown parameter (known: "
    with pytest.raises(Ch6Error, match=re.escape(msg)):
        ch6_params_from_dict({"goal": {"m_mm": "x"}, "nope": 1})
    with pytest.raises(
        Ch6Error,
        match=re.escape(
            "section_edges_deg must be positive and strictly increasing, got [15.0, 10.0, 90.0]"
        ),
    ):
        ch6_params_from_dict({"behavior": {"section_edges_deg": [15, 10, 90]}})
    with pytest.raises(Ch6Error, match=re.escape("alpha must be in [0, 1], got 1.5")):
        ch6_params_from_dict({"alpha": 1.5})
    with pytest.raises(Ch6Error, match=re.escape("sub_steps: expected an integer, got 2.5")):
        ch6_params_from_dict({"action": {"sub_steps": 2.5}})


# ----------------------------------------------------------------------------- the agent

TRACK = ((0.0, 0.0), (1000.0, 0.0), (1000.0, 1000.0), (0.0, 1000.0))
CFG = HierConfig(P, TRACK, True)


def seen(robot, insect_xy, contour=None):
    az, el = aim(robot, insect_xy, r1=P.r1_mm, l=P.l_mm, h1=P.h1_mm)
    return Sighting(az, el, contour)


def test_hier_step_acts_then_learns_from_the_outcome():
    rng = np.random.default_rng(5)
    robot = (500.0, 300.0, 90.0)
    st, d = hier_step(
        CFG, init_hier(), Ch6Observation(0.0, robot, seen(robot, (500.0, 400.0))), rng
    )
    assert isinstance(d, Act)
    # no contour, first sighting: the heading is the line of sight (90); the goal is 120 mm toward y = 0
    assert d.insect == pytest.approx((500.0, 400.0, 90.0))
    assert d.goal == pytest.approx((500.0, 280.0))
    assert d.state == 5  # the goal is straight behind
    assert st.pending is not None and st.iterations == 1
    assert math.dist(d.target, (500.0, 400.0)) == pytest.approx(cell_centre(d.cell, P)[1])
    # the insect walks 30 mm in its heading: a "go ahead"
    st2, _ = hier_step(CFG, st, Ch6Observation(9.0, robot, seen(robot, (500.0, 430.0))), rng)
    m, c = d.motion, d.cell
    assert st2.tries[m][c] == 1
    assert st2.successes[m][c] == (1 if m == GO_AHEAD else 0)
    want = 0.9 if m == GO_AHEAD else 0.0
    assert st.q_action[m][c, CHOOSE] * 0.1 + want == pytest.approx(st2.q_action[m][c, CHOOSE])


def test_hier_step_rewards_the_behavior_goal():
    rng = np.random.default_rng(0)
    robot = (500.0, 300.0, 90.0)
    st, d = hier_step(
        CFG, init_hier(), Ch6Observation(0.0, robot, seen(robot, (500.0, 400.0))), rng
    )
    # the insect reaches its goal heading at it: reward 1, terminal
    gx, gy = d.goal
    side = (300.0, 300.0, 0.0)
    st2, _ = hier_step(
        CFG,
        replace(st, insect=(gx, gy + 30.0, 270.0)),
        Ch6Observation(9.0, side, seen(side, (gx, gy + 10.0))),
        rng,
    )
    assert st2.q_behavior[d.state - 1, d.motion] == pytest.approx(0.9)
    assert behavior_value_sums(st2)[d.state - 1] == pytest.approx(0.9)
    assert st2.goal != st.goal  # reached: a new goal was found


def test_hier_step_searches_when_lost_and_drops_the_pending_action():
    rng = np.random.default_rng(0)
    robot = (500.0, 300.0, 90.0)
    st, _ = hier_step(
        CFG, init_hier(), Ch6Observation(0.0, robot, seen(robot, (500.0, 400.0))), rng
    )
    st, d = hier_step(CFG, st, Ch6Observation(9.0, robot, None), rng)
    assert d == Search(search_command(0, 90.0, P), 0) and st.pending is None
    st, d = hier_step(CFG, st, Ch6Observation(10.0, (500.0, 300.0, 135.0), None), rng)
    assert d == Search(search_command(1, 90.0, P), 1)  # counted from the heading when lost
    assert sum(map(sum, st.tries)) == 0
    st, d = hier_step(CFG, st, Ch6Observation(11.0, robot, seen(robot, (500.0, 400.0))), rng)
    assert isinstance(d, Act) and st.lost == 0


def test_start_cell_clamps_into_the_ranges():
    assert start_cell((0.0, 0.0, 0.0), (500.0, 0.0), P) == 2
    assert start_cell((0.0, 0.0, 0.0), (5.0, 0.0), P) == 0
    assert start_cell((0.0, 0.0, 0.0), (0.0, 0.0), P) == 1


def test_hier_config_refuses_bad_parts():
    with pytest.raises(Ch6Error, match=re.escape("near_mm must be < m_mm (120.0), got 130.0")):
        HierConfig(replace(P, near_mm=130.0), TRACK)
    with pytest.raises(ValueError, match=re.escape("a trajectory must be at least 2 points")):
        HierConfig(P, ((0.0, 0.0),))


def test_zero_tables_have_the_spaces_sizes():
    st = init_hier()
    assert st.q_behavior.shape == (8, 5) and all(q.shape == (21, 9) for q in st.q_action)
    assert np.array_equal(st.q_action[0], zero_table(21, 9))


def test_hier_step_is_pure():
    """State in, state out: the argument is unchanged and the same rng draws give the same step."""
    from briq.agents.hierarchical import hier_to_dict

    robot = (500.0, 300.0, 90.0)
    st, _ = hier_step(
        CFG,
        init_hier(),
        Ch6Observation(0.0, robot, seen(robot, (500.0, 400.0))),
        np.random.default_rng(1),
    )
    before = hier_to_dict(st, CFG)
    o = Ch6Observation(9.0, robot, seen(robot, (510.0, 430.0)))
    a = hier_step(CFG, st, o, np.random.default_rng(2))
    b = hier_step(CFG, st, o, np.random.default_rng(2))
    assert hier_to_dict(st, CFG) == before
    assert a[1] == b[1] and hier_to_dict(a[0], CFG) == hier_to_dict(b[0], CFG)
    assert not st.q_behavior.flags.writeable and not a[0].q_action[0].flags.writeable
