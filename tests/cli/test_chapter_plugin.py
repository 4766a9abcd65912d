"""A chapter defined outside briq (tests/plugins/toy_chapter, registered through the
entry-point group ``briq.chapters``) is served by `briq step` (with a state file and its
resume), `briq state show` and `briq sim`, with no line of briq/ or cli/ written for it
(#22). Each command runs as its own process, with the plugin's folder on PYTHONPATH
(where importlib.metadata finds its dist-info, as for an installed package)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

PLUGINS = Path(__file__).resolve().parents[1] / "plugins"


def briq(
    *args: str, input: str = "", extra_path: Path | None = None
) -> subprocess.CompletedProcess[str]:
    paths = [str(extra_path or PLUGINS), os.environ.get("PYTHONPATH", "")]
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(p for p in paths if p)}
    return subprocess.run(
        [sys.executable, "-m", "briq.cli.main", *args],
        input=input, capture_output=True, text=True, timeout=120, env=env,
    )  # fmt: skip


def lines(*objs: dict) -> str:
    return "".join(json.dumps(o) + "\n" for o in objs)


def seen(t: float, lamp: int, **extra) -> dict:
    return {"type": "observation", "t": t, "robots": [{"id": "r"}], "lamp": lamp, **extra}


def test_the_toy_mode_is_served_by_briq_step_with_a_state_that_resumes(tmp_path):
    state = tmp_path / "toy.json"
    first = briq("step", "--mode", "toy", "--seed", "3", "--state", str(state),
                 input=lines({"type": "hello", "id": "h"}, seen(0, 1, id=1), seen(1, 1), seen(2, 0)))  # fmt: skip
    assert first.returncode == 0, first.stderr
    replies = [json.loads(x) for x in first.stdout.splitlines()]
    assert (replies[0]["type"], replies[0]["mode"], replies[0]["seed"], replies[0]["id"]) == (
        "hello", "toy", 3, "h",
    )  # fmt: skip
    assert [r["type"] for r in replies[1:]] == ["actions"] * 3
    assert replies[1]["id"] == 1 and [r["updates"] for r in replies] == [0, 1, 2, 3]
    saved = json.loads(state.read_text())
    assert (saved["schema"], saved["mode"], saved["updates"]) == ("briq.step-state/1", "toy", 3)
    assert saved["learner"]["presses"] == 3 and saved["t"] == 2.0
    # the resumed process goes on from the saved presses and count; its first reply is the
    # fourth press's reward and the episode's end (steps = 4)
    again = briq(
        "step", "--mode", "toy", "--state", str(state), input=lines(seen(3, 1), seen(4, 1))
    )
    assert again.returncode == 0, again.stderr
    more = [json.loads(x) for x in again.stdout.splitlines()]
    assert [(r["type"], r["updates"]) for r in more] == [("actions", 4), ("episode_end", 5)]
    assert more[1]["ended_by"] == "briq" and more[1]["iterations"] == 4
    # the one state-file rule of every mode: another --seed is refused, the file untouched
    before = state.read_bytes()
    refused = briq("step", "--mode", "toy", "--seed", "9", "--state", str(state))
    assert refused.returncode == 2 and "seed: the state has 3, --seed gives 9" in refused.stderr
    assert state.read_bytes() == before
    shown = briq("state", "show", str(state), "--json")
    assert shown.returncode == 0, shown.stderr
    s = json.loads(shown.stdout)
    assert (s["mode"], s["seed"], s["updates"], s["episodes"]) == ("toy", 3, 5, 1)


def test_a_bad_toy_line_is_an_error_reply_that_changes_nothing():
    r = briq("step", "--mode", "toy", "--seed", "1",
             input=lines(seen(5, 1), seen(6, 7), seen(4, 1), seen(7, 0)))  # fmt: skip
    assert r.returncode == 65
    replies = [json.loads(x) for x in r.stdout.splitlines()]
    assert [x["type"] for x in replies] == ["actions", "error", "error", "actions"]
    assert replies[1] == {
        "type": "error",
        "line": 2,
        "error": "observation.lamp: expected 0 or 1, got 7",
        "updates": 1,
    }
    assert "went backwards: 4.0 after 5.0" in replies[2]["error"]
    assert replies[3]["updates"] == 2


def test_briq_sim_plays_the_toy_stage_to_a_toy_controller_over_pipes():
    r = briq("sim", "--episodes", "3", "--", sys.executable, "-m", "briq.cli.main", "step",
             "--mode", "toy", "--seed", "2")  # fmt: skip
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith("briq sim: arena lamp, seed 1, controller ")
    # the toy chapter's own report of what the simulator saw, not Table 4.2's layout
    assert r.stdout.splitlines()[1:] == ["3 episodes, 12 presses"]  # 3 episodes of 4 presses
    refused = briq("sim", "--episodes", "1", "--compare", "ch4", "--", sys.executable, "-m",
                   "briq.cli.main", "step", "--mode", "toy")  # fmt: skip
    assert refused.returncode == 2
    assert (
        "--compare: expected one of none for a controller of mode toy, got 'ch4'" in refused.stderr
    )


def test_briq_run_plays_the_toy_on_its_own_stage_and_learns_the_lamp(tmp_path):
    state = tmp_path / "run.json"
    r = briq("run", "--mode", "toy", "--episodes", "40", "--seed", "1", "--quiet",
             "--state", str(state))  # fmt: skip
    assert r.returncode == 0, r.stderr
    assert r.stdout.splitlines() == [
        "briq run: mode toy, seed 1, 40 episodes, 160 presses",
        "the table presses the matching button for 2 of 2 lamp states",
    ]
    again = briq("run", "--mode", "toy", "--episodes", "2", "--quiet", "--state", str(state))
    assert again.returncode == 0 and json.loads(state.read_text())["learner"]["episode"] == 42


def test_briq_experiment_runs_the_toy_chapters_design(tmp_path):
    out = tmp_path / "toy.jsonl"
    r = briq("experiment", "toy", "--seeds", "3", "--episodes", "30", "--json", str(out))
    assert r.returncode == 0, r.stderr
    head, matched, written = r.stdout.splitlines()
    assert head == "briq experiment toy: 3 seeds x 30 episodes"
    learner, blind = (float(x.split()[-1].rstrip(",")) for x in matched.split(": ")[1].split(", "))
    assert learner > blind + 0.1 and 0.3 < blind < 0.7  # it learns the lamp; random presses do not
    assert written == f"records: {out}" and len(out.read_text().splitlines()) == 3
    refused = briq("experiment", "toy", "--seeds", "1", "--iterations", "5")
    assert (
        refused.returncode == 2
        and "briq experiment toy: --iterations: not an option of toy" in refused.stderr
    )


def test_briq_check_checks_a_toy_controller_with_the_toy_chapters_own_lines():
    r = briq("check", "--task", "toy", "--examples", "60", "--", sys.executable, "-m",
             "briq.cli.main", "step", "--mode", "toy")  # fmt: skip
    assert r.returncode == 0, r.stderr
    assert "kept every promise over 60 lines" in r.stdout


def test_the_thesis_modes_do_not_read_the_plugins():
    """A thesis mode never reads the entry points: a broken plugin cannot stop it."""
    r = briq(
        "step", "--mode", "ch4", input=lines({"type": "hello"}), extra_path=Path("/nonexistent")
    )
    assert r.returncode == 0 and json.loads(r.stdout)["mode"] == "ch4"


def _plugin(tmp_path: Path, entry: str, module: str | None = None) -> Path:
    info = tmp_path / "bad_chapter-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: bad-chapter\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text(f"[briq.chapters]\nbad = {entry}\n")
    if module is not None:
        (tmp_path / "bad_chapter.py").write_text(module)
    return tmp_path


def test_a_plugin_that_cannot_load_is_named_exit_2(tmp_path):
    where = _plugin(tmp_path, "no_such_module:CHAPTER")
    r = briq("step", "--mode", "nope", extra_path=where)
    assert r.returncode == 2
    assert (
        "chapter plugin bad (no_such_module:CHAPTER): cannot be loaded: ModuleNotFoundError"
        in r.stderr
    )


def test_a_plugin_that_is_no_chapter_or_claims_a_thesis_mode_is_refused(tmp_path):
    where = _plugin(tmp_path, "bad_chapter:CHAPTER", "CHAPTER = object()\n")
    r = briq("step", "--mode", "nope", extra_path=where)
    assert (
        r.returncode == 2
        and "chapter plugin bad (bad_chapter:CHAPTER) is no chapter: it has no name" in r.stderr
    )
    (where / "bad_chapter.py").write_text(
        "from briq.chapters import CH4\n"
        "class Clash(type(CH4)):\n    name = 'clash'\nCHAPTER = Clash()\n"
    )
    r = briq("step", "--mode", "nope", extra_path=where)
    assert r.returncode == 2
    assert "mode 'ch4' is claimed by chapter 'ch4' and by chapter 'clash'" in r.stderr


def test_one_broken_plugin_stops_no_thesis_command_and_no_other_plugin(tmp_path):
    """The probe of #22: a broken plugin stopped `briq experiment ch4`, `briq sim` of a
    thesis controller, and every other plugin's mode."""
    where = _plugin(tmp_path, "no_such_module:CHAPTER")
    both = Path(f"{where}{os.pathsep}{PLUGINS}")
    r = briq("experiment", "ch3", "--seeds", "1", "--episodes", "1", "--jobs", "1", extra_path=both)
    assert r.returncode == 0, r.stderr
    r = briq("sim", "--episodes", "1", "--", sys.executable, "-m", "briq.cli.main", "step",
             "--mode", "ch4", extra_path=both)  # fmt: skip
    assert r.returncode == 0, r.stderr
    r = briq("step", "--mode", "toy", input=lines(seen(0, 1)), extra_path=both)
    assert r.returncode == 0 and json.loads(r.stdout)["type"] == "actions"
    r = briq("step", "--mode", "nope", extra_path=both)  # an unknown mode says why, too
    assert (
        r.returncode == 2 and "got 'nope'; chapter plugin bad (no_such_module:CHAPTER)" in r.stderr
    )


def test_briq_sim_refuses_a_controller_of_a_mode_it_cannot_play(tmp_path):
    fake = tmp_path / "ctl.py"
    fake.write_text(
        "import sys, json\n"
        "for line in sys.stdin:\n"
        "    print(json.dumps({'type': 'hello', 'briq': 'x', 'protocol': 1, 'mode': 'nope',\n"
        "                      'episodes': 0, 'arena': {'name': 'maze_ch4'}}), flush=True)\n"
    )
    r = briq(
        "sim", "--episodes", "1", "--", sys.executable, str(fake), extra_path=Path("/nonexistent")
    )
    assert r.returncode == 2
    assert (
        "the controller's hello names a mode briq cannot play: --mode: expected one of" in r.stderr
    )


def test_a_plugins_own_exception_is_named_as_the_plugins_not_briqs(tmp_path):
    """The probe: a plugin's exception read as briq's internal error, the plugin unnamed."""
    where = _plugin(tmp_path, "bad_chapter:CHAPTER",
                    "from toy_chapter import ToyChapter\n"
                    "class Raises(ToyChapter):\n"
                    "    name = 'bad'\n"
                    "    modes = {'bad': 'raises'}\n"
                    "    def observe(self, *args):\n"
                    "        raise RuntimeError('boom')\n"
                    "CHAPTER = Raises()\n")  # fmt: skip
    r = briq(
        "step",
        "--mode",
        "bad",
        input=lines(seen(0, 1)),
        extra_path=Path(f"{where}{os.pathsep}{PLUGINS}"),
    )
    assert r.returncode == 1 and json.loads(r.stdout)["error"] == "internal error: RuntimeError"
    assert (
        f"internal error in {where.resolve() / 'bad_chapter.py'}, line 6 (not briq's code): RuntimeError: boom"
        in r.stderr
    )


def test_briq_sweep_names_a_plugins_experiment_that_has_no_sweep():
    """`briq sweep` reads the registry too: the toy's design is found, and said to have no
    sweep (its world has no simulator parameters to cross), exit 2."""
    r = briq("sweep", "toy", "--set", "alpha=0.5", "--seeds", "1", "--quiet")
    assert r.returncode == 2
    assert "sweep toy: experiment toy has no sweep (these do: ch3, ch4, ch5)" in r.stderr
