"""Learning, honestly: the chapter-4 learner in a tiny deterministic world on maze_ch4.

The world (tests/worlds.py): the robot sprays at its action point, 230 mm from the
insect (kept on the platform), and the insect always steps 30 mm toward that point,
through walls (the world has none; only the cells end episodes). The best action is
then the sector of the direction to the sub-goal; nothing tells the learner so.
Measured on seeds 1-5, 40 episodes, max_iterations = 160 (the straight way from
start via the sub-goals to the goal takes about 95 steps): successes in the first 10
episodes 2, 1, 3, 1, 3; in the last 10: 9, 8, 5, 0, 8 (seed 4 settles on a way into
the restricted band and does not leave it in 40 episodes); successful episodes
shorten from ~120 to ~95 steps.
"""

import math

import numpy as np
import pytest

import briq
from tests.worlds import train

SEEDS = (1, 2, 3, 4, 5)


@pytest.fixture(scope="module")
def runs():
    cfg = briq.LearnerConfig(briq.Ch4Task(max_iterations=160))
    return {seed: train(cfg, 40, seed) for seed in SEEDS}


def test_first_episodes_mostly_fail_last_episodes_mostly_succeed(runs):
    first = [sum(o == "success" for o, _ in res[:10]) for _, res in runs.values()]
    last = [sum(o == "success" for o, _ in res[-10:]) for _, res in runs.values()]
    assert first == [2, 1, 3, 1, 3]
    assert last == [9, 8, 5, 0, 8]
    assert all(f <= 3 for f in first)
    assert sum(n >= 5 for n in last) == 4 and np.mean(last) > 2 * np.mean(first)


def test_successful_episodes_get_shorter(runs):
    for _, res in runs.values():
        early = [i for o, i in res[:20] if o == "success"]
        late = [i for o, i in res[-10:] if o == "success"]
        assert early
        if late:  # seed 4 has none (module docstring)
            assert np.mean(late) < np.mean(early)


def test_greedy_action_at_the_start_points_toward_the_sub_goal(runs):
    arena = briq.load_arena("maze_ch4")
    x, y, heading = arena.insect_start
    goal_dir = briq.direction_deg((x, y), briq.subgoal(1, arena))
    s = briq.state_index(briq.sector8(heading), briq.sector8(goal_dir))
    diffs = []
    for learner, _ in runs.values():
        a = int(np.argmax(np.asarray(learner.q)[s]))
        diffs.append(abs((45.0 * a - goal_dir + 180.0) % 360.0 - 180.0))
    # Measured: 17.3, 17.3, 72.7, 62.3, 17.3 degrees (seeds 3 and 4 start a way round).
    assert sum(d < 45.0 for d in diffs) >= 3 and max(diffs) < 90.0, diffs


def test_greedy_actions_of_visited_states_point_toward_their_sub_goal(runs):
    # In a visited state (h, g) the goal lies within sector g, so the best action is
    # sector g itself (action g - 1) or a neighbour: within 45 degrees of the sector centre.
    for learner, _ in runs.values():
        visited = np.flatnonzero(np.abs(np.asarray(learner.q)).sum(axis=1) > 0.5)
        assert visited.size >= 8
        good = 0
        for s in visited:
            g = s % 8 + 1
            a = int(np.argmax(np.asarray(learner.q)[s]))
            good += abs((45.0 * a - 45.0 * (g - 1) + 180.0) % 360.0 - 180.0) <= 45.0
        assert good / visited.size >= 0.8, (good, visited.size)
        assert math.isfinite(float(np.asarray(learner.q).sum()))
