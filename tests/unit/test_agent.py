"""One agent interface (#22): the three learners' modules are agents, driven by one loop."""

import inspect
import json
import re
from dataclasses import replace

import numpy as np
import pytest

import briq
from briq import LearnerConfig, LearnerError, Observation, TeamConfig
from briq.agents import hierarchical, tabular, team
from briq.agents.agent import Agent
from briq.agents.hierarchical import HierConfig
from briq.geometry.camera import aim
from briq.tasks.ch6 import Ch6Observation, Ch6Params, Sighting

MAZE = briq.load_arena("maze_ch4")
ARENA5 = briq.load_arena("arena_ch5")
P6 = Ch6Params()
TRACK = ((0.0, 0.0), (1000.0, 0.0), (1000.0, 1000.0), (0.0, 1000.0))


def _ch4(t, dy):
    x, y, h = MAZE.insect_start
    return Observation(t, (x, y + dy, h), (2000.0, 1600.0), None)


def _ch5(t, dy):
    x, y, h = ARENA5.insect_start
    robots = ARENA5.robot_starts[0][:2], ARENA5.robot_starts[1][:2]
    return Observation(t, (x, y + dy, h), robots[0], None, None, robots[1:])


def _ch6(t, dy):
    robot = (500.0, 300.0, 90.0)
    az, el = aim(robot, (500.0, 400.0 + dy), r1=P6.r1_mm, l=P6.l_mm, h1=P6.h1_mm)
    return Ch6Observation(t, robot, Sighting(az, el, None))


AGENTS = [
    pytest.param(tabular, LearnerConfig(), _ch4, id="ch4"),
    pytest.param(team, TeamConfig(), _ch5, id="ch5"),
    pytest.param(hierarchical, HierConfig(P6, TRACK, True), _ch6, id="ch6"),
]
MEMBERS = [n for n in dir(Agent) if not n.startswith("_")]


def test_the_protocol_has_the_six_members():
    assert MEMBERS == ["end_episode", "from_dict", "in_progress", "init", "step", "to_dict"]


@pytest.mark.parametrize(("agent", "config", "obs"), AGENTS)
def test_each_learner_module_is_an_agent_with_its_signatures(agent, config, obs):
    assert isinstance(agent, Agent)
    for name in MEMBERS:
        want = list(inspect.signature(getattr(Agent, name)).parameters.values())[1:]
        got = inspect.signature(getattr(agent, name)).parameters.values()
        required = [p for p in got if p.default is inspect.Parameter.empty]
        assert len(required) <= len(want) <= len(got), (agent.__name__, name)


def test_the_interface_names_are_the_old_functions():
    assert (tabular.init, tabular.step, tabular.end_episode) == (
        tabular.init_learner, briq.step, briq.end_episode,
    )  # fmt: skip
    assert (tabular.in_progress, tabular.to_dict, tabular.from_dict) == (
        tabular.episode_in_progress, tabular.learner_to_dict, tabular.learner_from_dict,
    )  # fmt: skip
    assert (team.init, team.step, team.end_episode, team.in_progress) == (
        team.init_team, team.team_step, team.end_team_episode, team.team_episode_in_progress,
    )  # fmt: skip
    assert (team.to_dict, team.from_dict) == (team.team_to_dict, team.team_from_dict)
    assert (hierarchical.init, hierarchical.step, hierarchical.to_dict) == (
        hierarchical.init_hier, hierarchical.hier_step, hierarchical.hier_to_dict,
    )  # fmt: skip


def _drive(agent: Agent, config, observations, seed):
    """Written once against the interface: every agent goes through it."""
    rng = np.random.default_rng(seed)
    state = agent.init(config)
    decisions = []
    for o in observations:
        state, d = agent.step(config, state, o, rng)
        decisions.append(d)
    return state, decisions, rng


@pytest.mark.parametrize(("agent", "config", "obs"), AGENTS)
def test_one_loop_drives_every_agent_and_a_saved_state_goes_on_the_same(agent, config, obs):
    fresh = agent.init(config)
    assert not agent.in_progress(fresh)
    with pytest.raises(ValueError, match="no episode in progress"):
        agent.end_episode(config, fresh, "failure")
    state, _, rng = _drive(agent, config, [obs(0.0, 0.0), obs(9.0, 10.0)], 3)
    assert agent.in_progress(state)
    with pytest.raises(ValueError, match="result must be one of"):
        agent.end_episode(config, state, "won")
    saved = json.loads(json.dumps(agent.to_dict(state, config)))
    loaded = agent.from_dict(saved, config)
    assert agent.to_dict(loaded, config) == saved
    twin = np.random.default_rng()
    twin.bit_generator.state = rng.bit_generator.state
    a, da = agent.step(config, state, obs(18.0, 20.0), rng)
    b, db = agent.step(config, loaded, obs(18.0, 20.0), twin)
    assert da == db and agent.to_dict(a, config) == agent.to_dict(b, config)
    ended = agent.end_episode(config, a, "aborted")
    assert not agent.in_progress(ended)
    assert agent.to_dict(ended, config)["schema"] == saved["schema"]


def test_a_search_starts_a_ch6_episode_and_its_end_starts_afresh():
    config, rng = HierConfig(P6, TRACK, True), np.random.default_rng(0)
    state, _ = hierarchical.step(config, hierarchical.init(config), _ch6(0.0, 0.0), rng)
    state, _ = hierarchical.step(
        config, state, Ch6Observation(9.0, (500.0, 300.0, 90.0), None), rng
    )
    assert hierarchical.in_progress(state) and state.lost == 1
    ended = hierarchical.end_episode(config, state, "failure")
    restarted = hierarchical.HierAgent(config, rng).new_episode(state)
    assert hierarchical.to_dict(ended, config) == hierarchical.to_dict(restarted, config)
    assert (ended.pending, ended.goal, ended.insect, ended.lost) == (None, None, None, 0)
    assert (ended.iterations, ended.searches) == (1, 1)  # counted over the run


@pytest.mark.parametrize(
    ("agent", "config", "obs", "end_call"),
    [
        (tabular, LearnerConfig(), _ch4, "end_episode"),
        (team, TeamConfig(), _ch5, "end_team_episode"),
    ],
)
def test_the_shared_skeleton_names_each_chapters_own_end(agent, config, obs, end_call):
    rng = np.random.default_rng(0)
    with pytest.raises(
        LearnerError,
        match=re.escape(
            "no episode in progress (episode 0 has had no observation): nothing to end"
        ),
    ):
        agent.end_episode(config, agent.init(config), "success")
    state, _ = agent.step(config, agent.init(config), obs(0.0, 0.0), rng)
    with pytest.raises(
        LearnerError,
        match=re.escape(
            f"episode 0 is over (failure): call {end_call} before the next observation"
        ),
    ):
        agent.step(config, replace(state, outcome="failure"), obs(9.0, 0.0), rng)
