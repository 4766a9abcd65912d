"""Properties of the simulator that a wrong model cannot pass."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st

import briq
from briq import sim
from briq.geometry.segments import point_segment_distance, segments_cross
from briq.sim.model import FOLLOW, WALL, spray_point
from tests.worlds import policy_run

P = sim.SimParams()
OPEN = briq.load_arena("open_ch3")
MAZE = briq.load_arena("maze_ch4")


def _responded(side_deg: float, rng: np.random.Generator) -> bool:
    """Whether a resting insect facing 0° starts to follow a puff sprayed from side_deg."""
    ins = sim.Insect(1100.0, 900.0, 0.0)
    a = math.radians(side_deg)
    robot = sim.Robot(1100.0 + 230.0 * math.cos(a), 900.0 + 230.0 * math.sin(a), 0.0)
    px, py = spray_point(robot, ins, P, ())
    puffs = (sim.Puff(px, py, 0.0, 1.0),)
    for _ in range(round(P.robot.react_s / P.insect.dt_s)):
        ins = sim.insect_step(ins, puffs, OPEN, P, rng)
        if ins.mode == FOLLOW:
            return True
    return False


def test_a_puff_at_the_head_is_followed_more_often_than_one_at_the_rear():
    rng = np.random.default_rng(20151)
    n = 400
    head = sum(_responded(0.0, rng) for _ in range(n)) / n
    rear = sum(_responded(180.0, rng) for _ in range(n)) / n
    se = math.sqrt(head * (1 - head) / n + rear * (1 - rear) / n)
    # One-sided, 3 standard errors from the sample size: a model that ignored where
    # the antennae are (equal rates) fails this with probability ~0.1 %.
    assert head - rear > 3 * se, (head, rear, se)
    assert head > 0.5  # and the head puff works most of the time


@given(
    seed=st.integers(0, 2**32 - 1),
    x=st.floats(20.0, 2180.0),
    y=st.floats(20.0, 1780.0),
    heading=st.floats(0.0, 359.9),
    arena=st.sampled_from([OPEN, MAZE]),
)
def test_the_insect_stays_on_the_platform_and_never_crosses_a_wall(seed, x, y, heading, arena):
    rng = np.random.default_rng(seed)
    walls = sim.interior_walls(arena)
    ins = sim.Insect(x, y, heading, mode=sim.MODES.index("walk"))
    w, h = arena.size_mm
    for k in range(300):
        puffs = (sim.Puff(ins.x + 30.0, ins.y, ins.t, 1.0),) if k % 40 == 0 else ()
        new = sim.insect_step(ins, puffs, arena, P, rng, walls)
        assert 0.0 <= new.x <= w and 0.0 <= new.y <= h
        for seg in walls:
            if (new.x, new.y) != (ins.x, ins.y):
                assert not segments_cross(ins.x, ins.y, new.x, new.y, seg)
        assert 0.0 <= new.heading < 360.0 and 0.0 <= new.habituation < 1.0
        ins = new


@given(seed=st.integers(0, 2**32 - 1))
def test_the_same_seed_gives_the_same_trajectory(seed):
    def run(s: int):
        return policy_run(sim.random_action, OPEN, P, s, 1)

    (a, log_a), (b, log_b) = run(seed), run(seed)
    assert a == b and log_a == log_b
    assert len(log_a[0]["path"]) >= 1 and log_a[-1]["type"] == "episode"


def test_habituation_grows_while_following_and_recovers_with_rest():
    rng = np.random.default_rng(0)
    ins = sim.Insect(1100.0, 900.0, 0.0, mode=FOLLOW, mode_left_s=1e9)
    p = sim.sim_params_from_dict({"insect": {"sudden_turn_per_s": 0.0}})
    for _ in range(100):
        ins = sim.insect_step(ins, (), OPEN, p, rng)
    grown = ins.habituation
    assert grown == pytest.approx(1 - (1 - 0.004 * 0.2) ** 100, rel=1e-9)
    ins = ins._replace(mode=sim.MODES.index("rest"), x=1100.0, y=900.0)
    for _ in range(100):
        ins = sim.insect_step(ins, (), OPEN, p, rng)
    assert ins.habituation < grown


MAZE_WALLS = sim.interior_walls(MAZE)
_x = st.floats(40.0, 2160.0)
_y = st.floats(40.0, 1760.0)


def _free(x: float, y: float, clearance: float) -> bool:
    return all(point_segment_distance(x, y, w) >= clearance for w in MAZE_WALLS)


@given(
    seed=st.integers(0, 2**32 - 1),
    robot=st.tuples(_x, _y),
    insect=st.tuples(_x, _y, st.floats(0.0, 359.9)),
    target=st.tuples(st.floats(-500.0, 2700.0), st.floats(-500.0, 2300.0)),
)
def test_the_robot_stays_on_the_platform_off_the_walls_and_off_the_insect(
    seed, robot, insect, target
):
    """Whatever the target, every step of the drive and of the retreat keeps the three rules."""
    contact = sim.contact_mm(P)
    r = P.robot.radius_mm
    ins = sim.Insect(*insect, mode=sim.MODES.index("walk"))
    assume(_free(*robot, r) and _free(ins.x, ins.y, 1.0))
    assume(math.hypot(robot[0] - ins.x, robot[1] - ins.y) >= contact)
    rng = np.random.default_rng(seed)
    bot = sim.Robot(*robot, 0.0)
    x0, y0, x1, y1 = sim.robot_bounds(MAZE, P.robot)
    for k in range(150):
        goal = sim.reachable_target(ins, target, MAZE, P, MAZE_WALLS)
        new = (
            sim.robot_toward(bot, goal, ins, MAZE, P, MAZE_WALLS, P.insect.dt_s)
            if k < 100
            else sim.robot_retreat(bot, ins, MAZE, P, MAZE_WALLS, P.insect.dt_s)
        )
        if (new.x, new.y) != (bot.x, bot.y):
            assert x0 <= new.x <= x1 and y0 <= new.y <= y1
            for seg in MAZE_WALLS:
                assert not segments_cross(bot.x, bot.y, new.x, new.y, seg)
            assert _free(new.x, new.y, r * (1 - 1e-9))
        assert math.hypot(new.x - ins.x, new.y - ins.y) >= contact
        bot = new
        ins = sim.insect_step(ins, (), MAZE, P, rng, MAZE_WALLS, (bot.x, bot.y))
        assert (
            math.hypot(bot.x - ins.x, bot.y - ins.y) >= contact
        )  # nor does the insect walk into it


@given(
    seed=st.integers(0, 2**32 - 1),
    y=st.floats(200.0, 1600.0),
    puff_dx=st.floats(-60.0, 60.0),
    puff_dy=st.floats(-60.0, 60.0),
)
def test_a_wall_following_insect_moves_the_same_with_or_without_odor(seed, y, puff_dx, puff_dy):
    ins = sim.Insect(2200.0 - P.insect.body_radius_mm - 1.0, y, 90.0, mode=WALL, mode_left_s=1e9)
    puffs = (sim.Puff(ins.x + puff_dx, ins.y + puff_dy, 0.0, 1.0),)
    a, b = np.random.default_rng(seed), np.random.default_rng(seed)
    with_odor, without = ins, ins
    for _ in range(50):
        with_odor = sim.insect_step(with_odor, puffs, OPEN, P, a)
        without = sim.insect_step(without, (), OPEN, P, b)
        assert with_odor == without
