"""Algorithm 2 as a pure step: scripted observations, outcomes, persistence."""

import json
import math
import re

import numpy as np
import pytest

import briq
from briq import (
    Ch4Task,
    LearnerConfig,
    LearnerError,
    Observation,
    ObservationError,
    Snapshot,
    end_episode,
    init_learner,
    step,
)

MAZE = briq.load_arena("maze_ch4")
START = MAZE.insect_start
CFG = LearnerConfig()


def _cfg(**task):
    return LearnerConfig(Ch4Task(**task))


def _obs(t, x, y, h=180.0, robot=(2000.0, 1600.0), spray=None):
    return Observation(t, (x, y, h), robot, spray)


def test_first_observation_chooses_an_action_without_reward():
    learner = init_learner()
    new, d = step(CFG, learner, _obs(0.0, *START), np.random.default_rng(1))
    assert d.reward is None and d.dd is None and d.outcome is None
    # heading 180 -> sector 5; sub-goal 1 at (504.17, 731.25) from (1787.5, 1406.25):
    # direction 180 + atan(675/1283.33) = 207.7 deg -> sector 6. State 8*(5-1) + (6-1) = 37.
    assert (d.heading_sector, d.goal_sector, d.state) == (5, 6, 37)
    assert 0 <= d.action < 8
    assert math.hypot(d.target[0] - START[0], d.target[1] - START[1]) == pytest.approx(230.0)
    assert new.iteration == 1 and learner.iteration == 0  # the input learner is unchanged
    assert new.pending.action == d.action


def test_reward_and_update_use_spray_start_and_the_chosen_sub_goal():
    cfg = LearnerConfig(
        schedules=briq.Schedules(
            briq.Schedule.constant(1.0), briq.Schedule.constant(0.0), briq.Schedule.constant(0.0)
        )
    )
    learner = init_learner(cfg)
    learner, d0 = step(cfg, learner, _obs(0.0, *START), np.random.default_rng(0))
    goal = briq.subgoal(1, MAZE)
    x0, y0 = START[:2]
    # The robot drove to its target, sprayed at t = 4; the insect then walked 30 mm toward the goal.
    ux, uy = goal[0] - x0, goal[1] - y0
    n = math.hypot(ux, uy)
    x1, y1 = x0 + 30 * ux / n, y0 + 30 * uy / n
    spray = Snapshot(4.0, (x0, y0, 180.0), d0.target)
    learner2, d1 = step(
        cfg, learner, _obs(10.0, x1, y1, robot=d0.target, spray=spray), np.random.default_rng(0)
    )
    dd_expected = n - math.hypot(goal[0] - x1, goal[1] - y1)  # 30 mm nearer
    de_expected = math.hypot(d0.target[0] - x0, d0.target[1] - y0) - math.hypot(
        d0.target[0] - x1, d0.target[1] - y1
    )
    assert d1.dd == pytest.approx(dd_expected) and d1.dd == pytest.approx(30.0)
    assert d1.de == pytest.approx(de_expected)
    assert d1.reward == briq.fuzzy_reward(d1.dd, d1.de)
    # alpha = 1, gamma = 0: Q(s0, a0) becomes the reward exactly; nothing else changes.
    assert learner2.q[d0.state][d0.action] == d1.reward
    assert np.count_nonzero(np.asarray(learner2.q)) == (1 if d1.reward != 0 else 0)


@pytest.mark.parametrize(
    ("where", "outcome", "reason"),
    [((1925.0, 337.5), "success", "goal"), ((10.0, 900.0), "failure", "restricted")],
)
def test_goal_and_restricted_cells_end_the_episode(where, outcome, reason):
    learner, _ = step(CFG, init_learner(), _obs(0.0, *START), np.random.default_rng(0))
    done, d = step(CFG, learner, _obs(10.0, *where), np.random.default_rng(0))
    assert (d.outcome, d.reason, d.action, d.target) == (outcome, reason, None, None)
    assert d.reward is not None  # the last action is still rewarded and learned from
    with pytest.raises(
        LearnerError, match=re.escape(f"episode 0 is over ({outcome}): call end_episode")
    ):
        step(CFG, done, _obs(20.0, *START), np.random.default_rng(0))
    nxt = end_episode(CFG, done, outcome)
    assert (nxt.episode, nxt.iteration, nxt.area, nxt.pending, nxt.outcome) == (1, 0, 1, None, None)
    assert nxt.q is done.q  # the Q-table carries over
    assert briq.alpha(CFG, nxt) == pytest.approx(0.95 - 0.0075)
    assert briq.epsilon(CFG, nxt) == pytest.approx(0.25 - 0.0085)


def test_max_iterations_ends_the_episode_as_failure():
    cfg = _cfg(max_iterations=2)
    learner = init_learner(cfg)
    rng = np.random.default_rng(0)
    learner, d = step(cfg, learner, _obs(0.0, *START), rng)
    learner, d = step(cfg, learner, _obs(10.0, START[0] - 1, START[1]), rng)
    assert d.outcome is None and d.iteration == 2
    learner, d = step(cfg, learner, _obs(20.0, START[0] - 2, START[1]), rng)
    assert (d.outcome, d.reason) == ("failure", "max_iterations")


def test_max_seconds_ends_the_episode_as_failure():
    cfg = _cfg(max_seconds=15.0)
    learner = init_learner(cfg)
    rng = np.random.default_rng(0)
    learner, _ = step(cfg, learner, _obs(100.0, *START), rng)
    learner, d = step(cfg, learner, _obs(110.0, *START), rng)
    assert d.outcome is None
    _, d = step(cfg, learner, _obs(115.0, *START), rng)
    assert (d.outcome, d.reason) == ("failure", "max_seconds")


def test_simple_mode_uses_algorithm_3():
    cfg = _cfg(reward_mode="simple")
    learner, _ = step(cfg, init_learner(cfg), _obs(0.0, *START), np.random.default_rng(0))
    _, d1 = step(cfg, learner, _obs(10.0, START[0] - 40.0, START[1]), np.random.default_rng(0))
    assert d1.reward == briq.simple_reward(d1.dd, d1.de)


@pytest.mark.parametrize(
    ("obs", "message"),
    [
        (_obs(0.0, math.nan, 100.0), "insect.x must be a finite number, got nan"),
        (_obs(0.0, 100.0, 100.0, h=math.inf), "insect.heading must be a finite number, got inf"),
        (
            _obs(0.0, 2300.0, 100.0),
            "insect position (2300.0, 100.0) is outside the platform [0, 2200.0] x [0, 1800.0] mm",
        ),
        (
            _obs(0.0, 100.0, 100.0, robot=(100.0, -5.0)),
            "robot position (100.0, -5.0) is outside the platform",
        ),
    ],
)
def test_bad_observations_are_refused_and_change_nothing(obs, message):
    learner = init_learner()
    with pytest.raises(ObservationError, match=re.escape(message)):
        step(CFG, learner, obs, np.random.default_rng(0))
    assert learner.iteration == 0 and not np.any(learner.q)


def test_time_must_not_go_backwards():
    learner, _ = step(CFG, init_learner(), _obs(10.0, *START), np.random.default_rng(0))
    with pytest.raises(ObservationError, match=re.escape("t went backwards: 5.0 after 10.0")):
        step(CFG, learner, _obs(5.0, *START), np.random.default_rng(0))
    bad = _obs(20.0, *START, spray=Snapshot(25.0, START, (1.0, 1.0)))
    with pytest.raises(ObservationError, match=re.escape("spray_start.t must lie between")):
        step(CFG, learner, bad, np.random.default_rng(0))


def test_state_round_trips_through_json():
    learner = init_learner()
    rng = np.random.default_rng(3)
    learner, _ = step(CFG, learner, _obs(0.0, *START), rng)
    learner, _ = step(CFG, learner, _obs(10.0, START[0] - 30, START[1]), rng)
    d = json.loads(json.dumps(briq.learner_to_dict(learner, CFG), allow_nan=False))
    back = briq.learner_from_dict(d, CFG)
    assert briq.learner_to_dict(back, CFG) == briq.learner_to_dict(learner, CFG)
    assert np.array_equal(back.q, learner.q) and not back.q.flags.writeable
    a, da = step(CFG, learner, _obs(20.0, START[0] - 60, START[1]), np.random.default_rng(9))
    b, db = step(CFG, back, _obs(20.0, START[0] - 60, START[1]), np.random.default_rng(9))
    assert da == db
    assert briq.learner_to_dict(a, CFG) == briq.learner_to_dict(b, CFG)


def test_loading_a_bad_state_names_every_problem():
    d = briq.learner_to_dict(init_learner(), CFG)
    d["q"][5][3] = float("nan")
    d["episode"] = -1
    d["mode"] = "simple"
    with pytest.raises(LearnerError) as info:
        briq.learner_from_dict(d, LearnerConfig())
    msg = str(info.value)
    assert "state was written for reward mode 'simple', not 'fuzzy'" in msg
    assert "q[5][3] must be finite, got nan" in msg
    assert "episode must be a non-negative integer, got -1" in msg
    with pytest.raises(LearnerError, match=re.escape("schema must be 'briq.learner/1', got 'v0'")):
        briq.learner_from_dict({**d, "schema": "v0"}, LearnerConfig())
    d = briq.learner_to_dict(init_learner(), CFG)
    d["q"] = [[0.0] * 8] * 63
    with pytest.raises(LearnerError, match=re.escape("q must be 64 x 8, got shape (63, 8)")):
        briq.learner_from_dict(d, LearnerConfig())


def test_bad_config_is_refused():
    with pytest.raises(
        LearnerError, match=re.escape("reward_mode must be one of fuzzy, simple, got 'best'")
    ):
        init_learner(_cfg(reward_mode="best"))
    with pytest.raises(
        LearnerError, match=re.escape("max_iterations must be a positive integer or None, got 0")
    ):
        init_learner(_cfg(max_iterations=0))


def test_state_of_another_arena_is_refused():
    d = briq.learner_to_dict(init_learner(), CFG)
    other = briq.arena_from_dict(
        {
            "name": "tiny",
            "size_mm": [100.0, 100.0],
            "grid": [2, 2],
            "start_area": 1,
            "goal": [{"x": [1, 1], "y": [1, 1]}],
            "subgoals": [{"area": 1, "x": 75.0, "y": 75.0}],
            "insect_start": [25.0, 25.0, 0.0],
            "robot_start": [10.0, 10.0, 0.0],
        }
    )
    with pytest.raises(
        LearnerError, match=re.escape("state was written for arena 'maze_ch4', not 'tiny'")
    ):
        briq.learner_from_dict(d, _cfg(arena=other))


def test_a_robot_heading_must_be_finite_when_given():
    obs = Observation(0.0, START, (2000.0, 1600.0), None, math.inf)
    with pytest.raises(
        ObservationError,
        match=re.escape("robot.heading must be a finite number or absent, got inf"),
    ):
        step(CFG, init_learner(), obs, np.random.default_rng(0))
