"""One test per bug the hostile probe and the review of chapter 5 (#13) found."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest
from click.testing import CliRunner

import briq
from briq.cli.main import cli

START = {"x": 1145.8333333333333, "y": 1406.25, "heading": 180.0}
ROBOTS = [{"id": "a", "x": 1450.0, "y": 1650.0}, {"id": "b", "x": 850.0, "y": 1650.0}]


def obs(t, robots=ROBOTS):
    return json.dumps({"type": "observation", "t": t, "insect": START, "robots": robots})


def invoke(args, input=None):
    return CliRunner().invoke(cli, args, input=input)


def test_json_records_into_a_fifo_are_refused_and_the_fifo_stays(tmp_path):
    # --json /dev/full turned the device into a file (atomic replace): refused up front now.
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    r = invoke(["experiment", "ch3", "--seeds", "1", "--episodes", "1", "--jobs", "1",
                "--json", str(fifo)])  # fmt: skip
    assert r.exit_code == 2 and "not a regular file" in r.output
    assert fifo.is_fifo()


def test_a_state_that_is_no_regular_file_is_refused_before_a_lock_is_made(tmp_path):
    fifo = tmp_path / "brain"
    os.mkfifo(fifo)
    r = invoke(["step", "--state", str(fifo)], input="")
    assert r.exit_code == 2 and "is not a regular file" in r.output
    assert fifo.is_fifo() and not (tmp_path / "brain.lock").exists()


def test_experiment_ch3_refuses_two_robots_up_front(tmp_path):
    cfg = tmp_path / "two.toml"
    cfg.write_text("n_robots = 2\n")
    r = invoke(["experiment", "ch3", "--seeds", "1", "--episodes", "1", "--jobs", "1",
                "--sim-config", str(cfg)])  # fmt: skip
    assert r.exit_code == 2
    assert "the controller drives 1 robot(s), the simulator's n_robots is 2" in r.output


def test_briq_sim_refuses_a_robot_count_the_controllers_mode_does_not_drive(tmp_path):
    cfg = tmp_path / "one.toml"
    cfg.write_text("n_robots = 1\n")
    r = subprocess.run(
        [sys.executable, "-m", "briq.cli", "sim", "--episodes", "1", "--sim-config", str(cfg),
         "--", sys.executable, "-m", "briq.cli", "step", "--mode", "ch5"],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert r.returncode == 2, r.stderr
    assert "the controller drives 2 robot(s), the simulator's n_robots is 1" in r.stderr


def test_briq_sim_blames_a_controller_that_answers_one_robot_of_two_with_exit_65(tmp_path):
    ctl = tmp_path / "ctl.py"
    ctl.write_text(
        "import json, subprocess, sys\n"
        "p = subprocess.Popen([sys.executable, '-m', 'briq.cli', 'step', '--mode', 'ch5'],\n"
        "                     stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)\n"
        "for line in sys.stdin:\n"
        "    p.stdin.write(line); p.stdin.flush()\n"
        "    r = json.loads(p.stdout.readline())\n"
        "    if r.get('type') == 'actions': r['actions'] = r['actions'][:1]\n"
        "    print(json.dumps(r), flush=True)\n"
    )
    r = subprocess.run(
        [sys.executable, "-m", "briq.cli", "sim", "--episodes", "1", "--", sys.executable, str(ctl)],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert r.returncode == 65, r.stderr
    assert "has no action for robot epuck2" in r.stderr and "internal error" not in r.stderr


@pytest.mark.parametrize("ids", [["a", "b", "c"], ["a"], ["r1", "r1"], [2**60, 1]])
def test_a_state_whose_robot_ids_the_mode_cannot_take_is_refused_at_start(tmp_path, ids):
    state = tmp_path / "team.json"
    assert (
        invoke(["step", "--mode", "ch5", "--state", str(state)], input=obs(0.0) + "\n").exit_code
        == 0
    )
    saved = json.loads(state.read_text())
    saved["robot_ids"] = ids
    state.write_text(json.dumps(saved))
    before = state.read_bytes()
    r = invoke(["step", "--mode", "ch5", "--state", str(state)], input="")
    assert r.exit_code == 2 and "robot_ids must be null or 2 distinct ids" in r.output
    assert state.read_bytes() == before


def test_robots_in_another_order_are_named_as_such():
    swapped = [{**ROBOTS[1], "id": "b"}, {**ROBOTS[0], "id": "a"}]
    r = invoke(["step", "--mode", "ch5"], input=obs(0.0) + "\n" + obs(9.0, swapped) + "\n")
    last = json.loads(r.stdout.splitlines()[-1])
    assert last["error"] == (
        "observation.robots: the robots must come in the order of the first observation "
        '("a", "b"), got "b", "a"'
    )


@pytest.mark.parametrize("mode", ["ch4", "ch5"])
def test_iterations_are_a_budget_of_actions_in_every_mode(mode):
    """--iterations was refused outside ch6; since #22 every mode's run may end at a
    budget of actions (the last episode ended for the budget)."""
    r = invoke(["run", "--mode", mode, "--iterations", "5", "--seed", "1", "--quiet"])
    assert r.exit_code == 0, r.output
    assert "The number of whole iterations  5 " in r.output


def test_api_misuse_is_a_clear_error_not_a_type_or_index_error():
    task = replace(briq.Ch5Task(), separation_mm="74", distances_mm=[230.0])
    assert task.problems() == [
        "distances_mm must be a tuple of one or more positive numbers, got [230.0]",
        "separation_mm must be >= 0, got '74'",
    ]
    with pytest.raises(briq.LearnerError, match=re.escape("separation_mm must be >= 0")):
        briq.init_team(briq.TeamConfig(task=task))
    a = briq.load_arena("arena_ch5")
    three = briq.Observation(0.0, a.insect_start, (1450.0, 1650.0), others=((850.0, 1650.0, 0.0),))
    with pytest.raises(briq.ObservationError, match=re.escape("robots[1] must be an (x, y) pair")):
        briq.team_step(briq.TeamConfig(), briq.init_team(), three, np.random.default_rng(0))
    two = briq.Observation(0.0, a.insect_start, (1450.0, 1650.0), others=((850.0, 1650.0),))
    team3 = briq.init_team(briq.TeamConfig(n_robots=3))
    with pytest.raises(
        briq.LearnerError, match=re.escape("tables are for 3 robot(s) x 3 field(s)")
    ):
        briq.team_step(briq.TeamConfig(), team3, two, np.random.default_rng(0))
    with pytest.raises(
        briq.LearnerError, match=re.escape("expertise must be a rule base, got NoneType")
    ):
        briq.init_team(briq.TeamConfig(expertise=None))
