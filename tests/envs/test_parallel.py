"""BeetleParallelEnv: chapter 5's two robots, their observations and rewards, clashes."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

pytest.importorskip("gymnasium")
pytest.importorskip("pettingzoo")

from briq.envs import BeetleParallelEnv, EnvError
from briq.envs.parallel import settle_points
from briq.sim import ch5_sim_params, enter_episode, sim_rng, start_campaign
from briq.tasks import Ch5Task

PI = math.pi
TASK = Ch5Task()
PERCEPT = TASK.perceive(1, (1100.0, 900.0, 0.0))  # the mask does not depend on it


def test_agents_spaces_and_first_observations_by_hand():
    env = BeetleParallelEnv()
    assert env.possible_agents == ["epuck1", "epuck2"]
    assert env.action_space("epuck1").n == 24
    box = env.observation_space("epuck2")
    assert box.shape == (11,)
    assert box.high.tolist() == [2200.0, 1800.0, PI] * 3 + [2200.0, 1800.0]
    obs, infos = env.reset(seed=0)
    assert env.agents == ["epuck1", "epuck2"]
    insect, goal = [1730.0, 1370.0, PI], [595.8333333333334, 618.75]
    # each agent sees itself first, then the other robot (arena_ch5's start poses)
    assert obs["epuck1"].tolist() == pytest.approx(
        [*insect, 1450.0, 1650.0, PI, 850.0, 1650.0, 0.0, *goal]
    )
    assert obs["epuck2"].tolist() == pytest.approx(
        [*insect, 850.0, 1650.0, 0.0, 1450.0, 1650.0, PI, *goal]
    )
    assert infos["epuck2"]["robot"] == 1 and infos["epuck1"]["field"] == 0
    s_obs, _ = BeetleParallelEnv(observation="state").reset(seed=0)
    assert s_obs == {"epuck1": 37, "epuck2": 37}


def test_seeding_is_the_simulator_stream_of_briq_run_mode_ch5():
    env = BeetleParallelEnv()
    env.reset(seed=7)
    params, rng = ch5_sim_params(), sim_rng(7, 0)
    enter_episode(start_campaign(params, rng), 0, params, rng)
    assert env.np_random.bit_generator.state == rng.bit_generator.state


def test_each_robot_is_rewarded_with_its_own_reaction():
    env = BeetleParallelEnv()
    _, infos = env.reset(seed=3)
    for a, b in [(0, 2), (5, 14), (7, 20)]:
        _obs, rew, term, trunc, nxt = env.step({"epuck1": a, "epuck2": b})
        o = nxt["epuck1"]["observation"]
        t_s = o.spray_start or infos["epuck1"]["observation"].snapshot()
        for k, agent in enumerate(("epuck1", "epuck2")):
            tau, dd, de = TASK.reward(t_s, o.snapshot(), infos[agent]["subgoal"], k)
            assert (rew[agent], nxt[agent]["dd"], nxt[agent]["de"]) == (tau, dd, de)
            assert nxt[agent]["replaced"] is False
        assert term["epuck1"] == term["epuck2"] and trunc["epuck1"] == trunc["epuck2"]
        infos = nxt
        if term["epuck1"] or trunc["epuck1"]:
            assert env.agents == []
            break


def test_the_episode_ends_for_both_and_step_is_then_refused():
    env = BeetleParallelEnv()
    env.reset(seed=0)
    for k in range(10_000):
        _, _, term, trunc, infos = env.step({"epuck1": k % 8, "epuck2": 16 + (k + 4) % 8})
        if any(term.values()) or any(trunc.values()):
            break
    assert env.agents == [] and term["epuck1"] == term["epuck2"]
    assert infos["epuck1"]["end"] == infos["epuck2"]["end"] is not None
    with pytest.raises(EnvError, match=r"episode 0 has ended .*: call reset\(\)"):
        env.step({"epuck1": 0, "epuck2": 1})


def test_missing_unknown_and_bad_actions_are_named():
    env = BeetleParallelEnv()
    env.reset(seed=0)
    with pytest.raises(EnvError, match=re.escape("missing ['epuck2'], unknown ['epuck3']")):
        env.step({"epuck1": 0, "epuck3": 1})
    with pytest.raises(
        EnvError, match=re.escape("actions['epuck2'] must be an integer in 0..23, got 24")
    ):
        env.step({"epuck1": 0, "epuck2": 24})
    with pytest.raises(EnvError, match=re.escape("agent must be one of epuck1, epuck2, got 'x'")):
        env.observation_space("x")


def test_more_robots_than_the_arena_starts_are_refused():
    with pytest.raises(
        EnvError,
        match=re.escape(
            "arena 'arena_ch5' gives 2 robot start pose(s), the simulator's n_robots is 3"
        ),
    ):
        BeetleParallelEnv(n_robots=3)


# ----------------------------------------------------------------------------- clashes


@pytest.mark.parametrize(
    ("chosen", "clash"),
    [
        ((0, 1), False),  # neighbouring directions at d1: 2·230·sin 22.5° = 176 mm apart
        ((0, 8), True),  # one direction at d1 and d2: 30 mm apart, less than 74 mm
        ((0, 16), True),  # d1 and d3: 60 mm
        ((3, 3), True),  # the same point
        ((2, 18), True),
        ((7, 15), True),
        ((7, 0), False),
    ],
)
def test_settle_points_changes_only_a_clash(chosen, clash):
    rng = np.random.default_rng(0)
    before = rng.bit_generator.state
    out = settle_points(TASK, PERCEPT, chosen, rng)
    if not clash:
        assert out == chosen and rng.bit_generator.state == before  # nothing drawn
    else:
        assert out != chosen and rng.bit_generator.state != before
        kept = [k for k in range(2) if out[k] == chosen[k]]
        assert len(kept) == 1
        moved = 1 - kept[0]
        assert out[moved] in TASK.allowed_actions(PERCEPT, (out[kept[0]],))


def test_settle_points_with_the_literal_reading():
    literal = Ch5Task(separation_mm=0.0)
    assert settle_points(literal, PERCEPT, (0, 8), np.random.default_rng(0)) == (0, 8)


@given(a=st.integers(0, 23), b=st.integers(0, 23), seed=st.integers(0, 2**32 - 1))
def test_settled_points_never_clash_and_keep_one_choice(a, b, seed):
    out = settle_points(TASK, PERCEPT, (a, b), np.random.default_rng(seed))
    assert out[1] in TASK.allowed_actions(PERCEPT, (out[0],))
    assert out[0] == a or out[1] == b
    if b in TASK.allowed_actions(PERCEPT, (a,)):
        assert out == (a, b)


def test_both_orders_happen_over_seeds():
    firsts = {
        settle_points(TASK, PERCEPT, (5, 5), np.random.default_rng(s))[0] == 5 for s in range(40)
    }
    assert firsts == {True, False}  # neither robot always has the first pick


def test_a_clash_in_the_env_is_reported():
    env = BeetleParallelEnv()
    env.reset(seed=2)
    _, _, _, _, infos = env.step({"epuck1": 4, "epuck2": 12})
    replaced = [a for a in infos if infos[a]["replaced"]]
    assert len(replaced) == 1
    other = "epuck2" if replaced == ["epuck1"] else "epuck1"
    assert infos[other]["action"] == (4 if other == "epuck1" else 12)
    assert infos[replaced[0]]["action"] in TASK.allowed_actions(PERCEPT, (infos[other]["action"],))
