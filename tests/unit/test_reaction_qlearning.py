"""Eq. 4.1/4.2, 5.2/5.3, Algorithm 3, eq. 2.5 and the schedules, by hand."""

import math
import re

import numpy as np
import pytest

import briq
from briq import PRESETS, QLearningError, Schedule, distance_changes, q_update, simple_reward


def test_distance_changes_worked_example_chapter_4():
    # Insect from (0, 0) to (30, 40); goal at (300, 400) both times; robot sprayed at (-30, -40).
    # dd = |(0,0)-(300,400)| - |(30,40)-(300,400)| = 500 - 450 = 50
    # de (eq. 4.2, robot start twice) = |(-30,-40)-(0,0)| - |(-30,-40)-(30,40)| = 50 - 100 = -50
    assert distance_changes(
        (0.0, 0.0), (30.0, 40.0), (300.0, 400.0), (300.0, 400.0), (-30.0, -40.0)
    ) == (50.0, -50.0)


def test_distance_changes_worked_example_chapter_5():
    # Same insect and goal; the robot followed from (-30, -40) to (60, 80):
    # de (eq. 5.3) = |(0,0)-(-30,-40)| - |(30,40)-(60,80)| = 50 - 50 = 0
    dd, de = distance_changes(
        (0.0, 0.0), (30.0, 40.0), (300.0, 400.0), (300.0, 400.0), (-30.0, -40.0), (60.0, 80.0)
    )
    assert (dd, de) == (50.0, 0.0)


def test_distance_changes_batched():
    bs = np.array([[0.0, 0.0], [0.0, 0.0]])
    be = np.array([[30.0, 40.0], [-30.0, -40.0]])
    g = np.array([[300.0, 400.0], [300.0, 400.0]])
    dd, de = distance_changes(bs, be, g, g, np.array([[-30.0, -40.0], [-30.0, -40.0]]))
    np.testing.assert_allclose(dd, [50.0, -50.0])
    np.testing.assert_allclose(de, [-50.0, 50.0])  # row 2: the insect walked right onto the robot
    with pytest.raises(briq.ReactionError, match="insect_end must be finite"):
        distance_changes((0.0, 0.0), (math.nan, 0.0), (1.0, 1.0), (1.0, 1.0), (2.0, 2.0))


@pytest.mark.parametrize(
    ("dd", "de", "tau"),
    [
        (30.0, 30.0, 1.0),  # followed the odor and came nearer the goal
        (-30.0, 30.0, -1.0),  # followed it, farther from the goal
        (10.0, 30.0, 0.0),  # followed it, |dd| <= 25: the branch the printed algorithm omits
        (30.0, 25.0, 0.0),  # did not follow (de <= 25)
        (25.0, 26.0, 0.0),
        (-25.0, 26.0, 0.0),  # strict thresholds
    ],
)
def test_algorithm_3_branches(dd, de, tau):
    assert simple_reward(dd, de) == tau


def test_fuzzy_reward_is_the_chapter_4_rule_base():
    assert briq.fuzzy_reward(30.0, -40.0) == pytest.approx(-241 / 410, abs=1e-15)


def test_action_points_are_the_sector_centres():
    pts = briq.action_points((100.0, 200.0), standoff_mm=50.0)
    assert len(pts) == 8
    for k, (x, y) in enumerate(pts):
        assert math.hypot(x - 100.0, y - 200.0) == pytest.approx(50.0)
        assert briq.sector8(math.degrees(math.atan2(y - 200.0, x - 100.0))) == k + 1
        assert briq.tasks.reaction.action_point((100.0, 200.0), k, 50.0) == (x, y)


def test_q_update_by_hand_with_the_chapter_4_parameters():
    # alpha = 0.95 (episode 0), gamma = 0.95: Q(s,a) = 0.2, reward 0.5, max Q(s') = 0.4
    # Q <- 0.05 * 0.2 + 0.95 * (0.5 + 0.95 * 0.4) = 0.01 + 0.95 * 0.88 = 0.846
    q = np.zeros((64, 8))
    q[3, 2] = 0.2
    q[7] = [0.1, 0.4, 0.0, -0.3, 0.0, 0.0, 0.0, 0.0]
    s = PRESETS["ch4"]
    new = q_update(q, 3, 2, 0.5, 7, alpha=s.alpha.value_at(0), gamma=s.gamma.value_at(0))
    assert new[3, 2] == pytest.approx(0.846, abs=1e-15)
    assert q[3, 2] == 0.2  # the input is not mutated
    terminal = q_update(q, 3, 2, 0.5, 7, alpha=0.95, gamma=0.95, terminal=True)
    assert terminal[3, 2] == pytest.approx(0.05 * 0.2 + 0.95 * 0.5)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"s": 64}, "s must be an integer in [0, 64), got 64"),
        ({"a": -1}, "a must be an integer in [0, 8), got -1"),
        ({"alpha": 1.5}, "alpha must be in [0, 1], got 1.5"),
        ({"reward": math.nan}, "reward must be finite, got nan"),
    ],
)
def test_q_update_errors(kwargs, message):
    args = {"s": 0, "a": 0, "reward": 0.0, "s_next": 0, "alpha": 0.5, "gamma": 0.5} | kwargs
    with pytest.raises(QLearningError, match=re.escape(message)):
        q_update(
            np.zeros((64, 8)),
            args.pop("s"),
            args.pop("a"),
            args.pop("reward"),
            args.pop("s_next"),
            **args,
        )


def test_presets_are_the_thesis_numbers():
    ch4, ch5, ch6 = PRESETS["ch4"], PRESETS["ch5"], PRESETS["ch6"]
    assert (ch4.alpha, ch4.epsilon, ch4.gamma) == (
        Schedule(0.95, 0.0075, 0.65),
        Schedule(0.25, 0.0085, 0.01),
        Schedule(0.95, 0.0, 0.95),
    )
    assert (ch5.gamma, ch5.epsilon, ch5.alpha) == (
        Schedule(0.95, 0.008, 0.6),
        Schedule(0.3, 0.02, 0.03),
        Schedule(0.85, 0.0, 0.85),
    )
    assert (ch6.alpha.start, ch6.gamma.start) == (0.9, 0.85)
    assert ch4.alpha.value_at(1) == pytest.approx(0.9425)
    assert ch4.alpha.value_at(40) == 0.65 and ch4.alpha.value_at(39) > 0.65


def test_schedule_errors():
    with pytest.raises(
        QLearningError, match=re.escape("Schedule.floor (0.5) must not exceed start (0.2)")
    ):
        Schedule(0.2, 0.1, 0.5)
    with pytest.raises(
        QLearningError, match=re.escape("episode must be a non-negative integer, got -1")
    ):
        Schedule(0.2).value_at(-1)


def test_epsilon_greedy_errors():
    rng = np.random.default_rng(0)
    with pytest.raises(QLearningError, match=re.escape("allowed is empty")):
        briq.epsilon_greedy(np.zeros(8), 0.1, rng, allowed=[])
    with pytest.raises(
        QLearningError, match=re.escape("allowed actions must lie in [0, 8), got [9]")
    ):
        briq.epsilon_greedy(np.zeros(8), 0.1, rng, allowed=[9])
