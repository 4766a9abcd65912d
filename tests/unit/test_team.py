"""Chapter 5: the task (24 action points, eq. 5.2-5.3, the mask) and the team (Algorithms 4-5)."""

import json
import math
import re
from dataclasses import replace

import numpy as np
import pytest

import briq
from briq import (
    Ch5Task,
    LearnerError,
    Observation,
    Snapshot,
    TeamConfig,
    end_team_episode,
    init_team,
    team_step,
)
from briq.agents.expertise import expertise_score, measures_of

ARENA = briq.load_arena("arena_ch5")
TASK = Ch5Task()
PERCEPT = TASK.perceive(1, (1100.0, 900.0, 0.0))  # the mask does not depend on it
START = ARENA.insect_start
R1, R2 = ARENA.robot_starts[0][:2], ARENA.robot_starts[1][:2]


def _obs(t, insect, robots, spray=None):
    return Observation(t, insect, robots[0], spray, None, tuple(robots[1:]))


# ----------------------------------------------------------------------------- the task


@pytest.mark.parametrize(
    ("action", "expected"),
    [
        (0, (1230.0, 1000.0)),  # east at d1
        (8, (1260.0, 1000.0)),  # east at d2
        (16, (1290.0, 1000.0)),  # east at d3
        (2, (1000.0, 1230.0)),  # north at d1
        (12, (740.0, 1000.0)),  # west (direction 4) at d2
        (23, (1000.0 + 290 * math.sqrt(0.5), 1000.0 - 290 * math.sqrt(0.5))),  # 315 deg at d3
    ],
)
def test_action_a_is_direction_a_mod_8_at_distance_d_of_a_div_8(action, expected):
    assert TASK.action_target((1000.0, 1000.0), action) == pytest.approx(expected, abs=1e-9)


def test_there_are_24_action_points_and_three_fields():
    assert (TASK.n_states, TASK.n_actions, TASK.fields) == (64, 24, (1, 2, 3))
    assert [TASK.field_of(a) for a in (1, 2, 3)] == [0, 1, 2]
    with pytest.raises(briq.ReactionError, match=re.escape("area 4 is not one of the fields")):
        TASK.field_of(4)


def test_a_taken_point_masks_its_direction_at_every_distance_and_nothing_else():
    # d1, d2, d3 are 30 mm apart: closer than an e-puck's 74 mm, one place for two robots.
    # Neighbouring directions at d1 are 2 * 230 * sin(22.5 deg) = 176 mm apart: free.
    assert TASK.allowed_actions(PERCEPT, ()) == list(range(24))
    assert TASK.allowed_actions(PERCEPT, (8,)) == [a for a in range(24) if a % 8 != 0]
    literal = replace(TASK, separation_mm=0.0)
    assert literal.allowed_actions(PERCEPT, (8,)) == [a for a in range(24) if a != 8]
    assert replace(TASK, separation_mm=177.0).allowed_actions(PERCEPT, (0,)) == [
        a for a in range(24) if a % 8 not in (0, 1, 7) or (a >= 8 and a % 8 in (1, 7))
    ]


def test_reward_uses_robot_ks_own_positions_at_both_ends_eq_5_3():
    goal = (1100.0, 1000.0)
    # Robot 0 stays at 1230; robot 1 backs off from 770 to 700 while the insect walks 30 mm east.
    start = Snapshot(0.0, (1000.0, 1000.0, 0.0), (1230.0, 1000.0), ((770.0, 1000.0),))
    end = Snapshot(6.0, (1030.0, 1000.0, 0.0), (1230.0, 1000.0), ((700.0, 1000.0),))
    tau0, dd0, de0 = TASK.reward(start, end, goal, 0)
    tau1, dd1, de1 = TASK.reward(start, end, goal, 1)
    assert (dd0, de0) == pytest.approx((100.0 - 70.0, 230.0 - 200.0))  # eq. 5.2, 5.3
    # eq. 5.3: |q_b(t_s) - q_k(t_s)| - |q_b(t_e) - q_k(t_e)| = 230 - 330; eq. 4.2 would say -30.
    assert (dd1, de1) == pytest.approx((30.0, 230.0 - 330.0))
    rb = briq.load_rulebase("reward_ch5")
    assert tau0 == briq.evaluate(rb, 30.0, 30.0) and tau1 == briq.evaluate(rb, 30.0, -100.0)
    # Table 5.1: followed and toward the goal is good (A/B/C mix), not following and toward it bad (E).
    assert tau0 > 0 > tau1


def test_reward_refuses_a_robot_the_snapshots_do_not_have():
    s = Snapshot(0.0, (1000.0, 1000.0, 0.0), (1230.0, 1000.0))
    with pytest.raises(briq.ReactionError, match=re.escape("robot 1: the snapshots have 1 and 1")):
        TASK.reward(s, s, (0.0, 0.0), 1)


def test_task_problems_name_the_field():
    bad = replace(TASK, distances_mm=(230.0, -1.0), separation_mm=-2.0, max_seconds=0.0)
    assert bad.problems() == [
        "max_seconds must be positive or None, got 0.0",
        "distances_mm must be a tuple of one or more positive numbers, got (230.0, -1.0)",
        "separation_mm must be >= 0, got -2.0",
    ]


# ----------------------------------------------------------------------------- the team


def _no_explore(**kw):
    sch = briq.Schedules(
        briq.Schedule.constant(0.85), briq.Schedule.constant(0.95), briq.Schedule.constant(0.0)
    )
    return TeamConfig(schedules=sch, **kw)


def test_a_fresh_team_holds_one_zero_table_per_robot_and_field():
    team = init_team()
    assert team.q.shape == (2, 3, 64, 24) and not team.q.any() and not team.q.flags.writeable
    assert team.rewards == (((), (), ()), ((), (), ()))
    assert briq.PRESETS["ch5"] == TeamConfig().schedules


def test_first_observation_gives_each_robot_a_different_direction():
    team, d = team_step(
        TeamConfig(), init_team(), _obs(0.0, START, (R1, R2)), np.random.default_rng(3)
    )
    assert d.rewards is None and len(d.actions) == 2 and d.actions[0] % 8 != d.actions[1] % 8
    assert sorted(d.order) == [0, 1] and d.field == 0 and d.area == 1
    for a, (tx, ty) in zip(d.actions, d.targets, strict=True):
        assert math.dist((tx, ty), START[:2]) == pytest.approx(TASK.distances_mm[a // 8])
    assert team.pending.actions == d.actions and team.iteration == 1


def test_the_order_of_choice_is_drawn_each_iteration():
    orders = {
        team_step(TeamConfig(), init_team(), _obs(0.0, START, (R1, R2)), np.random.default_rng(s))[
            1
        ].order
        for s in range(20)
    }
    assert orders == {(0, 1), (1, 0)}


def test_each_robot_updates_its_own_table_of_the_field_with_its_own_reward():
    cfg = _no_explore()
    team, d0 = team_step(cfg, init_team(cfg), _obs(0.0, START, (R1, R2)), np.random.default_rng(0))
    t1, t2 = d0.targets
    x, y = START[0] - 30.0, START[1]  # the insect walked 30 mm west, toward robot 2's side
    spray = Snapshot(4.0, START, t1, (t2,))
    new, d1 = team_step(
        cfg, team, _obs(10.0, (x, y, 180.0), (t1, t2), spray), np.random.default_rng(0)
    )
    goal = briq.subgoal(1, ARENA)
    for k, tk in enumerate((t1, t2)):
        dd = math.dist(START[:2], goal) - math.dist((x, y), goal)
        de = math.dist(START[:2], tk) - math.dist((x, y), tk)
        assert (d1.dd[k], d1.de[k]) == pytest.approx((dd, de))
        tau = briq.evaluate(briq.load_rulebase("reward_ch5"), dd, de)
        assert d1.rewards[k] == pytest.approx(tau)
        # Q was 0 everywhere: Q(s, a_k) = (1 - 0.85) 0 + 0.85 (tau + 0.95 * 0).
        assert new.q[k, 0, d0.state, d0.actions[k]] == pytest.approx(0.85 * tau)
        assert np.count_nonzero(new.q[k]) == (tau != 0)
        assert new.rewards[k] == ((d1.rewards[k],), (), ())
    assert not team.q.any()  # the input team is unchanged


def test_sharing_gives_every_robot_the_score_weighted_mean_per_field():
    cfg = _no_explore()
    rng = np.random.default_rng(1)
    q = rng.uniform(-1, 1, (2, 3, 64, 24))
    q.setflags(write=False)
    rewards = (((0.5, 0.4), (), (-0.2,)), ((-0.6,), (0.1,), ()))
    team = replace(init_team(cfg), q=q, rewards=rewards, episode_start_t=0.0)
    shared = end_team_episode(cfg, team, "failure")
    avg, cnt, pst = measures_of(rewards)
    s = np.asarray(expertise_score(avg, cnt, pst))
    for f in range(3):
        w = s[:, f] / s[:, f].sum()
        want = w[0] * q[0, f] + w[1] * q[1, f]
        np.testing.assert_allclose(shared.q[0, f], want, rtol=1e-12)
        np.testing.assert_array_equal(shared.q[1, f], shared.q[0, f])
    assert shared.scores == tuple(tuple(r) for r in s.tolist()) and shared.shared
    assert shared.rewards == (((), (), ()), ((), (), ()))  # measures cover one episode
    assert (shared.episode, shared.failures) == (1, 1)


def test_the_control_group_scores_but_keeps_its_tables_apart():
    cfg = replace(_no_explore(), share=False, measures_over="run")
    q = np.random.default_rng(2).uniform(-1, 1, (2, 3, 64, 24))
    rewards = (((0.5,), (), ()), ((-0.6,), (), ()))
    team = replace(init_team(cfg), q=q, rewards=rewards, episode_start_t=0.0)
    out = end_team_episode(cfg, team, "success")
    np.testing.assert_array_equal(out.q, q)
    assert out.scores[0][0] > out.scores[1][0] and not out.shared
    # measures_over = "run" keeps them, summed: the next episode's measures count them.
    assert out.rewards == (((), (), ()), ((), (), ())) and out.history.count == ((1, 0, 0),) * 2
    assert (out.history.total[0][0], out.history.total[1][0]) == ((0.5, 0.0), (-0.6, 0.0))
    np.testing.assert_array_equal(briq.team_scores(cfg, out), briq.team_scores(cfg, team))


def test_schedules_follow_chapter_5_by_episode():
    cfg = TeamConfig()
    team = replace(init_team(cfg), episode_start_t=0.0)
    for _ in range(3):
        team = replace(end_team_episode(cfg, team, "failure"), episode_start_t=0.0)
    assert cfg.schedules.gamma.value_at(team.episode) == pytest.approx(0.95 - 3 * 0.008)
    assert cfg.schedules.epsilon.value_at(team.episode) == pytest.approx(0.3 - 3 * 0.02)
    assert cfg.schedules.alpha.value_at(team.episode) == 0.85


def test_an_observation_with_the_wrong_number_of_robots_is_refused():
    with pytest.raises(
        LearnerError, match=re.escape("the team drives 2 robot(s), the observation has 1")
    ):
        team_step(TeamConfig(), init_team(), _obs(0.0, START, (R1,)), np.random.default_rng(0))


def test_ending_twice_or_stepping_after_the_end_is_refused():
    team = init_team()
    with pytest.raises(LearnerError, match="no episode in progress"):
        end_team_episode(TeamConfig(), team, "failure")
    with pytest.raises(
        LearnerError, match=re.escape("result must be one of success, failure, aborted")
    ):
        end_team_episode(TeamConfig(), team, "won")


def test_a_goal_observation_ends_the_episode_and_rewards_the_last_actions():
    cfg = TeamConfig()
    team, d0 = team_step(cfg, init_team(cfg), _obs(0.0, START, (R1, R2)), np.random.default_rng(0))
    team = replace(team, area=3)
    goal = briq.subgoal(3, ARENA)
    new, d = team_step(cfg, team, _obs(9.0, (*goal, 0.0), d0.targets), np.random.default_rng(0))
    assert (d.outcome, d.reason, d.actions) == ("success", "goal", None)
    assert new.outcome == "success" and len(d.rewards) == 2


def test_a_team_round_trips_through_its_json_form():
    cfg = TeamConfig()
    rng = np.random.default_rng(5)
    team, d0 = team_step(cfg, init_team(cfg), _obs(0.0, START, (R1, R2)), rng)
    spray = Snapshot(3.0, START, d0.targets[0], (d0.targets[1],))
    team, _ = team_step(cfg, team, _obs(9.0, START, d0.targets, spray), rng)
    d = json.loads(json.dumps(briq.team_to_dict(team, cfg)))
    back = briq.team_from_dict(d, cfg)
    assert briq.team_to_dict(back, cfg) == briq.team_to_dict(team, cfg)
    np.testing.assert_array_equal(back.q, team.q)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"share": False}, "state was written for share false, not true"),
        ({"robots": 3}, "state was written for robots 3, not 2"),
        ({"schema": "briq.learner/1"}, "schema must be 'briq.team/2', got \"briq.learner/1\""),
    ],
)
def test_a_team_state_for_another_setup_is_refused(change, message):
    d = briq.team_to_dict(init_team(), TeamConfig()) | change
    with pytest.raises(LearnerError, match=re.escape(message)):
        briq.team_from_dict(d, TeamConfig())


def test_a_corrupt_team_state_names_every_problem():
    d = briq.team_to_dict(init_team(), TeamConfig())
    d["q"] = [[[[0.0]]]]
    d["rewards"] = [[[2.0], [], []], [[], [], []]]
    d["episode"] = -1
    with pytest.raises(LearnerError) as err:
        briq.team_from_dict(d, TeamConfig())
    msg = str(err.value)
    assert "q must be 2 x 3 x 64 x 24, got shape (1, 1, 1, 1)" in msg
    assert "rewards must be 2 x 3 lists of rewards in [-1, 1]" in msg
    assert "episode must be a non-negative integer, got -1" in msg


def test_team_config_files_take_the_team_keys_and_refuse_the_others():
    cfg = briq.team_config_from_dict(
        {"epsilon": 0.1, "delta": 0.2, "measures_over": "run", "max_seconds": 600}, TeamConfig()
    )
    assert (cfg.schedules.epsilon.start, cfg.delta, cfg.measures_over) == (0.1, 0.2, "run")
    assert cfg.task.max_seconds == 600.0
    with pytest.raises(
        LearnerError, match=re.escape("unknown config key 'standoff_mm' for a team")
    ):
        briq.team_config_from_dict({"standoff_mm": 230}, TeamConfig())
    with pytest.raises(LearnerError, match=re.escape("measures_over must be one of episode, run")):
        briq.team_config_from_dict({"measures_over": "day"}, TeamConfig())


def _random_team(cfg, seed):
    q = np.random.default_rng(seed).uniform(-1, 1, (2, 3, 64, 24))
    q.setflags(write=False)
    return replace(init_team(cfg), q=q)


def test_eq_5_1_updates_the_table_of_the_field_the_action_was_chosen_in():
    # Review: pin which table is updated, and that the next state's value is read from
    # that same field's table (eq. 5.1 prints l on both sides), even when the insect
    # crossed into another area meanwhile.
    cfg = _no_explore()
    team = _random_team(cfg, 7)
    q = team.q
    team, d0 = team_step(cfg, team, _obs(0.0, START, (R1, R2)), np.random.default_rng(0))
    into_area_2 = (600.0, 700.0, 180.0)  # cell (6, 6): x < 8, so Algorithm 1 says area 2
    spray = Snapshot(4.0, START, d0.targets[0], (d0.targets[1],))
    new, d1 = team_step(
        cfg, team, _obs(10.0, into_area_2, d0.targets, spray), np.random.default_rng(0)
    )
    assert (d0.field, d1.field, d1.area) == (0, 1, 2)
    for k in range(2):
        s, a, s1 = d0.state, d0.actions[k], d1.state
        want = 0.15 * q[k, 0, s, a] + 0.85 * (d1.rewards[k] + 0.95 * q[k, 0, s1].max())
        assert new.q[k, 0, s, a] == pytest.approx(want, rel=1e-12)
        changed = np.argwhere(new.q != q)
        assert [tuple(c) for c in changed if c[0] == k] == [(k, 0, s, a)]
    assert new.rewards == ((d1.rewards[:1], (), ()), (d1.rewards[1:], (), ()))


def test_a_terminal_update_adds_no_future_value():
    cfg = _no_explore()
    team = _random_team(cfg, 8)
    team, d0 = team_step(cfg, team, _obs(0.0, START, (R1, R2)), np.random.default_rng(0))
    q = team.q
    team = replace(team, area=3)
    goal = (*briq.subgoal(3, ARENA), 0.0)
    new, d = team_step(cfg, team, _obs(9.0, goal, d0.targets), np.random.default_rng(0))
    assert d.outcome == "success"
    for k in range(2):
        s, a = d0.state, d0.actions[k]
        assert new.q[k, 0, s, a] == pytest.approx(0.15 * q[k, 0, s, a] + 0.85 * d.rewards[k])


def test_a_team_whose_episode_ended_refuses_the_next_observation():
    cfg = TeamConfig()
    team, d0 = team_step(cfg, init_team(cfg), _obs(0.0, START, (R1, R2)), np.random.default_rng(0))
    team = replace(team, area=3)
    goal = (*briq.subgoal(3, ARENA), 0.0)
    ended, _ = team_step(cfg, team, _obs(9.0, goal, d0.targets), np.random.default_rng(0))
    with pytest.raises(
        LearnerError, match=re.escape("episode 0 is over (success): call end_team_episode")
    ):
        team_step(cfg, ended, _obs(10.0, goal, d0.targets), np.random.default_rng(0))


def test_a_team_states_bad_q_entry_is_named_by_its_index():
    d = briq.team_to_dict(init_team(), TeamConfig())
    d["q"][1][2][63][23] = "0.5"
    with pytest.raises(LearnerError, match=re.escape('q[1][2][63][23] must be finite, got "0.5"')):
        briq.team_from_dict(d, TeamConfig())
