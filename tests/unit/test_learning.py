"""Learning, honestly: the chapter-4 learner in a tiny deterministic world on issue #12's
hand-placed maze_ch4 (tests.worlds.HAND_MAZE: these measurements are that maze's).

The world (tests/worlds.py): the robot sprays at its action point, 230 mm from the
insect (kept on the platform), and the insect always steps 30 mm toward that point,
through walls (the world has none; only the cells end episodes). The best action is
then the sector of the direction to the sub-goal; nothing tells the learner so.
Measured on seeds 1-5, 40 episodes, max_iterations = 80 (the straight way from the
start via the sub-goals to the goal takes about 58 steps): successes in the first
10 episodes 0, 0, 0, 0, 0; in the last 10: 10, 10, 10, 3, 6; successful episodes
shorten from ~78 to ~67 steps.
"""

import math

import numpy as np
import pytest

import briq
from briq.geometry.maze import maze_ch4
from tests.worlds import HAND_MAZE, train

SEEDS = (1, 2, 3, 4, 5)


@pytest.fixture(scope="module")
def runs():
    cfg = briq.LearnerConfig(briq.Ch4Task(arena=maze_ch4(HAND_MAZE), max_iterations=80))
    return {seed: train(cfg, 40, seed) for seed in SEEDS}


def test_first_episodes_mostly_fail_last_episodes_mostly_succeed(runs):
    first = [sum(o == "success" for o, _ in res[:10]) for _, res in runs.values()]
    last = [sum(o == "success" for o, _ in res[-10:]) for _, res in runs.values()]
    assert first == [0, 0, 0, 0, 0]
    assert last == [10, 10, 10, 3, 6]
    assert all(f <= 1 for f in first)
    assert np.mean(last) >= 6


def test_successful_episodes_get_shorter(runs):
    compared = 0
    for _, res in runs.values():
        early = [i for o, i in res[:20] if o == "success"]
        late = [i for o, i in res[-10:] if o == "success"]
        assert late
        if early:  # seeds 2 and 3 succeed early (module docstring)
            compared += 1
            assert np.mean(late) < np.mean(early)
    assert compared >= 2


def test_greedy_action_at_the_start_points_toward_the_sub_goal(runs):
    arena = maze_ch4(HAND_MAZE)
    x, y, heading = arena.insect_start
    goal_dir = briq.direction_deg((x, y), briq.subgoal(1, arena))
    s = briq.state_index(briq.sector8(heading), briq.sector8(goal_dir))
    diffs = []
    for learner, _ in runs.values():
        a = int(np.argmax(np.asarray(learner.q)[s]))
        diffs.append(abs((45.0 * a - goal_dir + 180.0) % 360.0 - 180.0))
    # Measured: 10.1, 145.1, 34.9, 34.9, 10.1 degrees (seed 2 starts a way round).
    assert sum(d < 45.0 for d in diffs) >= 4, diffs


def test_greedy_actions_of_visited_states_point_toward_their_sub_goal(runs):
    # In a visited state (h, g) the goal lies within sector g, so the best action is
    # sector g itself (action g - 1) or a neighbour: within 45 degrees of the sector centre.
    shares = []
    for learner, _ in runs.values():
        visited = np.flatnonzero(np.abs(np.asarray(learner.q)).sum(axis=1) > 0.5)
        assert visited.size >= 8
        good = 0
        for s in visited:
            g = s % 8 + 1
            a = int(np.argmax(np.asarray(learner.q)[s]))
            good += abs((45.0 * a - 45.0 * (g - 1) + 180.0) % 360.0 - 180.0) <= 45.0
        shares.append(good / visited.size)
        assert math.isfinite(float(np.asarray(learner.q).sum()))
    # Measured: 0.82, 0.77, 0.91, 0.74, 0.91.
    assert np.mean(shares) >= 0.8 and min(shares) >= 0.7, shares
