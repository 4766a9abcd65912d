"""benchmarks/untrained_ends.py (#24): a restricted cell is named by the wall whose band
holds it, worked by hand on the shipped maze; a log's episodes are read with where they
ended and the highest area; end to end on one seed, every episode is counted once."""

import importlib.util
import json
import re
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import pytest

from briq.geometry.arena import load_arena
from briq.geometry.maze import MazeGeometry
from briq.sim.model import SimParams, sim_params_from_dict

SCRIPT = Path(__file__).resolve().parents[2] / "benchmarks" / "untrained_ends.py"
spec = importlib.util.spec_from_file_location("untrained_ends", SCRIPT)
ends = importlib.util.module_from_spec(spec)
spec.loader.exec_module(ends)


def test_a_restricted_cell_is_named_by_its_wall_by_hand():
    g = MazeGeometry()  # wall at y = 851 from x = 1320, block to x = 752 and down to 1050
    assert ends.by_wall((12, 15), g) == "edge"  # centre y 1743.75: 56 mm below the top
    assert ends.by_wall((23, 10), g) == "edge"  # centre x 2154: 46 mm from the right
    assert ends.by_wall((16, 7), g) == "maze wall"  # centre y 843.75: 7 mm below the wall
    assert ends.by_wall((8, 11), g) == "block"  # centre x 779: 27 mm right of the block
    assert ends.by_wall((4, 9), g) == "block"  # centre y 1069: 19 mm under the block


def test_an_episode_counts_where_it_ended():
    arena = load_arena("maze_ch4")
    fail = {"result": "failure", "reason": "restricted"}
    assert ends.where_it_ended(fail, [1512.0, 843.0, 0.0], arena) == "maze wall"  # (16, 7)
    assert ends.where_it_ended(fail, [1730.0, 1370.0, 0.0], arena) == "other"  # not restricted
    assert ends.where_it_ended(fail, None, arena) == "other"  # no observation in the log
    assert (
        ends.where_it_ended({"result": "failure", "reason": "time-out"}, None, arena) == "time-out"
    )
    assert ends.where_it_ended({"result": "success", "reason": "goal"}, None, arena) == "successes"


def test_a_log_is_read_episode_by_episode(tmp_path):
    lines = [
        {"type": "run"},
        {"type": "step", "episode": 0, "insect": [1730.0, 1370.0, 180.0], "reply": {"area": 1}},
        {"type": "step", "episode": 0, "insect": [600.0, 700.0, 90.0], "reply": {"area": 2}},
        {"type": "step", "episode": 0, "insect": [700.0, 1000.0, 90.0], "reply": {"type": "end"}},
        {"type": "episode", "episode": 0, "result": "failure", "reason": "restricted"},
        {"type": "step", "episode": 1, "insect": [1730.0, 1370.0, 180.0], "reply": None},
        {"type": "episode", "episode": 1, "result": "failure", "reason": "time-out"},
        {"type": "episode", "episode": 2, "result": "failure", "reason": "time-out"},
    ]
    log = tmp_path / "log.jsonl"
    log.write_text("".join(json.dumps(x) + "\n" for x in lines))
    got = ends.episode_ends(log)
    assert [(e["episode"], insect[:2], area) for e, insect, area in got[:2]] == [
        (0, [700.0, 1000.0], 2),
        (1, [1730.0, 1370.0], 1),
    ]
    assert (got[2][0]["episode"], got[2][1], got[2][2]) == (2, None, 1)  # none observed


def _table(*extra: str) -> tuple[str, dict[str, list[str]]]:
    out = subprocess.run([sys.executable, str(SCRIPT), "--seeds", "1", *extra],
                         capture_output=True, text=True, timeout=300)  # fmt: skip
    assert out.returncode == 0, out.stderr
    head, _columns, *lines = out.stdout.splitlines()
    rows = {r.split()[0]: r.split()[1:] for r in lines}
    assert set(rows) == {"ch4", "ch4-simple"}
    for cells in rows.values():
        n, success, left, *failures = (int(x) for x in cells[:-1])
        assert n == 8 and success + sum(failures) == n and success <= left <= n
        assert failures[-1] == 0  # "other": every failure ended in a restricted cell or late
        q50 = cells[-1]  # the failures' median length, "-" when every episode succeeded
        assert q50 == "-" if success == n else 1 <= float(q50) <= 300
    return head, rows


def test_one_seed_end_to_end_counts_every_episode_once_in_either_world():
    head, shipped = _table()
    assert head.endswith("at the simulator's defaults (maze_ch4): where they end")
    head, longer = _table("--set", "insect.follow_mean_s=15")
    assert "defaults, insect.follow_mean_s=15 (maze_ch4)" in head
    assert longer != shipped  # the setting reached the simulator


def test_set_values_become_a_sim_config_or_are_refused_by_name():
    assert ends.sim_config([]) == {}
    got = sim_params_from_dict(
        ends.sim_config(["insect.follow_mean_s=15", "robot.react_s=6", "insect.c_half=0.2"])
    )
    want = SimParams()
    want = replace(want, insect=replace(want.insect, follow_mean_s=15.0, c_half=0.2),
                   robot=replace(want.robot, react_s=6.0))  # fmt: skip
    assert got == want  # the defaults with the three values, nothing else
    for bad, says in [
        ("insect.follow_mean_s", "--set must be NAME=V1,V2,..., got 'insect.follow_mean_s'"),
        ("follow_mean_s=15", "one value of a simulator parameter, got 'follow_mean_s=15'"),
        ("insect.c_half=1,2", "one value of a simulator parameter, got 'insect.c_half=1,2'"),
        ("insect.c_half=x", "--set insect.c_half: value 'x' is not a JSON number"),
        ("insect.c_half=nan", "--set insect.c_half: value 'nan' is not a JSON number"),
        ("insect.c_half=inf", "--set insect.c_half: value 'inf' is not a JSON number"),
        ("insect.nope=3", "insect.nope: unknown parameter"),
        ("insect.c_half=-1", "insect.c_half must be a number"),
    ]:
        with pytest.raises(SystemExit, match=re.escape(says)):
            ends.sim_config([bad])
