"""#25 items 3 and 8: `briq sim` keeps the score, and every chapter refuses an action for
a robot the simulator does not have.

On 7d38153 a controller answering every observation with a successful `episode_end`
scored "goal 5", 100 % success, in 0 iterations, exit 0; and in ch4 an action for robot
"zz" was carried out (ch5 refused it).
"""

from __future__ import annotations

import subprocess
import sys
import textwrap

import pytest

FAKE = textwrap.dedent(
    """
    import json, sys
    mode, arena, claim, robots = sys.argv[1], sys.argv[2], sys.argv[3], sys.argv[4:]
    for line in sys.stdin:
        m = json.loads(line)
        if m["type"] == "hello":
            reply = {"type": "hello", "briq": "fake", "protocol": 1, "mode": mode,
                     "episodes": 0, "arena": {"name": arena}}
        elif m["type"] == "observation" and claim != "act":
            result, reason = claim.split("/")
            reply = {"type": "episode_end", "result": result, "reason": reason,
                     "episode": 0, "iterations": 0, "ended_by": "briq"}
        elif m["type"] == "observation":
            reply = {"type": "actions", "episode": 0, "iteration": 1, "area": 1, "actions": [
                {"robot": r, "action": 0, "target": {"x": 1000.0, "y": 900.0}, "spray": True,
                 "state": 0, "explored": False, "reward": None, "dd": None, "de": None}
                for r in robots]}
            if len(robots) > 1:
                reply.update(field=0, order=robots)
        else:
            reply = {"type": "episode_end", "result": m["result"], "reason": m["reason"],
                     "episode": 0, "iterations": 0, "ended_by": "shim"}
        print(json.dumps(reply), flush=True)
    """
)


def sim(tmp_path, *fake_args: str) -> subprocess.CompletedProcess[str]:
    script = tmp_path / "fake.py"
    script.write_text(FAKE)
    return subprocess.run(
        [sys.executable, "-m", "briq.cli", "sim", "--episodes", "5", "--",
         sys.executable, str(script), *fake_args],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip


@pytest.mark.parametrize(
    ("claim", "why"),
    [
        ("success/goal", "is not in the goal"),
        ("failure/restricted", "is not in a restricted cell"),
        ("failure/collision", "a collision is the simulator's to see, and it saw none"),
        ("success/max_seconds", "is not in the goal"),
    ],
)
def test_a_controllers_end_the_simulator_does_not_see_is_its_error(tmp_path, claim, why):
    r = sim(tmp_path, "ch4", "maze_ch4", claim, "epuck1")
    assert r.returncode == 65, r.stdout + r.stderr
    result, reason = claim.split("/")
    assert (f"the controller's reply to line 2: the agent ended episode 1 as {result} "
            f"({reason}) after 0 iteration(s), but ") in r.stderr and why in r.stderr  # fmt: skip
    assert "Episode ends" not in r.stdout  # no table of a score it did not keep


def test_a_controllers_own_end_is_taken_and_scored_by_the_simulator(tmp_path):
    """Its own budget (or its operator's abort) the controller may end an episode for:
    the simulator records it, never as a success, with its own iterations and times."""
    r = sim(tmp_path, "ch4", "maze_ch4", "failure/max_iterations", "epuck1")
    assert r.returncode == 0, r.stderr
    assert "max_iterations 5" in r.stdout
    assert "Success episodes (Rate)         0 (0%)" in r.stdout
    # without --compare no thesis column is printed, not a column of bare "-" (#27)
    rows = {line[:30].strip(): line[30:].split() for line in r.stdout.splitlines()[2:-1]}
    assert rows["The number of episodes"] == ["5"]  # briq's value alone, no "-" beside it
    assert rows["Success episodes (Rate)"] == ["0", "(0%)"]


@pytest.mark.parametrize(("mode", "arena", "robots"),
                         [("ch4", "maze_ch4", ["zz"]), ("ch5", "arena_ch5", ["zz", "epuck2"])])  # fmt: skip
def test_an_action_for_a_robot_the_simulator_has_not_is_refused(tmp_path, mode, arena, robots):
    r = sim(tmp_path, mode, arena, "act", *robots)
    assert r.returncode == 65, r.stdout + r.stderr
    assert 'controller\'s actions[0] is for robot "zz", not one of epuck1' in r.stderr
