"""Issue #25 item 7: the Python API given wrong types and values answers with briq's errors.

Each call below once raised a raw ``IndexError``, ``KeyError``, ``AttributeError`` or a
bare ``TypeError`` / ``ValueError`` that did not say which argument was wrong. Every
one now raises its module's own ``ValueError`` subclass, naming the argument.
"""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

import briq
from briq.agents.common import LearnerError
from briq.fuzzy.inference import InferenceError
from briq.fuzzy.membership import MembershipError
from briq.fuzzy.rulebase import RuleBaseError
from briq.geometry.angles import AngleError
from briq.geometry.arena import ArenaError
from briq.geometry.camera import CameraError
from briq.geometry.contour import ContourError, heading_from_contour
from briq.geometry.trajectory import TrajectoryError
from briq.rl.qtable import QLearningError
from briq.tasks.ch6 import Ch6Error
from briq.tasks.reaction import ReactionError

NAN, INF = math.nan, math.inf
RB = briq.load_rulebase("reward_ch4")


def rng():
    return np.random.default_rng(0)


class Weird:
    pass


CASES = [
    # the example, verbatim
    (lambda: briq.epsilon_greedy([NAN, 1], 0, rng()), QLearningError, "q_row"),
    (lambda: briq.epsilon_greedy([INF, 1], 0, rng()), QLearningError, "q_row"),
    (lambda: briq.epsilon_greedy("ab", 0, rng()), QLearningError, "q_row"),
    (lambda: briq.epsilon_greedy([0, 1], "x", rng()), QLearningError, "epsilon"),
    (lambda: briq.epsilon_greedy([0, 1], None, rng()), QLearningError, "epsilon"),
    (lambda: briq.epsilon_greedy([0, 1], 0, None), QLearningError, "rng"),
    (lambda: briq.epsilon_greedy([0, 1], 0, 7), QLearningError, "rng"),
    (lambda: briq.epsilon_greedy([0, 1], 0, rng(), [0.5]), QLearningError, "allowed"),
    (lambda: briq.epsilon_greedy([0, 1], 0, rng(), [True]), QLearningError, "allowed"),
    (lambda: briq.epsilon_greedy([0, 1], 0, rng(), 3), QLearningError, "allowed"),
    (lambda: briq.q_update([[0, 0]], 0, 0, 1.0, 0, alpha=0.5, gamma=0.9), QLearningError, "q"),
    (lambda: briq.q_update(None, 0, 0, 1.0, 0, alpha=0.5, gamma=0.9), QLearningError, "q"),
    (
        lambda: briq.q_update(np.zeros((2, 2)), 0, 0, "1", 0, alpha=0.5, gamma=0.9),
        QLearningError,
        "reward",
    ),
    (
        lambda: briq.q_update(np.zeros((2, 2)), 0, 0, NAN, 0, alpha=0.5, gamma=0.9),
        QLearningError,
        "reward",
    ),
    (
        lambda: briq.q_update(np.zeros((2, 2)), True, 0, 1.0, 0, alpha=0.5, gamma=0.9),
        QLearningError,
        "s must",
    ),
    (
        lambda: briq.q_update(np.zeros((2, 2)), 0, 0, 1.0, 0, alpha="a", gamma=0.9),
        QLearningError,
        "alpha",
    ),
    (
        lambda: briq.q_update(np.zeros((2, 2)), 0, 0, 1.0, 0, alpha=0.5, gamma=[1]),
        QLearningError,
        "gamma",
    ),
    (lambda: briq.zero_table(10**20, 2), QLearningError, "n_states"),
    (lambda: briq.zero_table(True, 2), QLearningError, "n_states"),
    # fuzzy: evaluate, explain, membership functions, rule bases
    (lambda: briq.evaluate(None, 1.0, 2.0), InferenceError, "rb must be"),
    (lambda: briq.evaluate([1, 2], 1.0, 2.0), InferenceError, "rb must be"),
    (lambda: briq.evaluate(RB, NAN, 2.0), InferenceError, "input"),
    (lambda: briq.evaluate(RB, "x", 2.0), InferenceError, "input"),
    (lambda: briq.explain("reward_ch4", 1.0, 2.0), InferenceError, "rb must be"),
    (lambda: briq.explain(RB, None, 2.0), InferenceError, "input"),
    (lambda: briq.firing_strengths(Weird(), 1.0), InferenceError, "rb must be"),
    (lambda: briq.compile_rulebase(np.zeros(2)), InferenceError, "rb must be"),
    (lambda: briq.evaluate_points([(0, 0), (1, 1)], "x"), InferenceError, "u must"),
    (lambda: briq.evaluate_points(None, 0.5), InferenceError, "pts must"),
    (lambda: briq.evaluate_points([], 0.5), InferenceError, "pts must"),
    (lambda: briq.triangle("x", 0, 0.5, 1), MembershipError, "input u"),
    (lambda: briq.triangle(NAN, 0, 0.5, 1), MembershipError, "input u"),
    (lambda: briq.triangle(0.5, "0", 0.5, 1), MembershipError, "parameter a"),
    (lambda: briq.trapezoid(0.5, 0, None, 0.8, 1), MembershipError, "parameter b"),
    (lambda: briq.l_shoulder(0.5, 0, 10**400), MembershipError, "parameter b"),
    (lambda: briq.r_shoulder(0.5, True, 1), MembershipError, "parameter a"),
    (lambda: briq.r_shoulder(0.5, 0, INF), MembershipError, "parameter b"),
    (lambda: briq.validate(None), RuleBaseError, "rb must be a RuleBase"),
    (lambda: briq.rulebase_to_dict({}), RuleBaseError, "rb must be a RuleBase"),
    (lambda: briq.to_fcl("reward_ch4"), RuleBaseError, "rb must be a RuleBase"),
    (lambda: briq.to_fll(3), RuleBaseError, "rb must be a RuleBase"),
    (lambda: briq.from_fcl(None), RuleBaseError, "text must be a str"),
    (lambda: briq.from_fll(["FUNCTION_BLOCK"]), RuleBaseError, "text must be a str"),
    (lambda: briq.parse_rulebase_text(b"x", "fcl"), RuleBaseError, "text must be a str"),
    (lambda: briq.parse_rulebase_text("x", None), RuleBaseError, "unknown format"),
    # geometry
    (lambda: briq.wrap_angle("90"), AngleError, "angle_deg"),
    (lambda: briq.wrap_angle(None), AngleError, "angle_deg"),
    (lambda: briq.wrap_angle(True), AngleError, "angle_deg"),
    (lambda: briq.wrap_angle(NAN), AngleError, "angle_deg"),
    (lambda: briq.sector8([1, 2]), AngleError, "angle_deg"),
    (lambda: briq.sector_center_deg(True), AngleError, "sector"),
    (lambda: briq.direction_deg((0, 0), "ab"), AngleError, "to_xy"),
    (lambda: briq.direction_deg(None, (1, 1)), AngleError, "from_xy"),
    (lambda: briq.direction_deg((0, 0), []), AngleError, "to_xy"),
    (lambda: heading_from_contour("points"), ContourError, "points"),
    (lambda: heading_from_contour([[0, 0]] * 3), ContourError, "points"),
    # tasks
    (lambda: briq.simple_reward("1", 2.0), ReactionError, "dd"),
    (lambda: briq.simple_reward(1.0, None), ReactionError, "de"),
    (lambda: briq.simple_reward(1.0, 2.0, [25]), ReactionError, "threshold"),
    (lambda: briq.fuzzy_reward(None, 2.0), ReactionError, "dd"),
    (lambda: briq.fuzzy_reward(1.0, "2"), ReactionError, "de"),
    (lambda: briq.fuzzy_reward(1.0, NAN), ReactionError, "de"),
    (lambda: briq.action_point((0.0, 0.0), True), ReactionError, "action"),
    (lambda: briq.action_point(None, 3), ReactionError, "insect_xy"),
    (lambda: briq.action_point([], 3), ReactionError, "insect_xy"),
    (lambda: briq.action_point((NAN, 0.0), 3), ReactionError, "insect_xy"),
    (lambda: briq.state_index("1", 2), ReactionError, "heading_sector"),
    (lambda: briq.state_index(1, None), ReactionError, "goal_sector"),
    (lambda: briq.state_index(1, True), ReactionError, "goal_sector"),
    # agents
    (lambda: briq.init_team("ch5"), LearnerError, "config must be a TeamConfig"),
    (lambda: briq.init_team(briq.LearnerConfig()), LearnerError, "config must be a TeamConfig"),
    (lambda: briq.init_learner([]), LearnerError, "config must be a LearnerConfig"),
    (lambda: briq.team_config_from_dict({}, None), LearnerError, "base must be a TeamConfig"),
    (lambda: briq.config_from_dict({}, 1.0), LearnerError, "base must be a LearnerConfig"),
    (lambda: briq.team_from_dict({}, None), LearnerError, "config must be a TeamConfig"),
    (lambda: briq.learner_from_dict({}, "x"), LearnerError, "config must be a LearnerConfig"),
    (lambda: briq.measures_of([[["a"]]]), briq.ExpertiseError, "lists[0][0][0]"),
    (lambda: briq.expertise_score(NAN, 0.5, 0.5), briq.ExpertiseError, "avg"),
    (lambda: briq.sharing_weights("x"), briq.ExpertiseError, "scores"),
]


@pytest.mark.parametrize(("call", "error", "names"), CASES)
def test_misuse_raises_briqs_error_naming_the_argument(call, error, names):
    with pytest.raises(error, match=re.escape(names)) as info:
        call()
    assert isinstance(info.value, ValueError | TypeError)
    assert type(info.value) not in (ValueError, TypeError)  # briq's own subclass


def test_the_valid_calls_answer_as_before():
    assert briq.epsilon_greedy([0.0, 1.0], 0.0, rng()) == (1, False)
    assert briq.epsilon_greedy(np.array([2.0, 1.0]), 0.0, rng(), [np.int64(1)]) == (1, False)
    assert briq.wrap_angle(np.float64(-90.0)) == 270.0 and briq.wrap_angle(725) == 5.0
    assert briq.state_index(2, 3) == 10
    assert briq.triangle(0.25, 0, 0.5, 1) == 0.5
    assert briq.action_point(np.array([0.0, 0.0]), 0) == (230.0, 0.0)


# ----------------------------------------------------------------------------- contour scale

BEETLE = np.array(
    [[30, 0], [28, 3], [28, -3], [0, 10], [-15, 8], [-20, 0], [-15, -8], [0, -10]], float
)


@pytest.mark.parametrize("offset", [(0.0, 0.0), (1000.0, 800.0)])
@pytest.mark.parametrize("heading_deg", [0.0, 37.0, 200.0])
@pytest.mark.parametrize("scale", [1e-300, 1e150])
def test_a_scaled_silhouette_gives_the_same_heading(scale, heading_deg, offset):
    c, s = math.cos(math.radians(heading_deg)), math.sin(math.radians(heading_deg))
    points = BEETLE @ np.array([[c, s], [-s, c]]) + offset
    want = heading_from_contour(points)
    assert abs((want - heading_deg + 180.0) % 360.0 - 180.0) < 1e-9
    got = heading_from_contour(points * scale)  # not "degenerate"
    assert abs((got - want + 180.0) % 360.0 - 180.0) < 1e-9


# ----------------------------------------------------------------------------- the checks


def test_the_checks_pass_valid_values_and_name_the_rest():
    from briq.arguments import cell, integer, point, real

    assert real("v", 0.1, ValueError) == 0.1 and real("v", np.float64(2), ValueError) == 2.0
    assert (
        real("v", INF, ValueError, finite=False) == INF
        and integer("n", np.int8(3), ValueError) == 3
    )
    assert point("p", np.array([1, 2.5]), ValueError) == (1.0, 2.5)
    assert cell("c", [np.int64(1), 2], ValueError) == (1, 2)
    for call, message in (
        (
            lambda: point("p", np.array(1.0), ValueError),
            "p must be 2 finite real numbers, got array(1.)",
        ),
        (lambda: cell("c", np.array(1), ValueError), "c must be a pair of integers (ix, iy)"),
        (lambda: cell("c", (1, 2.0), ValueError), "c[1] must be an integer, got 2.0"),
        (lambda: real("v", -INF, ValueError), "v must be finite, got -inf"),
    ):
        with pytest.raises(ValueError, match=re.escape(message)):
            call()


# ----------------------------------------------------------------------------- arena helpers

ARENA = briq.load_arena("maze_ch4")

ARENA_CASES = [
    (lambda: briq.location_cell("1", 2.0, ARENA), 'x must be a real number, got "1"'),
    (lambda: briq.location_cell(1.0, True, ARENA), "y must be a real number, got true"),
    (lambda: briq.location_cell(1.0, None, ARENA), "y must be a real number, got null"),
    (lambda: briq.location_cell(np.zeros((2, 2)), 2.0, ARENA), "x must be a real number"),
    (
        lambda: briq.location_cell(1.0, 2.0, "maze_ch4"),
        'arena must be an Arena, got str "maze_ch4"',
    ),
    (lambda: briq.location_cell(1.0, 2.0, None), "arena must be an Arena, got NoneType null"),
    (lambda: briq.in_goal([1], ARENA), "cell must be a pair of integers (ix, iy), got [1]"),
    (lambda: briq.in_goal((1, 2.5), ARENA), "cell[1] must be an integer, got 2.5"),
    (lambda: briq.in_goal((1, 2), math.nan), "arena must be an Arena, got float nan"),
    (lambda: briq.is_restricted(np.zeros((2, 2)), ARENA), "cell[0] must be an integer"),
    (lambda: briq.is_restricted("ab", ARENA), 'cell must be a pair of integers (ix, iy), got "ab"'),
    (lambda: briq.is_restricted((1, 2), [1, 2]), "arena must be an Arena, got list [1,2]"),
    (lambda: briq.next_area(np.zeros((2, 2)), (1, 2), ARENA), "area must be an integer"),
    (lambda: briq.next_area(True, (1, 2), ARENA), "area must be an integer, got true"),
    (lambda: briq.next_area(1, None, ARENA), "cell must be a pair of integers (ix, iy), got null"),
    (lambda: briq.next_area(1, (1, 2), {}), "arena must be an Arena, got dict {}"),
    (lambda: briq.subgoal("1", ARENA), 'area must be an integer, got "1"'),
    (lambda: briq.subgoal(1, Weird()), "arena must be an Arena, got Weird"),
    (lambda: briq.validate_arena(None), "a must be an Arena, got NoneType null"),
    (lambda: briq.validate_arena("maze_ch4"), 'a must be an Arena, got str "maze_ch4"'),
]


@pytest.mark.parametrize(("call", "message"), ARENA_CASES)
def test_the_arena_helpers_name_the_argument(call, message):
    with pytest.raises(ArenaError, match=re.escape(message)):
        call()


def test_the_arena_helpers_read_numpy_and_list_cells_as_before():
    cell = briq.location_cell(np.float64(2000.0), 300, ARENA)
    assert cell == briq.location_cell(2000.0, 300.0, ARENA) == (21, 2)
    assert briq.in_goal((np.int64(21), np.int64(2)), ARENA) and briq.in_goal([21, 2], ARENA)
    assert not briq.is_restricted(np.array([21, 2]), ARENA)
    assert briq.next_area(np.int64(1), [3, 4], ARENA) == briq.next_area(1, (3, 4), ARENA)
    assert briq.subgoal(np.int64(1), ARENA) == briq.subgoal(1, ARENA)
    assert briq.validate_arena(ARENA) == []


# ----------------------------------------------------------------------------- camera

DIMS = {"r1": 50.0, "l": 30.0, "h1": 200.0}

CAMERA_CASES = [
    (
        lambda: briq.aim(None, (1.0, 2.0), **DIMS),
        "robot_pose must be 3 finite real numbers, got null",
    ),
    (lambda: briq.aim((0.0, 0.0), (1.0, 2.0), **DIMS), "robot_pose must be 3 finite real numbers"),
    (lambda: briq.aim((0.0, "0", 0.0), (1.0, 2.0), **DIMS), "robot_pose[1] must be a finite real"),
    (
        lambda: briq.aim((0.0, 0.0, 0.0), [], **DIMS),
        "insect_xy must be 2 finite real numbers, got []",
    ),
    (lambda: briq.aim((0.0, 0.0, 0.0), (NAN, 2.0), **DIMS), "insect_xy[0] must be finite, got nan"),
    (lambda: briq.aim((0.0, 0.0, 0.0), np.zeros((2, 2)), **DIMS), "insect_xy[0] must be"),
    (lambda: briq.aim((0.0, 0.0, 0.0), (300.0, 2.0), r1="5", l=30.0, h1=200.0), "dimension r1"),
    (lambda: briq.aim((0.0, 0.0, 0.0), (300.0, 2.0), r1=5.0, l=None, h1=200.0), "dimension l"),
    (lambda: briq.aim((0.0, 0.0, 0.0), (300.0, 2.0), r1=5.0, l=30.0, h1=[1]), "dimension h1"),
    (lambda: briq.aim((0.0, 0.0, 0.0), (300.0, 2.0), r1=5.0, l=30.0, h1=10**400), "dimension h1"),
]


@pytest.mark.parametrize(("call", "message"), CAMERA_CASES)
def test_aim_names_the_argument(call, message):
    with pytest.raises(CameraError, match=re.escape(message)):
        call()


# ----------------------------------------------------------------------------- trajectory

LINE = [(0.0, 0.0), (100.0, 0.0)]

TRAJECTORY_CASES = [
    (lambda: briq.nearest_point("ab", LINE), 'point must be 2 finite real numbers, got "ab"'),
    (lambda: briq.nearest_point(None, LINE), "point must be 2 finite real numbers, got null"),
    (lambda: briq.nearest_point((1.0, INF), LINE), "point[1] must be finite, got inf"),
    (
        lambda: briq.nearest_point((0, 0), "ab"),
        'polyline must be at least 2 points of (x, y) numbers, got "ab"',
    ),
    (lambda: briq.nearest_point((0, 0), [(0, 0), (1, Weird())]), "polyline must be"),
    (lambda: briq.trajectory_goal((0, 0), LINE, "5"), 'm must be a real number, got "5"'),
    (lambda: briq.trajectory_goal((0, 0), LINE, NAN), "m must be a number, got nan"),
    (lambda: briq.trajectory_goal((0, 0), LINE, [5.0]), "m must be a real number, got [5.0]"),
    (
        lambda: briq.trajectory_goal(None, LINE, 5.0),
        "insect_xy must be 2 finite real numbers, got null",
    ),
    (lambda: briq.trajectory_goal((True, 0.0), LINE, 5.0), "insect_xy[0] must be a finite real"),
    (lambda: briq.trajectory_goal((0, 0), None, 5.0), "a trajectory must be at least 2 points"),
]


@pytest.mark.parametrize(("call", "message"), TRAJECTORY_CASES)
def test_the_trajectory_functions_name_the_argument(call, message):
    with pytest.raises(TrajectoryError, match=re.escape(message)):
        call()


# ----------------------------------------------------------------------------- reaction

P2 = (5.0, 5.0)

REACTION_CASES = [
    (lambda: briq.action_points(None), "insect_xy must be 2 finite real numbers, got null"),
    (lambda: briq.action_points([]), "insect_xy must be 2 finite real numbers, got []"),
    (lambda: briq.action_points((NAN, 0.0)), "insect_xy[0] must be finite, got nan"),
    (lambda: briq.action_points((0.0, 0.0), True), "n must be an integer, got true"),
    (lambda: briq.action_points((0.0, 0.0), 0), "n must be a positive integer, got 0"),
    (
        lambda: briq.action_points((0.0, 0.0), 8, "230"),
        'standoff_mm must be a real number, got "230"',
    ),
    (
        lambda: briq.distance_changes("x", P2, P2, P2, P2),
        'insect_start must be an (x, y) pair or an array of them, got "x"',
    ),
    (
        lambda: briq.distance_changes(P2, [Weird(), 1], P2, P2, P2),
        "insect_end must be an (x, y) pair",
    ),
    (lambda: briq.distance_changes(P2, P2, None, P2, P2), "goal_start must be an (x, y) pair"),
    (lambda: briq.distance_changes(P2, P2, P2, (1.0, "y"), P2), "goal_end must be an (x, y) pair"),
    (lambda: briq.distance_changes(P2, P2, P2, P2, Weird()), "robot_start must be an (x, y) pair"),
    (lambda: briq.distance_changes(P2, P2, P2, P2, P2, "xy"), "robot_end must be an (x, y) pair"),
    (
        lambda: briq.distance_changes(np.zeros((3, 2)), np.zeros((4, 2)), P2, P2, P2),
        "do not broadcast together: insect_start (3, 2), insect_end (4, 2)",
    ),
]


@pytest.mark.parametrize(("call", "message"), REACTION_CASES)
def test_the_reaction_functions_name_the_argument(call, message):
    with pytest.raises(ReactionError, match=re.escape(message)):
        call()


def test_distance_changes_of_one_insect_and_many_robots():
    dd, de = briq.distance_changes((0.0, 0.0), (1.0, 0.0), (5.0, 0.0), (5.0, 0.0), np.zeros((3, 2)))
    assert dd == 1.0 and np.array_equal(de, [-1.0, -1.0, -1.0])
    assert briq.action_points(np.array([0.0, 0.0]), np.int64(8)) == briq.action_points((0.0, 0.0))


# ----------------------------------------------------------------------------- chapter 6

CH6 = briq.load_ch6_params()

CH6_CASES = [
    (
        lambda: briq.behavior_state("0", 10.0, 30.0, CH6),
        'insect_heading_deg must be a finite real number, got "0"',
    ),
    (
        lambda: briq.behavior_state(NAN, 10.0, 30.0, CH6),
        "insect_heading_deg must be finite, got nan",
    ),
    (
        lambda: briq.behavior_state(0.0, None, 30.0, CH6),
        "goal_dir_deg must be a finite real number, got null",
    ),
    (
        lambda: briq.behavior_state(0.0, 10.0, [30.0], CH6),
        "goal_dist must be a real number, got [30.0]",
    ),
    (lambda: briq.behavior_state(0.0, 10.0, 30.0, {}), "params must be a Ch6Params, got dict {}"),
    (lambda: briq.cell_centre(3, None), "params must be a Ch6Params, got NoneType null"),
    (lambda: briq.cell_centre(True, CH6), "cell must be an integer in [0, 21), got True"),
    (
        lambda: briq.classify_motion((0, 0), (1, 1, 1), CH6),
        "before must be 3 finite real numbers, got [0,0]",
    ),
    (
        lambda: briq.classify_motion(None, (1, 1, 1), CH6),
        "before must be 3 finite real numbers, got null",
    ),
    (lambda: briq.classify_motion((0, 0, 0), (1, INF, 1), CH6), "after[1] must be finite, got inf"),
    (
        lambda: briq.classify_motion((0, 0, 0), "abc", CH6),
        'after must be 3 finite real numbers, got "abc"',
    ),
    (
        lambda: briq.classify_motion((0, 0, 0), (1, 1, 1), "ch6"),
        'params must be a Ch6Params, got str "ch6"',
    ),
    (
        lambda: briq.search_command(1, "0", CH6),
        'start_heading_deg must be a finite real number, got "0"',
    ),
    (lambda: briq.search_command(1, INF, CH6), "start_heading_deg must be finite, got inf"),
    (lambda: briq.search_command(1, 0.0, None), "params must be a Ch6Params, got NoneType null"),
    (
        lambda: briq.action_cell(5, (1.0, 2.0), CH6),
        "insect_pose must be 3 finite real numbers, got 5",
    ),
    (
        lambda: briq.action_cell((0.0, 0.0, NAN), (1.0, 2.0), CH6),
        "insect_pose[2] must be finite, got nan",
    ),
    (
        lambda: briq.action_cell((0.0, 0.0, 0.0), [], CH6),
        "robot_xy must be 2 finite real numbers, got []",
    ),
    (
        lambda: briq.action_cell((0.0, 0.0, 0.0), (100.0, 0.0), 3),
        "params must be a Ch6Params, got int 3",
    ),
]


@pytest.mark.parametrize(("call", "message"), CH6_CASES)
def test_chapter_6s_task_functions_name_the_argument(call, message):
    with pytest.raises(Ch6Error, match=re.escape(message)):
        call()
