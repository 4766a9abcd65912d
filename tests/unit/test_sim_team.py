"""Several robots around one insect (chapter 5, issue #13): the simulator's side."""

from __future__ import annotations

import math
import re
from dataclasses import replace

import numpy as np
import pytest

import briq
from briq import sim
from briq.geometry.segments import point_segment_distance
from briq.protocol.messages import EpisodeEnd, ObservationMsg, message_to_dict
from briq.sim.model import spray_point
from briq.tasks.reaction import action_point
from tests.worlds import HAND_PARAMS

P = HAND_PARAMS
P2 = replace(P, n_robots=2)
MAZE = briq.load_arena("maze_ch4")
SECOND = (1650.0, 1650.0, 180.0)  # 200 mm right of robot 1's start, clear of the walls
TWO = replace(MAZE, other_robot_starts=(SECOND,))
WALLS = sim.interior_walls(MAZE)
R = P.robot.radius_mm
# An insect that stays where it is and answers no odor: the robots alone decide the times.
STILL = replace(P2, insect=replace(P.insect, rest_to_walk_per_s=0.0, response_rate_per_s=0.0))


class TwoRobots:
    """A scripted two-robot agent: robot 1 at 230 mm, robot 2 at 260 mm on the opposite side.

    Its state counts the observations; action k's direction is k mod 8 (robot 2: k + 4).
    It keeps every message it was sent in ``seen``.
    """

    def __init__(self, drop: str | None = None, rename: str | None = None) -> None:
        self.seen: list[object] = []
        self.drop, self.rename = drop, rename

    def respond(self, n, message):
        self.seen.append(message)
        if isinstance(message, EpisodeEnd):
            return 0, {"type": "episode_end", "result": message.result, "reason": message.reason}
        x, y, _ = message.observation.insect
        a = n % 8
        acts = []
        pairs = zip(message.robot_ids, (a, (a + 4) % 8), (230.0, 260.0), strict=False)
        for rid, direction, d in pairs:  # one robot: its first pair only
            tx, ty = action_point((x, y), direction, d)
            rid = self.rename if rid == self.drop and self.rename else rid
            if rid != self.drop or self.rename:
                acts.append({"robot": rid, "target": {"x": tx, "y": ty}, "spray": True})
        return n + 1, {"type": "actions", "actions": acts}


def _episodes(agent, arena=TWO, params=P2, seed=5, episodes=2):
    log = []
    recs, _ = sim.run_episodes(
        agent,
        0,
        sim.ArenaStage(arena, params),
        episodes,
        np.random.default_rng(seed),
        on_record=log.append,
    )
    return recs, log


# ----------------------------------------------------------------------------- parameters


def test_n_robots_is_read_as_an_integer_and_round_trips():
    p = sim.sim_params_from_dict({"n_robots": 2})
    assert p.n_robots == 2 and P.n_robots == 1
    assert sim.sim_params_to_dict(p)["n_robots"] == 2
    assert sim.sim_params_from_dict(sim.sim_params_to_dict(p)) == p


@pytest.mark.parametrize(
    ("value", "message"),
    [
        (1.5, "n_robots: expected an integer, got 1.5"),
        (True, "n_robots: expected an integer, got true"),
        (0, "n_robots must be an integer in [1, 8], got 0"),
        (9, "n_robots must be an integer in [1, 8], got 9"),
    ],
)
def test_n_robots_outside_1_to_8_is_refused(value, message):
    with pytest.raises(sim.SimError, match=re.escape(message)):
        sim.sim_params_from_dict({"n_robots": value})


def test_ch5_sim_params_are_the_thesis_numbers_over_the_base():
    base = sim.sim_params_from_dict({"robot": {"react_s": 5.0}, "rest_between_s": 60.0})
    p = sim.ch5_sim_params(base)
    assert (p.n_robots, p.n_insects, p.episodes_per_day, p.max_episode_s) == (2, 4, 4, 900.0)
    assert p.robot.react_s == 5.0 and p.rest_between_s == 60.0 and p.insect == base.insect
    assert sim.ch5_sim_params() == replace(
        sim.SimParams(), n_robots=2, n_insects=4, episodes_per_day=4, max_episode_s=900.0
    )
    assert p.problems() == []


# ----------------------------------------------------------------------------- the world


def test_the_second_start_is_clear_of_walls_edges_and_insect():
    x, y, _ = SECOND
    assert all(point_segment_distance(x, y, w) >= R for w in MAZE.walls)
    ix, iy, _ = MAZE.insect_start
    assert math.hypot(x - ix, y - iy) >= P.robot.retreat_mm
    assert math.hypot(x - MAZE.robot_start[0], y - MAZE.robot_start[1]) == 200.0


def test_start_world_places_every_robot_and_one_by_default():
    w = sim.start_world(TWO, 1.0, params=P2)
    assert w.robot == sim.Robot(*MAZE.robot_start) and w.others == (sim.Robot(*SECOND),)
    assert w.robots == (sim.Robot(*MAZE.robot_start), sim.Robot(*SECOND))
    assert sim.start_world(TWO, 1.0).others == ()  # no params: one robot, as before
    assert sim.start_world(TWO, 1.0, params=P).others == ()
    p = sim.pose(w)
    assert p.others == (SECOND,) and p.robots == (MAZE.robot_start, SECOND)


def test_start_world_with_too_few_start_poses_names_both_numbers():
    with pytest.raises(
        sim.SimError, match=re.escape("gives 1 robot start pose(s), the simulator's n_robots is 2")
    ):
        sim.start_world(MAZE, 1.0, params=P2)
    with pytest.raises(
        sim.SimError, match=re.escape("gives 2 robot start pose(s), the simulator's n_robots is 3")
    ):
        sim.start_world(TWO, 1.0, params=replace(P, n_robots=3))


def test_start_world_refuses_overlapping_robots_and_a_robot_on_the_insect():
    rx, ry, _ = MAZE.robot_start
    near = replace(MAZE, other_robot_starts=((rx + 70.0, ry, 0.0),))
    with pytest.raises(
        sim.SimError, match=re.escape("robots 1 and 2 start 70.0 mm apart, less than two robot")
    ):
        sim.start_world(near, 1.0, params=P2)
    ix, iy, _ = MAZE.insect_start
    on = replace(MAZE, other_robot_starts=((ix + 50.0, iy, 0.0),))
    with pytest.raises(sim.SimError, match=re.escape("robot 2 starts at")):
        sim.start_world(on, 1.0, params=P2)


def test_positional_worlds_and_poses_keep_working():
    ins, bot = sim.Insect(1.0, 2.0, 0.0), sim.Robot(3.0, 4.0, 0.0)
    w = sim.World(ins, bot, (), 5.0)
    assert w.others == () and w.robots == (bot,) and w.t0 == 5.0
    assert sim.Pose(0.0, (1.0, 2.0, 0.0), (3.0, 4.0, 0.0)).others == ()


# ----------------------------------------------------------------------------- the obstacles


def test_a_robot_does_not_drive_into_another():
    ins = sim.Insect(1100.0, 500.0, 0.0)
    bot = sim.Robot(500.0, 300.0, 0.0)
    free = sim.robot_toward(bot, (700.0, 300.0), ins, MAZE, P, WALLS, 0.2)
    assert free == sim.Robot(520.0, 300.0, 0.0)  # 100 mm/s for 0.2 s, straight on
    assert sim.robot_toward(bot, (700.0, 300.0), ins, MAZE, P, WALLS, 0.2, ()) == free
    # 94 mm ahead: 74 mm after the step, exactly two radii, allowed
    assert (
        sim.robot_toward(bot, (700.0, 300.0), ins, MAZE, P, WALLS, 0.2, ((594.0, 300.0),)) == free
    )
    # 93 mm ahead: the step to 520 would leave 73 < 74 mm; it steps round, 45 deg left
    round_it = sim.robot_toward(bot, (700.0, 300.0), ins, MAZE, P, WALLS, 0.2, ((593.0, 300.0),))
    h = 20.0 / math.sqrt(2.0)
    assert tuple(round_it) == pytest.approx((500.0 + h, 300.0 + h, 45.0))
    assert math.hypot(round_it.x - 593.0, round_it.y - 300.0) >= 2 * R
    # boxed in: two robots ahead-left and ahead-right block the way and every detour
    box = ((540.0, 370.0), (540.0, 230.0))
    assert sim.robot_toward(bot, (700.0, 300.0), ins, MAZE, P, WALLS, 0.2, box) == bot
    # the insect in the way is not stepped round (as with one robot): it waits
    near = sim.Insect(587.0, 300.0, 0.0)  # the step to 520 would be 67 - 0 = 67: allowed
    assert sim.robot_toward(bot, (700.0, 300.0), near, MAZE, P, WALLS, 0.2, box[:1]) == (
        sim.robot_toward(bot, (700.0, 300.0), near, MAZE, P, WALLS, 0.2)
    )


def test_a_retreating_robot_does_not_back_into_another():
    ins = sim.Insect(1000.0, 500.0, 0.0)
    bot = sim.Robot(1080.0, 500.0, 0.0)  # 80 mm from the insect: backs off along +x
    alone = sim.robot_retreat(bot, ins, MAZE, P, WALLS, 0.2)
    assert alone == sim.Robot(1100.0, 500.0, 0.0)
    behind = ((1170.0, 500.0),)  # straight back is blocked (70 mm); away and aside is free
    got = sim.robot_retreat(bot, ins, MAZE, P, WALLS, 0.2, behind)
    assert got != bot and got != alone
    assert math.hypot(got.x - 1170.0, got.y - 500.0) >= 2 * R
    assert math.hypot(got.x - ins.x, got.y - ins.y) > 80.0


def test_the_insect_is_blocked_by_every_robot():
    walk = sim.MODES.index("walk")
    p = replace(P, insect=replace(P.insect, walk_turn_deg_sqrt_s=0.0, walk_to_rest_per_s=0.0))
    ins = sim.Insect(1000.0, 500.0, 0.0, mode=walk)  # walks +x, 1.6 mm a step
    far, ahead = (1500.0, 500.0), (1068.0, 500.0)  # 68 mm ahead: a step would leave 66.4 < 67
    moved = sim.insect_step(ins, (), MAZE, p, np.random.default_rng(0), WALLS, far)
    assert moved.x == pytest.approx(1001.6)
    for robots in ((far, ahead), (ahead, far), (ahead,)):
        stay = sim.insect_step(ins, (), MAZE, p, np.random.default_rng(0), WALLS, robots)
        assert (stay.x, stay.y) == (1000.0, 500.0)
    assert sim.insect_step(ins, (), MAZE, p, np.random.default_rng(0), WALLS, ahead) == stay
    both_far = sim.insect_step(ins, (), MAZE, p, np.random.default_rng(0), WALLS, (far, far))
    assert both_far == moved


# ----------------------------------------------------------------------------- one iteration


def test_two_puffs_add_and_both_spray_at_the_same_moment():
    w = sim.start_world(TWO, 1.0, params=STILL)
    ix, iy = w.insect.x, w.insect.y
    targets = (action_point((ix, iy), 0, 230.0), action_point((ix, iy), 4, 260.0))
    it = sim.run_actions(w, targets, TWO, STILL, np.random.default_rng(1))
    s = it.spray_start
    assert it.stop is None and len(it.world.puffs) == 2
    a, b = it.world.puffs
    assert a.t0 == b.t0 == s.t
    ins = sim.Insect(*s.insect)
    assert (a.x, a.y) == spray_point(sim.Robot(*s.robot), ins, STILL, WALLS)
    assert (b.x, b.y) == spray_point(sim.Robot(*s.others[0]), ins, STILL, WALLS)
    # odor from both adds: at each antenna and at the insect, both = the sum, >= each alone
    for x, y in (*sim.antennae(ins, STILL.insect), (ins.x, ins.y)):
        t = s.t + 1.0
        ca = sim.concentration((a,), x, y, t, STILL.odor, WALLS)
        cb = sim.concentration((b,), x, y, t, STILL.odor, WALLS)
        both = sim.concentration((a, b), x, y, t, STILL.odor, WALLS)
        assert both == ca + cb and both >= ca > 0.0 and both >= cb > 0.0


def test_the_spray_waits_for_the_last_robot_to_arrive():
    # Robot 1 stands on its target; robot 2 must drive round the insect to the far side.
    w = sim.start_world(TWO, 1.0, params=STILL)
    ix, iy = w.insect.x, w.insect.y
    far = action_point((ix, iy), 4, 260.0)  # left of the insect
    targets = ((w.robot.x, w.robot.y), far)
    it = sim.run_actions(w, targets, TWO, STILL, np.random.default_rng(2))
    s = it.spray_start
    second = math.hypot(far[0] - SECOND[0], far[1] - SECOND[1])  # its straight way: ~551 mm
    # no sooner than robot 2 could arrive: its k-th step (20 mm) is taken at t = (k - 1) dt
    assert s.t + STILL.insect.dt_s >= second / STILL.robot.speed_mm_s
    assert s.t < STILL.robot.travel_timeout_s  # and it did arrive, before the timeout
    assert s.others[0][:2] == pytest.approx(far) and s.robot[:2] == targets[0]
    assert it.world.insect.t == pytest.approx(s.t + STILL.robot.react_s)
    # alone, robot 1 (on its target) sprays at once, at the first step (t = t0 = 0)
    one = sim.run_action(w._replace(others=()), targets[0], TWO, P, np.random.default_rng(2))
    assert one.spray_start.t == 0.0


def test_without_arrival_the_spray_comes_at_the_travel_timeout():
    w = sim.start_world(TWO, 1.0, params=STILL)
    # robot 2's target is robot 1's position: it can never get there
    targets = ((w.robot.x, w.robot.y), (w.robot.x, w.robot.y))
    it = sim.run_actions(w, targets, TWO, STILL, np.random.default_rng(3))
    # at the first step at or after the timeout (the clock sums 0.2 s steps: 20.2 s)
    timeout = STILL.robot.travel_timeout_s
    assert timeout <= it.spray_start.t < timeout + STILL.insect.dt_s + 1e-9
    apart = math.hypot(it.spray_start.robot[0] - it.spray_start.others[0][0],
                       it.spray_start.robot[1] - it.spray_start.others[0][1])  # fmt: skip
    assert apart >= 2 * R


def test_sprays_choose_which_robots_spray_and_counts_are_checked():
    w = sim.start_world(TWO, 1.0, params=STILL)
    targets = ((w.robot.x, w.robot.y), SECOND[:2])
    it = sim.run_actions(w, targets, TWO, STILL, np.random.default_rng(4), sprays=(False, True))
    (puff,) = it.world.puffs
    ins = sim.Insect(*it.spray_start.insect)
    assert (puff.x, puff.y) == spray_point(sim.Robot(*it.spray_start.others[0]), ins, P, WALLS)
    with pytest.raises(sim.SimError, match=re.escape("expected one target per robot (2), got 1")):
        sim.run_actions(w, targets[:1], TWO, STILL, np.random.default_rng(4))
    with pytest.raises(sim.SimError, match=re.escape("one spray flag per robot (2), got 3")):
        sim.run_actions(w, targets, TWO, STILL, np.random.default_rng(4), sprays=(True,) * 3)


def test_a_second_robot_touching_the_insect_is_a_collision():
    w = sim.start_world(MAZE, 1.0)
    on = sim.Robot(w.insect.x + 50.0, w.insect.y, 0.0)  # 50 < 67 mm: the bodies overlap
    it = sim.run_actions(
        w._replace(others=(on,)), ((w.robot.x, w.robot.y), (on.x, on.y)), MAZE, P2,
        np.random.default_rng(0),
    )  # fmt: skip
    assert it.stop == "collision"


# run_action is run_actions with one target (one loop, not two); that one robot still
# gives the bytes it gave before several robots is tests/golden/test_transcripts.py's.


# ----------------------------------------------------------------------------- episodes


def test_observations_carry_both_robots_and_the_log_adds_others():
    agent = TwoRobots()
    _, log = _episodes(agent, episodes=1)
    obs = [m for m in agent.seen if isinstance(m, ObservationMsg)]
    assert obs[0].robot_ids == ("epuck1", "epuck2") == sim.robot_ids(2)
    first = obs[0].observation
    assert first.robot == MAZE.robot_start[:2] and first.others == (SECOND[:2],)
    assert first.robot_heading == MAZE.robot_start[2] and first.other_headings == (SECOND[2],)
    assert first.spray_start is None and len(obs[1].observation.spray_start.others) == 1
    d = message_to_dict(obs[1])
    assert [r["id"] for r in d["robots"]] == ["epuck1", "epuck2"]
    assert [r["id"] for r in d["spray_start"]["robots"]] == ["epuck1", "epuck2"]
    steps = [r for r in log if r["type"] == "step"]
    assert steps[0]["others"] == [list(SECOND)]
    for s in steps:
        (o,) = s["others"]
        assert math.hypot(s["robot"][0] - o[0], s["robot"][1] - o[1]) >= 2 * R


def test_one_robot_step_records_keep_their_keys():
    _, log = _episodes(TwoRobots(), arena=TWO, params=P, episodes=1)
    step = next(r for r in log if r["type"] == "step")
    assert list(step) == ["type", "episode", "insect_no", "t", "insect", "robot", "path", "reply"]


def test_the_same_seed_gives_the_same_two_robot_episodes():
    a, log_a = _episodes(TwoRobots(), seed=11)
    b, log_b = _episodes(TwoRobots(), seed=11)
    assert a == b and log_a == log_b
    assert sum(r.iterations for r in a) > 2 and {r.reason for r in a} <= {
        "goal", "restricted", "time-out",
    }  # fmt: skip
    c, _ = _episodes(TwoRobots(), seed=12)
    assert c != a


@pytest.mark.parametrize(
    ("agent", "message"),
    [
        (TwoRobots(drop="epuck2"), "controller's actions reply has no action for robot epuck2"),
        (
            TwoRobots(drop="epuck2", rename="epuck7"),
            'controller\'s actions[1] is for robot "epuck7", not one of epuck1, epuck2',
        ),
        (
            TwoRobots(drop="epuck2", rename="epuck1"),
            "controller's actions reply has two actions for robot 'epuck1'",
        ),
    ],
)
def test_a_reply_without_one_action_per_robot_is_a_loop_error(agent, message):
    with pytest.raises(sim.LoopError, match=re.escape(message)):
        _episodes(agent, episodes=1)


def test_an_action_without_a_target_names_its_robot():
    class NoTarget(TwoRobots):
        def respond(self, n, message):
            n, reply = super().respond(n, message)
            if reply["type"] == "actions":
                del reply["actions"][1]["target"]
            return n, reply

    with pytest.raises(
        sim.LoopError, match=re.escape("controller's action for robot 'epuck2' has no usable")
    ):
        _episodes(NoTarget(), episodes=1)


def test_a_two_robot_episode_on_an_arena_with_one_start_is_refused():
    with pytest.raises(
        sim.SimError, match=re.escape("gives 1 robot start pose(s), the simulator's n_robots is 2")
    ):
        _episodes(TwoRobots(), arena=MAZE)
