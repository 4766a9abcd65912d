"""`briq step --mode ch5 / ch5-noshare` through CliRunner: two robots, the state, the errors."""

import json

from click.testing import CliRunner

from briq.cli.main import cli

START = {"x": 1145.8333333333333, "y": 1406.25, "heading": 180.0}
ROBOTS = [{"id": "a", "x": 1450.0, "y": 1650.0}, {"id": "b", "x": 850.0, "y": 1650.0}]


def obs(t=0.0, robots=None, insect=None):
    return json.dumps(
        {"type": "observation", "t": t, "insect": insect or START, "robots": robots or ROBOTS}
    )


def run(*args, input=""):
    return CliRunner().invoke(cli, ["step", "--seed", "3", *args], input=input,
                              catch_exceptions=False)  # fmt: skip


def test_an_observation_with_one_robot_is_an_error_reply_naming_the_count():
    r = run("--mode", "ch5", input=obs(robots=ROBOTS[:1]) + "\n")
    assert r.exit_code == 65
    reply = json.loads(r.stdout)
    assert reply["error"] == "observation.robots: this mode drives 2 robot(s), got 1"
    assert r.stderr == "briq step: line 1: observation.robots: this mode drives 2 robot(s), got 1\n"


def test_two_robots_with_one_id_are_refused():
    twins = [ROBOTS[0], {**ROBOTS[1], "id": "a"}]
    r = run("--mode", "ch5", input=obs(robots=twins) + "\n")
    assert r.exit_code == 65
    assert json.loads(r.stdout)["error"] == (
        'observation.robots: two robots have the same id in ["a","a"]'
    )


def test_the_state_holds_every_robots_tables_and_resumes(tmp_path):
    state = tmp_path / "team.json"
    lines = [obs(0.0), obs(10.0), json.dumps({"type": "episode_end", "result": "failure"})]
    r = run("--mode", "ch5", "--state", str(state), input="\n".join(lines) + "\n")
    assert r.exit_code == 0, r.stderr
    replies = [json.loads(x) for x in r.stdout.splitlines()]
    assert [len(x.get("actions", [])) for x in replies] == [2, 2, 0]
    assert replies[-1]["sharing"]["robots"] == ["a", "b"] and replies[-1]["sharing"]["shared"]
    saved = json.loads(state.read_text())
    team = saved["learner"]
    assert (saved["mode"], team["schema"], team["robots"], team["episode"]) == (
        "ch5", "briq.team/2", 2, 1,
    )  # fmt: skip
    assert [len(team["q"]), len(team["q"][0]), len(team["q"][0][0]), len(team["q"][0][0][0])] == [
        2, 3, 64, 24,
    ]  # fmt: skip
    again = run("--mode", "ch5", "--state", str(state), input='{"type": "hello"}\n')
    hello = json.loads(again.stdout)
    assert (hello["episodes"], hello["updates"], hello["arena"]["name"]) == (1, 3, "arena_ch5")
    # The other mode's state is refused, the file untouched.
    before = state.read_bytes()
    other = run("--mode", "ch5-noshare", "--state", str(state), input="")
    assert other.exit_code == 2 and "written by mode 'ch5', not 'ch5-noshare'" in other.stderr
    assert state.read_bytes() == before


def test_state_show_summarises_a_team(tmp_path):
    state = tmp_path / "team.json"
    lines = [obs(0.0), obs(10.0), json.dumps({"type": "episode_end", "result": "failure"})]
    assert (
        run("--mode", "ch5-noshare", "--state", str(state), input="\n".join(lines) + "\n").exit_code
        == 0
    )
    r = CliRunner().invoke(cli, ["state", "show", str(state), "--json"], catch_exceptions=False)
    assert r.exit_code == 0, r.stderr
    s = json.loads(r.stdout)
    assert (s["mode"], s["episodes"], s["shared"], len(s["scores"]), len(s["scores"][0])) == (
        "ch5-noshare", 1, False, 2, 3,
    )  # fmt: skip
    assert len(s["best_action"]) == 2 and len(s["best_action"][0]) == 3
    assert s["epsilon"] == 0.3 - 0.02 and s["gamma"] == 0.95 - 0.008 and s["alpha"] == 0.85
    text = CliRunner().invoke(cli, ["state", "show", str(state)], catch_exceptions=False).stdout
    assert " robot 2, field 2 (area 3):" in text and s["fields"] == [1, 2, 3]
    assert "expertise scores at the last episode end (not shared)" in text


def test_a_config_key_of_chapter_4_is_refused_for_a_team(tmp_path):
    cfg = tmp_path / "c.toml"
    cfg.write_text("standoff_mm = 200\n")
    r = run("--mode", "ch5", "--config", str(cfg), input="")
    assert r.exit_code == 2
    assert "unknown config key 'standoff_mm' for a team" in r.stderr
