"""One seed through the env and through ``briq run`` gives the same trajectory.

``briq run --seed S`` gives the learner ``numpy.random.default_rng(S)`` and the
simulator ``briq.sim.sim_rng(S, 0)``; ``env.reset(seed=S)`` sets the env's
``np_random`` to the latter, so briq's learner driven through the env
(:func:`briq.envs.learner_episode`) with the former sees the same observations.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner

pytest.importorskip("gymnasium")
pytest.importorskip("pettingzoo")

import gymnasium as gym

from briq import experiments, sim
from briq.agents.tabular import LearnerConfig, init_learner
from briq.agents.team import TeamConfig, init_team
from briq.cli.main import cli
from briq.envs import ENV_ID, BeetleParallelEnv, learner_episode, team_episode
from briq.tasks import Ch4Task


class Recorder(gym.Wrapper):
    """Keeps every observation the learner is shown: (episode, t, insect, robot pose)."""

    def __init__(self, env):
        super().__init__(env)
        self.seen = []

    def _keep(self, info):
        o = info["observation"]
        robot = [o.robot[0], o.robot[1], o.robot_heading]
        self.seen.append((info["episode"], o.t, list(o.insect), robot))

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        self._keep(info)
        return obs, info

    def step(self, action):
        out = self.env.step(action)
        if out[4]["end"] not in sim.ENDS_AT_ONCE:  # the learner gets no observation then
            self._keep(out[4])
        return out


def drive(env, config, seed, episodes):
    learner, rng = init_learner(config), np.random.default_rng(seed)
    done = []
    for e in range(episodes):
        learner, d = learner_episode(env, config, learner, rng, seed=seed if e == 0 else None)
        done.append(d)
    return learner, done


@pytest.mark.parametrize(("mode", "seed"), [("ch4", 3), ("ch4-simple", 8)])
def test_the_env_and_briq_run_give_the_same_trajectory(tmp_path, mode, seed):
    log = tmp_path / "run.jsonl"
    args = [
        "run",
        "--mode",
        mode,
        "--episodes",
        "3",
        "--seed",
        str(seed),
        "--quiet",
        "--log",
        str(log),
    ]
    r = CliRunner().invoke(cli, args, catch_exceptions=False)
    assert r.exit_code == 0, r.output
    records = [json.loads(line) for line in log.read_text().splitlines()]
    steps = [
        (s["episode"], s["t"], s["insect"], s["robot"]) for s in records if s["type"] == "step"
    ]
    ends = [(s["result"], s["reason"], s["iterations"]) for s in records if s["type"] == "episode"]

    reward = "simple" if mode == "ch4-simple" else "fuzzy"
    env = Recorder(gym.make(ENV_ID, reward=reward))
    config = LearnerConfig(Ch4Task(reward_mode=reward))
    _, done = drive(env, config, seed, 3)
    assert len(steps) > 3 * 3
    assert env.seen == steps
    assert [(d.result, d.reason, d.iterations) for d in done] == ends


def test_the_learner_rewards_itself_what_the_env_rewards():
    """The learner computes τ from ``info["observation"]``; the env from its own state."""
    env = gym.make(ENV_ID)
    _, done = drive(env, LearnerConfig(), 12, 4)
    for d in done:
        cut = d.reason in sim.ENDS_AT_ONCE  # the env rewarded the last action, the learner not
        expected = sum(d.learner_rewards)
        assert len(d.learner_rewards) == d.iterations - cut
        if not cut:
            assert d.env_return == pytest.approx(expected, abs=1e-12)


def test_the_team_through_the_parallel_env_is_briq_run_mode_ch5():
    seed, episodes = 11, 3
    recs = []
    ends, _ = experiments.learn_on_sim(
        "ch5", TeamConfig(), sim.ch5_sim_params(), episodes,
        np.random.default_rng(seed), sim.sim_rng(seed, 0), on_record=recs.append,
    )  # fmt: skip
    steps = [
        (s["episode"], s["t"], s["insect"], [s["robot"], *s["others"]])
        for s in recs
        if s["type"] == "step"
    ]
    env = BeetleParallelEnv()
    seen = []
    real_reset, real_step = env.reset, env.step

    def keep(info):
        o = info["observation"]
        robots = [[o.robot[0], o.robot[1], o.robot_heading]]
        robots += [[x, y, h] for (x, y), h in zip(o.others, o.other_headings, strict=True)]
        seen.append((info["episode"], o.t, list(o.insect), robots))

    def reset(**kw):
        out = real_reset(**kw)
        keep(out[1]["epuck1"])
        return out

    def step(actions):
        out = real_step(actions)
        if out[4]["epuck1"]["end"] not in sim.ENDS_AT_ONCE:
            keep(out[4]["epuck1"])
        assert not any(i["replaced"] for i in out[4].values())  # the team never clashes
        return out

    env.reset, env.step = reset, step
    config, team, rng = TeamConfig(), init_team(TeamConfig()), np.random.default_rng(seed)
    done = []
    for e in range(episodes):
        team, d = team_episode(env, config, team, rng, seed=seed if e == 0 else None)
        done.append(d)
    assert len(steps) > episodes * 3
    assert seen == steps
    assert [(d.result, d.reason, d.iterations) for d in done] == [
        (e.result, e.reason, e.iterations) for e in ends
    ]


def test_a_learner_of_another_task_is_refused():
    """The env would drive to its own action points while the learner plans for others:
    a config whose task differs from the env's is refused, naming the field."""
    from dataclasses import replace

    from briq.envs import EnvError

    env = gym.make(ENV_ID)
    config = LearnerConfig()
    other = replace(config, task=replace(config.task, standoff_mm=200.0))
    with pytest.raises(
        EnvError, match=r"differ in standoff_mm \(230\.0 in the env, 200\.0 in the config\)"
    ):
        learner_episode(env, other, init_learner(other), np.random.default_rng(1), seed=1)
    simple = replace(config, task=replace(config.task, reward_mode="simple"))
    with pytest.raises(EnvError, match="reward_mode"):
        learner_episode(env, simple, init_learner(simple), np.random.default_rng(1), seed=1)
