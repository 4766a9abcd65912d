"""The simulator's pieces against hand computations (docs/simulator.md)."""

from __future__ import annotations

import itertools
import math
import re
from dataclasses import replace

import numpy as np
import pytest

import briq
from briq import sim, stats
from briq.geometry.maze import maze_ch4
from briq.sim.model import robot_retreat, robot_toward, spray_point
from tests.worlds import HAND_MAZE, HAND_PARAMS

P = HAND_PARAMS
MAZE = maze_ch4(HAND_MAZE)  # the coordinates below are this maze's


def test_concentration_is_the_spread_decayed_gaussian_by_hand():
    # sigma^2 = 15^2 + 2 * 120 * 2 = 705; c = (225 / 705) exp(-30^2 / (2 * 705) - 0.35 * 2)
    puff = sim.Puff(0.0, 0.0, 0.0, 1.0)
    got = sim.concentration((puff,), 30.0, 0.0, 2.0, P.odor)
    assert got == pytest.approx(225 / 705 * math.exp(-900 / 1410 - 0.7), rel=1e-12)
    assert sim.concentration((puff,), 0.0, 0.0, 0.0, P.odor) == pytest.approx(1.0)
    wall = (15.0, -10.0, 15.0, 10.0)
    assert sim.concentration((puff,), 30.0, 0.0, 2.0, P.odor, (wall,)) == 0.0  # behind a wall
    assert sim.concentration((puff,), 0.0, 30.0, 2.0, P.odor, (wall,)) > 0.0  # beside it
    assert sim.concentration((puff,), 0.0, 0.0, -1.0, P.odor) == 0.0  # not yet released
    two = sim.concentration((puff, puff._replace(x=60.0)), 30.0, 0.0, 2.0, P.odor)
    assert two == pytest.approx(2 * got)  # puffs add


def test_antennae_are_ahead_of_the_head_left_and_right():
    ins = sim.Insect(100.0, 100.0, 90.0)
    (lx, ly), (rx, ry) = sim.antennae(ins, P.insect)
    a = math.radians(35.0)
    assert (lx, ly) == pytest.approx((100 - 12 * math.sin(a), 120 + 12 * math.cos(a)))
    assert (rx, ry) == pytest.approx((100 + 12 * math.sin(a), 120 + 12 * math.cos(a)))


def test_response_hazard_by_hand():
    ins = sim.Insect(0.0, 0.0, 0.0, reactivity=2.0, habituation=0.25)
    assert sim.response_hazard(ins, 0.3, P.insect) == pytest.approx(0.7 * 2.0 * 0.75 * 0.3 / 0.6)
    assert sim.response_hazard(ins, 0.001, P.insect) == 0.0  # below c_min


def test_interior_walls_of_the_maze_are_the_maze_wall_and_the_block():
    assert sim.interior_walls(MAZE) == (
        (1375.0, 900.0, 2200.0, 900.0),
        (0.0, 1125.0, 2200 / 3, 1125.0),
        (2200 / 3, 1125.0, 2200 / 3, 1800.0),
    )
    assert sim.interior_walls(briq.load_arena("open_ch3")) == ()


def test_an_insect_walking_into_the_wall_stops_and_turns_along_it():
    rng = np.random.default_rng(0)
    ins = sim.Insect(1500.0, 899.0, 90.0, mode=sim.MODES.index("walk"))
    p = P.__class__(insect=P.insect.__class__(walk_to_rest_per_s=0.0, walk_turn_deg_sqrt_s=0.0))
    out = sim.insect_step(ins, (), MAZE, p, rng)
    assert (out.x, out.y) == (1500.0, 899.0)
    assert out.heading in (0.0, 180.0)
    assert sim.MODES[out.mode] == "wall"


def test_a_following_insect_that_meets_a_wall_follows_the_wall():
    rng = np.random.default_rng(0)
    ins = sim.Insect(1500.0, 895.0, 90.0, mode=sim.MODES.index("follow"), mode_left_s=100.0)
    out = sim.insect_step(ins, (), MAZE, P, rng)
    assert sim.MODES[out.mode] == "wall" and out.y == 895.0


def test_the_insect_does_not_walk_into_the_robot():
    rng = np.random.default_rng(0)
    p = P.__class__(insect=P.insect.__class__(walk_to_rest_per_s=0.0, walk_turn_deg_sqrt_s=0.0))
    ins = sim.Insect(1000.0, 500.0, 0.0, mode=sim.MODES.index("walk"))
    robot = (1000.0 + sim.contact_mm(p) + 1.0, 500.0)  # just out of reach: one step would touch
    assert sim.insect_step(ins, (), MAZE, p, rng, robot=robot)[:2] == (1000.0, 500.0)
    assert sim.insect_step(ins, (), MAZE, p, rng)[:2] != (1000.0, 500.0)


W = sim.interior_walls(MAZE)


def test_robot_drives_straight_when_clear_and_arrives_exactly():
    ins = sim.Insect(500.0, 500.0, 0.0)
    r = sim.Robot(800.0, 500.0, 180.0)
    r = robot_toward(r, (600.0, 500.0), ins, MAZE, P, W, 1.0)
    assert (r.x, r.y) == pytest.approx((700.0, 500.0))  # 100 mm/s for 1 s
    r = robot_toward(r, (600.0, 500.0), ins, MAZE, P, W, 1.0)
    assert (r.x, r.y) == (600.0, 500.0)


def test_robot_goes_round_the_insect_not_through_it():
    ins = sim.Insect(1000.0, 500.0, 0.0)
    r = sim.Robot(1230.0, 500.0, 0.0)
    closest = 230.0
    for _ in range(200):
        r = robot_toward(r, (770.0, 500.0), ins, MAZE, P, W, 0.05)
        closest = min(closest, math.hypot(r.x - 1000.0, r.y - 500.0))
    assert (r.x, r.y) == pytest.approx((770.0, 500.0))
    assert closest > 225.0


def test_robot_drives_round_the_maze_wall_to_a_point_behind_it():
    ins = sim.Insect(1700.0, 600.0, 0.0)
    r = sim.Robot(1800.0, 1200.0, 0.0)  # above the wall; the target is below it
    way = [(r.x, r.y)]
    for _ in range(400):
        r = robot_toward(r, (1900.0, 600.0), ins, MAZE, P, W, 0.2)
        way.append((r.x, r.y))
    assert (r.x, r.y) == (1900.0, 600.0)
    crossings = [a for a, b in itertools.pairwise(way) if (a[1] - 900.0) * (b[1] - 900.0) <= 0]
    assert crossings and all(x < 1375.0 - 37.0 for x, _ in crossings)  # round the wall's end


def test_robot_keeps_its_radius_from_the_platform_edge_and_walls():
    ins = sim.Insect(1000.0, 300.0, 0.0)
    assert sim.reachable_target(ins, (1000.0, -200.0), MAZE, P, W) == (1000.0, 37.0)
    # Behind the maze wall from an insect under it: pulled back toward the insect.
    below = sim.Insect(1800.0, 780.0, 90.0)
    tx, ty = sim.reachable_target(below, (1800.0, 1010.0), MAZE, P, W)
    assert tx == 1800.0 and ty <= 900.0 - 37.0


def test_robot_backs_away_from_a_near_insect_and_not_from_a_far_one():
    ins = sim.Insect(1000.0, 500.0, 0.0)
    near = robot_retreat(sim.Robot(1080.0, 500.0, 0.0), ins, MAZE, P, W, 0.2)
    assert near.x == pytest.approx(1100.0) and near.y == 500.0  # 20 mm at 100 mm/s for 0.2 s
    far = sim.Robot(1200.0, 500.0, 0.0)
    assert robot_retreat(far, ins, MAZE, P, W, 0.2) == far


def test_the_jet_lands_on_the_near_side_of_the_insect_unless_too_far_or_walled():
    ins = sim.Insect(1000.0, 500.0, 0.0)
    assert spray_point(sim.Robot(1230.0, 500.0, 0.0), ins, P, W) == pytest.approx((1030.0, 500.0))
    far = sim.Robot(1600.0, 500.0, 0.0)  # 600 mm: the jet carries 37 + 350 mm
    assert spray_point(far, ins, P, W) == pytest.approx((1600.0 - 387.0, 500.0))
    behind = sim.Insect(1800.0, 800.0, 0.0)
    assert spray_point(sim.Robot(1800.0, 1000.0, 0.0), behind, P, W) == pytest.approx(
        (1800.0, 963.0)
    )  # the wall at y = 900 stops it at the robot's edge


def test_an_iteration_sprays_on_arrival_and_lasts_react_s_after():
    rng = np.random.default_rng(3)
    w = sim.start_world(briq.load_arena("open_ch3"), 1.0)
    i = w.insect
    it = sim.run_action(w, (i.x + 50.0, i.y), briq.load_arena("open_ch3"), P, rng)
    assert it.spray_start is not None and it.stop is None
    assert it.world.insect.t == pytest.approx(it.spray_start.t + P.robot.react_s, abs=P.insect.dt_s)
    assert it.path[0] == (i.x, i.y) and it.path[-1] == (it.world.insect.x, it.world.insect.y)
    assert len(it.world.puffs) == 1 and it.world.puffs[0].t0 == it.spray_start.t


def test_params_from_dict_overrides_and_refuses_unknown_keys():
    p = sim.sim_params_from_dict({"insect": {"follow_speed_mm_s": 10}, "n_insects": 2})
    assert p.insect.follow_speed_mm_s == 10.0 and p.n_insects == 2
    assert p.robot == sim.SimParams().robot
    assert sim.sim_params_from_dict(sim.sim_params_to_dict(p)) == p
    with pytest.raises(sim.SimError, match=re.escape("insect.speed: unknown parameter")):
        sim.sim_params_from_dict({"insect": {"speed": 1}})
    with pytest.raises(
        sim.SimError,
        match=re.escape("robot.speed_mm_s must be a number in [1e-06, 1e+09], got 0.0"),
    ):
        sim.sim_params_from_dict({"robot": {"speed_mm_s": 0}})
    with pytest.raises(sim.SimError, match=re.escape("robot.retreat_mm must be at least")):
        sim.sim_params_from_dict({"robot": {"retreat_mm": 50}})
    with pytest.raises(
        sim.SimError, match=re.escape("swap_unreactive: expected true or false, got 1")
    ):
        sim.sim_params_from_dict({"swap_unreactive": 1})
    with pytest.raises(sim.SimError, match=re.escape("n_insects: expected an integer, got 1.5")):
        sim.sim_params_from_dict({"n_insects": 1.5})


def test_operator_puffs_at_the_head_on_the_subgoal_side():
    p = sim.Pose(0.0, (500.0, 500.0, 90.0), (0.0, 0.0, 0.0))
    rng = np.random.default_rng(0)
    assert sim.operator_action(p, (1500.0, 500.0), rng) == 1  # goal at 0°: the head side's 45°
    p0 = p._replace(insect=(500.0, 500.0, 0.0))
    assert sim.operator_action(p0, (1500.0, 500.0), rng) == 0
    back = p._replace(insect=(500.0, 500.0, 180.0))
    assert sim.operator_action(back, (1500.0, 500.0), rng) in (3, 5)  # behind: turn it by 45°


def test_days_and_insects_follow_the_tables_blocks():
    assert [sim.insect_of(e, P) for e in range(13)] == [0] * 4 + [1] * 4 + [2] * 4 + [0]
    rng = np.random.default_rng(0)
    c = sim.start_campaign(P, rng)
    c, k, r = sim.enter_episode(c, 0, P, rng)
    c2, k2, r2 = sim.enter_episode(replace(c, habituation=0.5), 1, P, rng)
    assert (k, k2) == (0, 0) and r == r2 and c2.habituation == 0.5  # same day
    c3, _, _ = sim.enter_episode(c2, 4, P, rng)
    assert c3.day == 1 and c3.habituation == 0.0  # a new day: rested
    assert sim.leave_episode(c2, 0.5, P).habituation == pytest.approx(0.5 * math.exp(-600 / 300))


def test_unreactive_days_happen_unless_swapped_and_draw_the_same_numbers():
    ch3 = replace(P, swap_unreactive=False)
    a, b = np.random.default_rng(5), np.random.default_rng(5)
    plain = [sim.day_factor(a, P) for _ in range(2000)]
    raw = [sim.day_factor(b, ch3) for _ in range(2000)]
    low = [r / p for r, p in zip(raw, plain, strict=True)]
    assert set(np.round(low, 12)) == {1.0, 0.01}  # same draws; unswapped days x 0.01
    share = np.mean(np.isclose(low, 0.01))
    assert 0.17 < share < 0.23  # p_unreactive_day = 0.2
    assert a.random() == b.random()  # the streams stay in step


def test_stats_by_hand():
    assert stats.wilson_interval(0, 10)[0] == 0.0
    assert stats.sign_flip_p([1.0, 1.0, 1.0], np.random.default_rng(0)) == pytest.approx(2 / 8)
    assert stats.sign_flip_p([1.0, -1.0], np.random.default_rng(0)) == 1.0
    # scipy.stats.fisher_exact([[16, 16], [6, 26]]) = 0.016861996644296696
    assert stats.fisher_exact_p(16, 32, 6, 32) == pytest.approx(0.016861996644296696, rel=1e-12)
    lo, hi = stats.bootstrap_mean_interval([0.5] * 5, np.random.default_rng(0))
    assert lo == hi == 0.5
