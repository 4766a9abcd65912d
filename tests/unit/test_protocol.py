"""The protocol as pure functions: messages to objects and back, and ``handle`` without a CLI."""

import re
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import briq
from briq import codec, sim
from briq.chapters import CH4
from briq.protocol import (
    Controller,
    ControllerParams,
    ControllerState,
    EpisodeEnd,
    Hello,
    ObservationMsg,
    ProtocolError,
    handle,
    message_to_dict,
    parse_message,
)

CFG = briq.LearnerConfig()
PARAMS = ControllerParams(CH4, "ch4", CFG, seed=3)
START = CFG.task.arena.insect_start

finite = st.floats(0.0, 1800.0)
poses = st.tuples(finite, finite, st.floats(0.0, 359.0))
ids = st.one_of(st.integers(-(2**53), 2**53), st.text(max_size=5))


@st.composite
def observations(draw):
    t = draw(st.floats(0.0, 1e6))
    spray = None
    if draw(st.booleans()):
        spray = briq.Snapshot(t / 2, draw(poses), draw(poses)[:2])
    heading = draw(st.one_of(st.none(), st.floats(0.0, 359.0)))
    obs = briq.Observation(t, draw(poses), draw(poses)[:2], spray, heading)
    return ObservationMsg(obs, (draw(ids),), draw(st.one_of(st.none(), ids)))


messages = st.one_of(
    st.builds(Hello, st.one_of(st.none(), ids)),
    st.builds(
        EpisodeEnd,
        st.sampled_from(["success", "failure", "aborted"]),
        st.one_of(st.none(), st.text(max_size=8)),
        st.one_of(st.none(), ids),
    ),
    observations(),
)


@given(messages)
def test_a_message_survives_json_both_ways(msg):
    """message_to_dict is parse_message's inverse, through the strict codec."""
    back = parse_message(codec.loads(codec.dumps(message_to_dict(msg))))
    assert back == msg


def _first(rng_seed=1):
    obs = ObservationMsg(briq.Observation(0.0, START, (2000.0, 1600.0)), ("r1",))
    return handle(
        PARAMS, ControllerState(briq.init_learner(CFG)), obs, np.random.default_rng(rng_seed)
    )


def test_handle_is_pure_and_answers_like_the_learner():
    state0 = ControllerState(briq.init_learner(CFG))
    obs = ObservationMsg(briq.Observation(0.0, START, (2000.0, 1600.0)), ("r1",), id=7)
    a, ra = handle(PARAMS, state0, obs, np.random.default_rng(1))
    b, rb = handle(PARAMS, state0, obs, np.random.default_rng(1))
    assert ra == rb and a.robot_ids == ("r1",) and state0.robot_ids is None
    _, d = briq.step(CFG, state0.learner, obs.observation, np.random.default_rng(1))
    entry = ra["actions"][0]
    assert (entry["action"], entry["state"], ra["id"]) == (d.action, d.state, 7)
    assert (entry["target"]["x"], entry["target"]["y"]) == d.target
    assert briq.learner_to_dict(a.learner, CFG) == briq.learner_to_dict(b.learner, CFG)


def test_hello_and_a_needless_episode_end_return_the_same_state():
    state = ControllerState(briq.init_learner(CFG))
    same, reply = handle(PARAMS, state, Hello(1), np.random.default_rng(0))
    assert same is state and reply["seed"] == 3 and reply["arena"]["name"] == "maze_ch4"
    same, reply = handle(PARAMS, state, EpisodeEnd("aborted"), np.random.default_rng(0))
    assert same is state and reply["ended_by"] == "none"
    started, _ = _first()
    ended, reply = handle(PARAMS, started, EpisodeEnd("aborted", "stop"), np.random.default_rng(0))
    assert reply["ended_by"] == "shim" and ended.learner.episode == 1 and ended.learner.aborted == 1


def test_another_robot_is_refused_and_changes_nothing():
    started, _ = _first()
    other = ObservationMsg(briq.Observation(5.0, START, (2000.0, 1600.0)), ("r2",))
    with pytest.raises(
        ProtocolError, match=re.escape('robot id "r2" was not there before (known: "r1")')
    ):
        handle(PARAMS, started, other, np.random.default_rng(0))


def test_the_controller_agent_turns_a_bad_message_into_an_error_reply():
    agent = Controller(PARAMS, np.random.default_rng(0))
    state = ControllerState(briq.init_learner(CFG))
    off = ObservationMsg(briq.Observation(0.0, (5000.0, 1.0, 0.0), (1.0, 1.0)), ("r1",))
    same, reply = agent.respond(state, off)
    assert same is state and reply["type"] == "error" and reply["line"] == 0
    assert "outside the platform" in reply["error"]


def test_runs_and_experiments_work_from_python_without_the_cli():
    code = (
        "import sys, numpy as np, briq\n"
        "from briq import sim\n"
        "recs, st = briq.learn_on_sim('ch4', briq.LearnerConfig(), sim.SimParams(), 2,\n"
        "    np.random.default_rng(1), sim.sim_rng(1, 0))\n"
        "assert [r.episode for r in recs] == [0, 1] and st.learner.episode == 2\n"
        "from briq.chapters import CH4, controller_params\n"
        "cfgs = {m: controller_params(m).config for m in CH4.modes}\n"
        "runs = briq.experiment(cfgs, sim.SimParams(), seeds=2, episodes=1)\n"
        "assert [sorted(r.by_mode) for r in runs] == [['ch4', 'ch4-simple']] * 2\n"
        "assert not [m for m in sys.modules if m.startswith('briq.cli')]\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr


def test_briq_step_imports_neither_the_simulator_nor_the_experiments():
    code = (
        "import sys, briq, briq.cli.main, briq.cli.step\n"
        "print([m for m in sys.modules if m.startswith(('briq.sim', 'briq.experiments'))])\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert r.stdout.strip() == "[]", r.stderr


def test_the_in_process_loop_equals_the_records_of_run_episodes_with_a_policy():
    arena = briq.load_arena("open_ch3")
    rng = np.random.default_rng(4)
    agent = sim.PolicyAgent(sim.operator_action, arena, rng)
    log = []
    recs, area = sim.run_episodes(
        agent, agent.start(), sim.ArenaStage(arena, sim.SimParams()), 2, rng, on_record=log.append
    )
    assert [r["type"] for r in log if r["type"] == "episode"] == ["episode", "episode"]
    assert [
        briq.sim.EpisodeRecord(**{k: v for k, v in r.items() if k != "type"})
        for r in log
        if r["type"] == "episode"
    ] == recs
    assert area == arena.start_area  # the episode's end reset the agent's area
    assert all(r.result in ("success", "failure") for r in recs)
