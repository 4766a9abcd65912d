"""BeetleEnv: spaces, observations, rewards, masks, episode ends, the insect pool, seeding."""

from __future__ import annotations

import math
import re
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

pytest.importorskip("gymnasium")

from briq.envs import BeetleEnv, EnvError
from briq.envs._core import episode_end, heading_rad
from briq.geometry import in_goal, is_restricted, load_arena
from briq.sim import SimParams, enter_episode, insect_of, sim_rng, start_campaign
from briq.tasks import Ch4Task, Ch5Task, simple_reward

PI = math.pi


# ----------------------------------------------------------------------------- headings


@pytest.mark.parametrize(
    ("deg", "rad"),
    [
        (0.0, 0.0),
        (45.0, PI / 4),
        (90.0, PI / 2),
        (180.0, PI),  # the closed end of [−π, π]
        (270.0, -PI / 2),
        (315.0, -PI / 4),
        (359.0, -PI / 180),
    ],
)
def test_heading_rad_maps_degrees_to_minus_pi_pi(deg, rad):
    assert heading_rad(deg) == pytest.approx(rad, abs=1e-12)
    assert -PI <= heading_rad(deg) <= PI


@given(st.floats(0.0, 360.0, exclude_max=True))
def test_heading_rad_is_the_same_direction_within_bounds(deg):
    r = heading_rad(deg)
    assert -PI <= r <= PI
    assert math.cos(r) == pytest.approx(math.cos(math.radians(deg)), abs=1e-12)
    assert math.sin(r) == pytest.approx(math.sin(math.radians(deg)), abs=1e-12)


# ----------------------------------------------------------------------------- spaces


def test_pose_space_is_the_platform_and_minus_pi_pi():
    env = BeetleEnv()
    box = env.observation_space
    assert box.shape == (8,) and box.dtype == np.float64
    assert box.low.tolist() == [0.0, 0.0, -PI, 0.0, 0.0, -PI, 0.0, 0.0]
    assert box.high.tolist() == [2200.0, 1800.0, PI, 2200.0, 1800.0, PI, 2200.0, 1800.0]
    assert env.action_space.n == 8


def test_state_space_and_ch5_sizes():
    assert BeetleEnv(observation="state").observation_space.n == 64
    assert BeetleEnv(task="ch5").action_space.n == 24


def test_first_observation_is_the_arena_start_by_hand():
    # maze_ch4: insect at (1730, 1370) heading 180°, robot at (1450, 1650) heading
    # 180°, area 1's sub-goal (595.83, 618.75). Heading sector 5 ((157.5, 202.5]); the
    # sub-goal lies at 213.5° (atan2(−751.25, −1134.17)), sector 6: state 8·4 + 5 = 37.
    obs, info = BeetleEnv().reset(seed=0)
    assert obs.tolist() == pytest.approx(
        [1730.0, 1370.0, PI, 1450.0, 1650.0, PI, 595.8333333333334, 618.75]
    )
    assert info["state"] == 37 and info["area"] == 1 and info["episode"] == 0
    assert info["t"] == 0.0 and info["iterations"] == 0 and info["end"] is None
    s_obs, _ = BeetleEnv(observation="state").reset(seed=0)
    assert s_obs == 37 and isinstance(s_obs, np.int64)


def _play(env, seed, actions):
    """(obs, reward, terminated, truncated, info) of each step, and the reset's (obs, info)."""
    first = env.reset(seed=seed)
    out = []
    for a in actions:
        out.append(env.step(a))
        if out[-1][2] or out[-1][3]:
            break
    return first, out


@given(
    seed=st.integers(0, 2**32 - 1),
    actions=st.lists(st.integers(0, 7), min_size=1, max_size=6),
    mode=st.sampled_from(["fuzzy", "simple"]),
)
def test_observations_rewards_and_changes_are_the_tasks(seed, actions, mode):
    env = BeetleEnv(reward=mode)
    task = Ch4Task(reward_mode=mode)
    (obs, info), steps = _play(env, seed, actions)
    prev, area = info, info["area"]
    for obs, r, terminated, _truncated, info in steps:
        assert obs in env.observation_space
        o = info["observation"]
        assert obs.tolist() == [o.insect[0], o.insect[1], heading_rad(o.insect[2]),
                                o.robot[0], o.robot[1], heading_rad(o.robot_heading),
                                *info["subgoal"]]  # fmt: skip
        # Δd, Δe and τ: the task's functions, from t_s (the spray's start, or the last
        # observation when none) to this observation, toward the last sub-goal.
        t_s = o.spray_start or prev["observation"].snapshot()
        tau, dd, de = task.reward(t_s, o.snapshot(), prev["subgoal"])
        assert (info["dd"], info["de"], r) == (dd, de, tau)
        if mode == "simple":
            assert r == simple_reward(dd, de) and r in (-1.0, 0.0, 1.0)
        seen = task.perceive(area, o.insect)
        assert (info["state"], info["area"], info["subgoal"]) == (seen.state, seen.area, seen.goal)
        area, prev = seen.area, info
        assert terminated is (info["end"] in ("goal", "restricted", "collision"))


@given(seed=st.integers(0, 2**32 - 1), actions=st.lists(st.integers(0, 7), max_size=5))
def test_reward_none_is_zero_with_the_fuzzy_changes(seed, actions):
    (_, _), fuzzy = _play(BeetleEnv(), seed, actions)
    (_, _), none = _play(BeetleEnv(reward="none"), seed, actions)
    assert [s[1] for s in none] == [0.0] * len(none)
    assert [(s[4]["dd"], s[4]["de"]) for s in none] == [(s[4]["dd"], s[4]["de"]) for s in fuzzy]
    assert [s[0].tolist() for s in none] == [s[0].tolist() for s in fuzzy]


def test_ch5_reward_is_table_5_1_with_the_robots_end_position():
    env = BeetleEnv(task="ch5")
    task = Ch5Task()
    _, info = env.reset(seed=4)
    for a in (0, 9, 17, 3):
        _, r, term, trunc, nxt = env.step(a)
        o = nxt["observation"]
        t_s = o.spray_start or info["observation"].snapshot()
        assert (r, nxt["dd"], nxt["de"]) == task.reward(t_s, o.snapshot(), info["subgoal"], 0)
        assert nxt["target"] == task.action_target(info["observation"].insect[:2], a)
        info = nxt
        if term or trunc:
            break


# ----------------------------------------------------------------------------- masks


@pytest.mark.parametrize(("task", "n"), [("ch4", 8), ("ch5", 24)])
def test_masks_allow_every_point_of_one_robot(task, n):
    env = BeetleEnv(task=task)
    _, info = env.reset(seed=1)
    assert info["action_mask"].dtype == np.int8 and info["action_mask"].tolist() == [1] * n
    assert env.action_masks().dtype == np.bool_ and env.action_masks().all()
    assert len(env.action_masks()) == n
    a = env.action_space.sample(mask=info["action_mask"])
    _, _, _, _, info = env.step(a)
    assert info["action_mask"].tolist() == [1] * n


# ----------------------------------------------------------------------------- ends


def _until_end(env, seed, policy=lambda k: k % 8):
    _, info = env.reset(seed=seed)
    t0 = info["t"]
    for k in range(10_000):
        _, _r, terminated, truncated, info = env.step(policy(k))
        if terminated or truncated:
            return terminated, truncated, info, t0
    raise AssertionError("no end in 10 000 steps")


def test_the_time_limit_is_simulated_seconds_and_a_truncation():
    params = replace(SimParams(), max_episode_s=30.0)
    env = BeetleEnv(sim_params=params)
    terminated, truncated, info, t0 = _until_end(env, 3)
    assert (terminated, truncated, info["end"], info["result"]) == (
        False,
        True,
        "time-out",
        "failure",
    )
    assert info["t"] - t0 == pytest.approx(30.0, abs=0.2)  # the simulator's dt
    assert info["iterations"] <= 4  # 8-10 s per iteration: steps are no budget


def test_a_restricted_cell_terminates_as_a_failure():
    """Seed 0 with the cycling policy ends in a restricted cell (measured: so do seeds 1-5)."""
    env = BeetleEnv()
    terminated, truncated, info, _ = _until_end(env, 0)
    arena = load_arena("maze_ch4")
    assert (terminated, truncated) == (True, False)
    assert (info["end"], info["result"]) == ("restricted", "failure")
    assert is_restricted(info["cell"], arena) and not in_goal(info["cell"], arena)


@pytest.mark.parametrize(
    ("stop", "task_end", "expected"),
    [
        (None, None, None),
        ("collision", None, ("failure", "collision")),
        ("time-out", ("failure", "max_seconds"), ("failure", "time-out")),
        ("goal", ("success", "goal"), ("success", "goal")),
        (None, ("failure", "max_iterations"), ("failure", "max_iterations")),
        ("restricted", None, ("failure", "restricted")),
        ("goal", None, ("success", "goal")),
    ],
)
def test_episode_end_order(stop, task_end, expected):
    assert episode_end(stop, task_end) == expected


def test_step_after_the_end_and_before_reset_are_refused():
    env = BeetleEnv()
    with pytest.raises(EnvError, match=re.escape("step() before reset(): call reset() first")):
        env.step(0)
    _, _, _info, _ = _until_end(env, 0)
    with pytest.raises(
        EnvError, match=r"episode 0 has ended \(failure, restricted\): call reset\(\)"
    ):
        env.step(0)


@pytest.mark.parametrize("bad", [8, -1, 1.5, True, "3", None])
def test_bad_actions_are_named(bad):
    env = BeetleEnv()
    env.reset(seed=0)
    with pytest.raises(
        EnvError, match=re.escape(f"action must be an integer in 0..7, got {bad!r}")
    ):
        env.step(bad)


def test_numpy_integers_are_actions():
    env = BeetleEnv()
    env.reset(seed=0)
    assert env.step(np.int64(3))[4]["action"] == 3


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"task": "ch6"},
         "task 'ch6': chapter ch6 has no environment (these do: ch4, ch4-simple, ch5, "
         "ch5-noshare)"),
        ({"task": "x"}, "task: expected one of ch4, ch4-simple, ch5, ch5-noshare, ch6, got 'x'"),
        ({"reward": "dense"}, "reward must be one of fuzzy, simple, none, got 'dense'"),
        ({"observation": "pixels"}, "observation must be one of pose, state, got 'pixels'"),
        ({"task": "ch5", "reward": "simple"},
         "reward 'simple' is not task ch5's: it takes fuzzy, none (Algorithm 3, 'simple', is "
         "chapter 4's)"),
        ({"colour": "red"}, "task ch4: unknown option 'colour'"),
        ({"sim_params": replace(SimParams(), n_robots=2)},
         "sim_params.n_robots must be 1 for this environment, got 2"),
        ({"render_mode": "human"}, "render_mode must be None or 'ansi', got 'human'"),
    ],
)  # fmt: skip
def test_bad_arguments_are_named(kwargs, message):
    with pytest.raises(EnvError, match=re.escape(message)):
        BeetleEnv(**kwargs)


def test_several_bad_arguments_are_named_at_once():
    with pytest.raises(EnvError, match=r"reward must be .*; observation must be"):
        BeetleEnv(task="ch5", reward="y", observation="z")


def test_a_mode_is_a_task_with_its_own_reward():
    """The env is found through the registry by mode: ``ch4-simple`` is chapter 4's task
    with Algorithm 3's reward, and ``reward=`` overrides a mode's own."""
    assert BeetleEnv(task="ch4-simple").task.reward_mode == "simple"
    assert BeetleEnv(task="ch4-simple", reward="fuzzy").task.reward_mode == "fuzzy"
    assert BeetleEnv(task="ch4", reward="simple").task == BeetleEnv(task="ch4-simple").task
    assert BeetleEnv(task="ch5-noshare").task == BeetleEnv(task="ch5").task


def test_arena_and_rulebase_by_name():
    env = BeetleEnv(arena="open_ch3", rulebase="reward_ch4")
    assert env.task.arena.name == "open_ch3" and env.task.rulebase.name == "reward_ch4"


# ----------------------------------------------------------------------------- pool, seeding


def test_reset_with_a_seed_is_the_simulator_stream_of_briq_run():
    env = BeetleEnv()
    env.reset(seed=42)
    params = SimParams()
    rng = sim_rng(42, 0)
    campaign = start_campaign(params, rng)
    campaign, k, react = enter_episode(campaign, 0, params, rng)
    assert env.np_random.bit_generator.state == rng.bit_generator.state
    assert (env.env_state.run.insect_no, env.env_state.run.reactivity) == (k, react)


def test_resets_without_a_seed_go_on_with_the_pool_and_the_clock():
    env = BeetleEnv()
    params = SimParams()
    _, _, last, _ = _until_end(env, 5)
    assert last["episode"] == 0 and last["insect"] == 0
    seen = []
    for e in range(1, 6):
        _, info = env.reset()
        assert info["t"] == pytest.approx(last["t"] + params.rest_between_s)
        assert (info["episode"], info["insect"]) == (e, insect_of(e, params))
        seen.append(info["insect"])
        for k in range(10_000):
            _, _, te, tr, last = env.step(k % 8)
            if te or tr:
                break
    assert seen == [0, 0, 0, 1, 1]  # blocks of episodes_per_day = 4
    _, info = env.reset(seed=5)
    assert (info["episode"], info["t"]) == (0, 0.0)


def test_a_reset_mid_episode_aborts_it_and_goes_on():
    env = BeetleEnv()
    env.reset(seed=1)
    _, _, _, _, info = env.step(0)
    _, nxt = env.reset()
    assert nxt["episode"] == 1
    assert nxt["t"] == pytest.approx(info["t"] + SimParams().rest_between_s)


def test_the_same_seed_gives_the_same_episode():
    a = _play(BeetleEnv(), 9, [0, 1, 2, 3, 4, 5, 6, 7])
    b = _play(BeetleEnv(), 9, [0, 1, 2, 3, 4, 5, 6, 7])
    assert [s[0].tolist() for s in a[1]] == [s[0].tolist() for s in b[1]]
    assert [s[1] for s in a[1]] == [s[1] for s in b[1]]
    c = _play(BeetleEnv(), 10, [0, 1, 2, 3, 4, 5, 6, 7])
    assert [s[0].tolist() for s in a[1]] != [s[0].tolist() for s in c[1]]


# ----------------------------------------------------------------------------- render


def test_render_ansi_draws_the_grid_and_the_status():
    env = BeetleEnv(render_mode="ansi")
    env.reset(seed=0)
    text = env.render()
    lines = text.splitlines()
    assert len(lines) == 17 and all(len(r) == 24 for r in lines[:16])
    # the insect's cell (18, 12) is row 16 − 1 − 12 = 3 from the top; the robot's (15, 14)
    assert lines[3][18] == "B" and lines[1][15] == "1"
    assert lines[16] == "episode 0 t=0.0s iterations=0 area=1 state=37"
    bare = BeetleEnv()
    bare.reset(seed=0)
    with pytest.warns(UserWarning, match="render_mode='ansi'"):
        assert bare.render() is None


# ----------------------------------------------------------------------------- imports


def _python(code: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)


def test_import_briq_does_not_import_the_envs_or_gymnasium():
    r = _python("import sys, briq; print('briq.envs' in sys.modules, 'gymnasium' in sys.modules)")
    assert r.stdout.strip() == "False False", r.stderr


def test_without_gymnasium_the_import_error_names_the_extra():
    r = _python("import sys; sys.modules['gymnasium'] = None\nimport briq.envs")
    assert r.returncode == 1
    last = r.stderr.strip().splitlines()[-1]
    assert last.startswith("ImportError: briq.envs needs gymnasium, which is not installed: ")
    assert 'pip install "briq[gym]"' in last


def test_without_pettingzoo_only_the_parallel_env_fails():
    r = _python(
        "import sys; sys.modules['pettingzoo'] = None\n"
        "import briq.envs; briq.envs.BeetleEnv()\n"
        "from briq.envs import BeetleParallelEnv"
    )
    assert "ImportError: briq.envs.BeetleParallelEnv needs pettingzoo" in r.stderr


def test_gym_make_finds_the_env_by_module_colon_id_without_the_import():
    r = _python(
        "import gymnasium as gym\n"
        "env = gym.make('briq.envs:briq/Beetle-v0', observation='state')\n"
        "print(env.reset(seed=0)[0])"
    )
    assert r.stdout.strip() == "37", r.stderr
