"""Issue #25 item 6: chapter 5's ``measures_over = "run"`` from running sums.

The team kept every reward since its creation, rebuilt the reward tuples at every step
and re-scored them all at every episode's end: cost per line and the state file grew
with the run. The earlier episodes' rewards are now summed (``Team.history``, a
:class:`~briq.agents.expertise.RewardSums`); the measures stay those of every reward
(to 1e-12), the state's size stays flat, and a ``briq.team/1`` file still loads.
"""

from __future__ import annotations

import json
import re
from dataclasses import replace

import numpy as np
import pytest

import briq
from briq import sim
from briq.agents.expertise import measures_of
from briq.agents.team import team_from_dict, team_scores, team_to_dict
from briq.chapters import controller_params
from briq.protocol import Controller, ControllerState, ObservationMsg
from tests.worlds import HAND_PARAMS

RUN = replace(briq.TeamConfig(), measures_over="run")


class _Recorder:
    def __init__(self, inner):
        self.inner, self.seen = inner, []

    def respond(self, state, message):
        if isinstance(message, ObservationMsg):
            self.seen.append(message.observation)
        return self.inner.respond(state, message)


@pytest.fixture(scope="module")
def observations():
    """A few episodes of two robots on the simulator (seed 1), to replay in a loop."""
    params = controller_params("ch5", seed=1)
    rec = _Recorder(Controller(params, np.random.default_rng(1)))
    sim.run_episodes(rec, ControllerState(briq.init_team(params.config)),
                     sim.ArenaStage(params.config.task.arena, sim.ch5_sim_params(HAND_PARAMS)), 4,
                     np.random.default_rng(2))  # fmt: skip
    return rec.seen


def _drive(cfg, observations, lines, rng_seed=3):
    """``lines`` observations through the team, episodes closed as the controller does.

    Yields (line, team, every reward so far per robot and field, whether an episode
    just ended) after each line: the rewards kept in full, as the old team kept them.
    """
    team, rng = briq.init_team(cfg), np.random.default_rng(rng_seed)
    kept = [[[] for _ in cfg.task.fields] for _ in range(cfg.n_robots)]
    for i in range(lines):
        o = observations[i % len(observations)]
        if o.spray_start is None and team.episode_start_t is not None:
            team = briq.end_team_episode(cfg, team, "aborted")
        field = None if team.pending is None else team.pending.field
        team, d = briq.team_step(cfg, team, o, rng)
        if d.rewards is not None:
            for k, tau in enumerate(d.rewards):
                kept[k][field].append(tau)
        ended = d.outcome is not None
        if ended:
            team = briq.end_team_episode(cfg, team, d.outcome)
        yield i + 1, team, kept, ended


def _leaves(x):
    if isinstance(x, dict):
        return sum(_leaves(v) for v in x.values())
    if isinstance(x, list):
        return sum(_leaves(v) for v in x)
    return 1


def test_run_long_scores_equal_the_scores_of_every_reward_kept(observations):
    ends = 0
    for _, team, kept, ended in _drive(RUN, observations, 400):
        if ended:
            ends += 1
            want = briq.scores_of(kept, RUN.delta, RUN.expertise)
            np.testing.assert_allclose(np.array(team.scores), want, rtol=0, atol=1e-12)
            # and the measures themselves, from the summary alone
            avg, cnt, pst = briq.agents.expertise.measures_with(team.history, team.rewards)
            for mine, ref in zip((avg, cnt, pst), measures_of(kept), strict=True):
                np.testing.assert_allclose(mine, ref, rtol=0, atol=1e-12)
    assert ends >= 10


def test_the_saved_state_does_not_grow_with_the_run(observations):
    sizes = {}
    for line, team, _, ended in _drive(RUN, observations, 520):
        if ended and ((line >= 50 and 50 not in sizes) or (line >= 500 and 500 not in sizes)):
            state = team_to_dict(team, RUN)
            del state["q"]  # the tables fill as the robots learn, whatever the measures cost
            sizes[50 if 50 not in sizes else 500] = (_leaves(state), len(json.dumps(state)))
    (leaves_50, bytes_50), (leaves_500, bytes_500) = sizes[50], sizes[500]
    assert leaves_500 == leaves_50  # the same numbers: one summary per robot and field
    # Only the numbers' digits differ (the old state grew by ~20 bytes per robot and line).
    assert bytes_500 <= bytes_50 + 24 * leaves_50


# ----------------------------------------------------------------------------- old files

# A learner saved by briq.team/1 (the code before #25, measures_over = "run"), as it
# wrote it, with its Q-tables filled in below; and the scores that code computed.
OLD = json.loads(
    '{"schema": "briq.team/1", "share": true, "arena": "arena_ch5", "rulebase": "reward_ch5",'
    ' "expertise": "expertise_ch5", "robots": 2,'
    ' "rewards": [[[0.5, -0.25], [0.125], []], [[1.0], [], [-1.0, 0.0, 0.75]]],'
    ' "scores": null, "shared": false, "episode": 3, "iteration": 0, "area": 1,'
    ' "episode_start_t": null, "pending": null, "outcome": null,'
    ' "tallies": {"successes": 1, "failures": 2, "aborted": 0, "total_iterations": 0}}'
)
OLD_SCORES = [
    [0.3223684210526315, 0.5723684210526316, 0.08333333333333337],
    [0.9166666666666666, 0.08333333333333337, 0.19444444444444436],
]


def _old_file():
    q = np.zeros((2, 3, 64, 24))
    q[0, 1, 5, 7], q[1, 2, 63, 23] = 0.25, -0.5
    return {**OLD, "q": q.tolist()}


def test_an_old_run_long_file_loads_with_its_rewards_summed():
    team = team_from_dict(_old_file(), RUN)
    assert team.rewards == (((), (), ()), ((), (), ()))
    assert team.history.count == ((2, 1, 0), (1, 0, 3))
    assert team.q[0, 1, 5, 7] == 0.25 and (team.episode, team.successes) == (3, 1)
    np.testing.assert_allclose(team_scores(RUN, team), OLD_SCORES, rtol=0, atol=1e-12)
    again = team_to_dict(team, RUN)
    assert again["schema"] == "briq.team/2" and again["rewards"] == [[[], [], []]] * 2
    back = team_from_dict(json.loads(json.dumps(again)), RUN)
    assert team_to_dict(back, RUN) == again


def test_an_old_file_keeps_its_rewards_as_the_episodes_when_measures_cover_one():
    cfg = briq.TeamConfig()
    team = team_from_dict(_old_file(), cfg)
    assert team.history is None and team.rewards[1][2] == (-1.0, 0.0, 0.75)
    assert team_scores(cfg, team).tolist() == OLD_SCORES  # the very same floats


def test_a_summary_counted_with_another_delta_is_refused():
    d = team_to_dict(team_from_dict(_old_file(), RUN), RUN)
    with pytest.raises(
        briq.LearnerError, match=re.escape("history was counted with delta 0.0, not 0.2")
    ):
        team_from_dict(d, replace(RUN, delta=0.2))
    d["history"]["count"][0][0] = -1
    with pytest.raises(briq.LearnerError, match=r"history\[0\]\[0\]: count -1"):
        team_from_dict(d, RUN)
