"""One task interface (#22): chapters 4 and 5's tasks are :class:`briq.tasks.task.Task`
with one set of signatures, so the learner, the team and the envs call them alike."""

from __future__ import annotations

import math

import pytest

from briq.fuzzy import evaluate
from briq.tasks import Ch4Task, Ch5Task, ReactionError, Snapshot
from briq.tasks.task import Task

START = (1100.0, 900.0, 90.0)


@pytest.mark.parametrize("task", [Ch4Task(), Ch5Task()])
def test_both_tasks_are_the_one_interface(task):
    assert isinstance(task, Task)
    percept = task.perceive(task.arena.start_area, START)
    assert list(task.allowed_actions(percept)) == list(range(task.n_actions))
    assert 0 <= percept.state < task.n_states


def test_chapter_4s_reward_is_robot_0s_and_its_mask_keeps_out_what_is_taken():
    task = Ch4Task()
    start = Snapshot(0.0, START, (1000.0, 900.0))
    end = Snapshot(10.0, (1100.0, 950.0, 90.0), (1000.0, 900.0))
    goal = (1100.0, 1500.0)
    assert task.reward(start, end, goal) == task.reward(start, end, goal, 0)
    tau, dd, de = task.reward(start, end, goal)
    assert dd == pytest.approx(50.0)  # eq. 4.1: 600 mm to the sub-goal, then 550
    assert de == pytest.approx(100.0 - math.hypot(100.0, 50.0))  # eq. 4.2, robot 0 at t_s
    assert tau == evaluate(task.rulebase, dd, de)  # Table 4.1
    with pytest.raises(ReactionError, match=r"robot 1: the snapshot has 1 robot\(s\)"):
        task.reward(start, end, goal, 1)
    percept = task.perceive(1, START)
    assert task.allowed_actions(percept, (3,)) == [0, 1, 2, 4, 5, 6, 7]


def test_chapter_5s_mask_is_the_same_at_every_percept():
    """§5.3: the points move with the insect, so the mask depends only on what is taken."""
    task = Ch5Task()
    here, there = task.perceive(1, START), task.perceive(1, (500.0, 400.0, 270.0))
    assert task.allowed_actions(here, (8,)) == task.allowed_actions(there, (8,))
    assert 8 not in task.allowed_actions(here, (8,))
