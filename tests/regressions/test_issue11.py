"""Issue #11: bad input and faults never crash briq or lose a reply. One test per case.

Each test is named after the issue's case (``test_case1_...`` for "1. Huge numbers",
``test_also_...`` for the "Also:" list); each failed on the main branch it started from.
"""

from __future__ import annotations

import copy
import errno
import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

import briq
from briq.cli import statefile
from briq.cli.main import cli
from briq.fuzzy.rulebase import rulebase_from_dict, rulebase_to_dict

HUGE = "1" + "0" * 400  # a literal no float holds
START = {"x": 1695.8333333333333, "y": 1406.25, "heading": 180.0}


def obs(t: float = 0.0, x: float = START["x"], **extra) -> dict:
    return {
        "type": "observation",
        "t": t,
        "insect": {**START, "x": x},
        "robots": [{"id": "r1", "x": 2000.0, "y": 1600.0}],
        **extra,
    }


def lines(*msgs) -> str:
    return "".join((m if isinstance(m, str) else json.dumps(m)) + "\n" for m in msgs)


def invoke(*args, input=None):
    return CliRunner().invoke(cli, list(args), input=input)


def replies(r) -> list[dict]:
    return [json.loads(x) for x in r.stdout.splitlines()]


def briq_process(*args, **kw):
    out = {"stdout": subprocess.PIPE, "stderr": subprocess.PIPE, **kw}
    return subprocess.run([sys.executable, "-m", "briq.cli", *args], timeout=60, **out)


def no_traceback(r) -> None:
    err = r.stderr if isinstance(r.stderr, str) else r.stderr.decode()
    assert "Traceback" not in err and "internal error" not in err


# ----------------------------------------------------------------------------- 1. huge numbers


def test_case1_huge_number_in_a_step_batch_keeps_state_and_replies_in_step(tmp_path):
    state = tmp_path / "s.json"
    good = invoke("step", "--seed", "1", "--state", str(state), input=lines(obs(0.0)))
    assert good.exit_code == 0
    before = state.read_bytes()
    bad = lines(obs(5.0)).replace('"x": 1695.8333333333333', f'"x": {HUGE}', 1)
    r = invoke("step", "--state", str(state), input=bad + lines(obs(10.0, x=1690.0)))
    assert r.exit_code == 65
    out = replies(r)
    assert out[0]["type"] == "error" and "out of range" in out[0]["error"]
    assert out[0]["updates"] == out[0]["saved_updates"] == 1  # the refused line changed nothing
    assert out[1]["updates"] == out[1]["saved_updates"] == 2  # the next line goes on from there
    assert json.loads(state.read_text())["updates"] == 2
    assert before != state.read_bytes()  # (and a refused line alone leaves it byte-identical:)
    before = state.read_bytes()
    assert invoke("step", "--state", str(state), input=bad).exit_code == 65
    assert state.read_bytes() == before


def test_case1_huge_number_on_briq_fuzzy_stdin_is_an_error_reply():
    # (Already an error reply on the main this issue started from: d78e6b2's codec.)
    r = invoke("fuzzy", "reward_ch4", input=f"[{HUGE}, 0]\n[30, -40]\n")
    assert r.exit_code == 65
    out = replies(r)
    assert out[0]["type"] == "error" and out[0]["line"] == 1 and "out of range" in out[0]["error"]
    assert out[1] == {"output": -0.5878048780487803}


@pytest.mark.parametrize(
    ("option", "name", "content", "message"),
    [
        ("--config", "c.toml", f"alpha = {HUGE}", "alpha"),
        ("--config", "c.json", json.dumps({"gamma": 0.5}), None),
        ("--rulebase", "rb.toml", None, "not valid TOML: 1000000000"),
        ("--arena", "a.toml", None, "not valid TOML: 1000000000"),
    ],
)
def test_case1_huge_numbers_in_option_files_are_usage_errors(
    tmp_path, option, name, content, message
):
    f = tmp_path / name
    if option == "--rulebase":
        rb = rulebase_to_dict(briq.load_rulebase("reward_ch4"))
        rb["default"] = int(HUGE)
        content = _toml(rb)
    elif option == "--arena":
        content = (
            (Path(briq.__file__).parent / "data" / "arenas" / "maze_ch4.toml")
            .read_text()
            .replace("size_mm = [", f"size_mm = [{HUGE}, ", 1)
        )
    f.write_text(content)
    r = invoke("step", option, str(f), input="")
    no_traceback(r)
    if message is None:  # the good file of the table: accepted
        assert r.exit_code == 0
        return
    assert r.exit_code == 2
    assert message in r.stderr


def _toml(rb: dict) -> str:
    """The dict form of a rule base as TOML (enough for these tests)."""

    def val(v):
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, str):
            return json.dumps(v)
        if isinstance(v, list):
            return "[" + ", ".join(val(x) for x in v) + "]"
        if isinstance(v, dict):
            return "{" + ", ".join(f"{k} = {val(x)}" for k, x in v.items()) + "}"
        return repr(v)

    return "\n".join(f"{k} = {val(v)}" for k, v in rb.items() if v is not None) + "\n"


def test_case1_huge_numbers_in_sim_config_and_state_files(tmp_path):
    sc = tmp_path / "s.toml"
    sc.write_text(f"[insect]\ndt_s = {HUGE}\n")
    r = invoke("run", "--episodes", "1", "--quiet", "--sim-config", str(sc))
    assert r.exit_code == 2 and "dt_s" in r.stderr
    no_traceback(r)
    state = tmp_path / "b.json"
    assert invoke("step", "--seed", "1", "--state", str(state), input="").exit_code == 0
    text = state.read_text().replace('"episode":0', f'"episode":{HUGE}', 1)
    state.write_text(text)
    r = invoke("step", "--state", str(state), input="")
    assert r.exit_code == 2 and "corrupt" in r.stderr and state.read_text() == text


def test_case1_huge_numbers_through_the_python_api(tmp_path):
    rb = briq.load_rulebase("reward_ch4")
    with pytest.raises(briq.InferenceError, match="input 'dd' must be finite"):
        briq.evaluate(rb, 10**400, 0)
    d = rulebase_to_dict(rb)
    d["inputs"][0]["universe"] = [-(10**400), 100]
    with pytest.raises(briq.RuleBaseError, match="expected a finite number"):
        rulebase_from_dict(d)
    f = tmp_path / "rb.toml"
    f.write_text(_toml({**rulebase_to_dict(rb), "default": 10**400}))
    with pytest.raises(briq.RuleBaseError, match="not valid TOML"):
        briq.load_rulebase(f)
    a = tmp_path / "a.json"
    arena = json.loads(json.dumps(_arena_dict()))
    arena["subgoals"][0]["x"] = 10**400
    with pytest.raises(briq.ArenaError, match="subgoals"):
        briq.arena_from_dict(arena)
    a.write_text(json.dumps(_arena_dict()).replace("2200.0", HUGE, 1))
    with pytest.raises(briq.ArenaError, match="out of range"):
        briq.load_arena(a)
    cfg = briq.LearnerConfig()
    saved = briq.learner_to_dict(briq.init_learner(cfg), cfg)
    for key, value in (("episode", 10**400), ("q", [[10**400] * 8] * 64)):
        with pytest.raises(briq.LearnerError):
            briq.learner_from_dict({**saved, key: value}, cfg)


def _arena_dict() -> dict:
    import tomllib

    text = (Path(briq.__file__).parent / "data" / "arenas" / "maze_ch4.toml").read_text()
    return tomllib.loads(text)


# ----------------------------------------------------------------------------- 2. failed saves


@pytest.mark.parametrize("fail", ["replace", "fsync"])
@pytest.mark.parametrize("code", [errno.ENOSPC, errno.EACCES])
def test_case2_a_failed_save_is_an_error_reply_and_the_old_state_stays(
    tmp_path, monkeypatch, fail, code
):
    state = tmp_path / "s.json"
    assert (
        invoke("step", "--seed", "1", "--state", str(state), input=lines(obs(0.0))).exit_code == 0
    )
    before = state.read_bytes()
    real = getattr(os, fail)

    def refuse(*a, **k):
        raise OSError(code, os.strerror(code))

    monkeypatch.setattr(os, fail, refuse)
    r = invoke("step", "--state", str(state), input=lines(obs(5.0), obs(10.0)))
    monkeypatch.setattr(os, fail, real)
    assert r.exit_code == 74
    no_traceback(r)
    out = replies(r)
    assert len(out) == 2  # no reply lost
    for reply in out:
        assert reply["type"] == "error"
        assert reply["error"].startswith(f"state not saved: {state}: {os.strerror(code)}")
        assert reply["updates"] == reply["saved_updates"] == 1  # back at the saved state
    assert state.read_bytes() == before
    assert not list(tmp_path.glob(".s.json.*.tmp"))
    # --on-error stop stops at the first failed save.
    monkeypatch.setattr(os, fail, refuse)
    r = invoke("step", "--state", str(state), "--on-error", "stop", input=lines(obs(5.0), obs(6.0)))
    monkeypatch.setattr(os, fail, real)
    assert r.exit_code == 74 and len(replies(r)) == 1
    # The same lines, once the disk is back, are taken as if the failures never were.
    r = invoke("step", "--state", str(state), input=lines(obs(5.0)))
    assert r.exit_code == 0 and replies(r)[0]["updates"] == 2


def test_case2_a_read_only_file_system_as_root_sees_it(tmp_path, monkeypatch):
    # Root writes into a read-only folder; a read-only file system refuses even root:
    # the temporary file cannot be created (EROFS).
    state = tmp_path / "s.json"
    assert invoke("step", "--seed", "1", "--state", str(state), input="").exit_code == 0
    before = state.read_bytes()

    def refuse(*a, **k):
        raise OSError(errno.EROFS, os.strerror(errno.EROFS))

    monkeypatch.setattr(statefile.tempfile, "mkstemp", refuse)
    r = invoke("step", "--state", str(state), input=lines(obs(0.0)))
    assert r.exit_code == 74
    assert replies(r)[0]["error"].startswith(f"state not saved: {state}: Read-only file system")
    assert state.read_bytes() == before


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into a read-only folder")
def test_case2_read_only_folder(tmp_path):
    folder = tmp_path / "ro"
    folder.mkdir()
    state = folder / "s.json"
    assert invoke("step", "--seed", "1", "--state", str(state), input="").exit_code == 0
    before = state.read_bytes()
    (folder / "s.json.lock").chmod(0o666)
    folder.chmod(0o555)
    try:
        r = invoke("step", "--state", str(state), input=lines(obs(0.0)))
    finally:
        folder.chmod(0o755)
    assert r.exit_code == 74 and replies(r)[0]["error"].startswith("state not saved")
    assert state.read_bytes() == before


def test_case2_unusable_state_path_and_lock_are_usage_errors(tmp_path):
    r = invoke("step", "--state", str(tmp_path / "nodir" / "x" / "brain.json"), input="")
    assert r.exit_code == 2 and "cannot open its lock" in r.stderr
    (tmp_path / "b.json.lock").mkdir()  # a lock that cannot be opened
    r = invoke("step", "--state", str(tmp_path / "b.json"), input="")
    assert r.exit_code == 2 and "b.json.lock" in r.stderr
    no_traceback(r)


def test_case2_log_on_a_full_device_loses_no_reply():
    r = invoke("step", "--seed", "1", "--log", "/dev/full", "--append", input=lines(obs(0.0)))
    assert r.exit_code == 74
    assert replies(r)[0]["type"] == "actions"
    assert "log /dev/full: cannot write" in r.stderr


def test_case2_stdout_on_a_full_device_saves_and_says_so(tmp_path):
    state = tmp_path / "s.json"
    with open("/dev/full", "wb") as full:
        r = briq_process(
            "step", "--seed", "1", "--state", str(state), input=lines(obs(0.0)).encode(),
            stdout=full,
        )  # fmt: skip
    assert r.returncode == 74, r.stderr
    assert b"stdout: cannot write" in r.stderr and b"Traceback" not in r.stderr
    assert json.loads(state.read_text())["updates"] == 1


# ----------------------------------------------------------------------------- 3. the lock


def test_case3_the_lock_holds_through_a_symlink_and_a_hard_link(tmp_path):
    real = tmp_path / "real" / "b.json"
    real.parent.mkdir()
    assert invoke("step", "--seed", "1", "--state", str(real), input="").exit_code == 0
    link = tmp_path / "link.json"
    link.symlink_to(real)
    holder = statefile.StateLock(real)
    holder.acquire()
    try:
        r = invoke("step", "--state", str(link), input="")
        assert r.exit_code == 75 and "in use" in r.stderr
    finally:
        holder.release()
    hard = tmp_path / "hard.json"
    os.link(real, hard)
    r = invoke("step", "--state", str(hard), input="")
    assert r.exit_code == 2 and "2 hard links" in r.stderr
    hard.unlink()


def test_case3_saving_through_a_symlink_keeps_the_link_and_the_mode(tmp_path):
    real = tmp_path / "real" / "b.json"
    real.parent.mkdir()
    assert invoke("step", "--seed", "1", "--state", str(real), input="").exit_code == 0
    real.chmod(0o640)
    link = tmp_path / "link.json"
    link.symlink_to(real)
    r = invoke("step", "--state", str(link), input=lines(obs(0.0)))
    assert r.exit_code == 0
    assert link.is_symlink() and link.resolve() == real.resolve()
    assert json.loads(real.read_text())["updates"] == 1
    assert (real.stat().st_mode & 0o777) == 0o640


# ----------------------------------------------------------------------------- 4. briq sim

LIAR = textwrap.dedent(
    """
    import json, sys
    how = sys.argv[1]
    for line in sys.stdin:
        m = json.loads(line)
        if m["type"] == "hello":
            out = {"type": "hello", "briq": "x", "protocol": 1, "mode": "ch4", "episodes": 0,
                   "arena": {"name": "maze_ch4"}}
        elif m["type"] == "episode_end":
            out = {"type": "episode_end", "result": m["result"], "reason": m["reason"],
                   "episode": 0, "iterations": 1, "ended_by": "shim"}
        else:
            target = {"x": 1000.0, "y": 1000.0}
            if how == "nan":
                target["x"] = float("nan")
            if how == "huge":
                target["x"] = 1e308
            if how == "string":
                target["x"] = "a"
            out = {"type": "actions", "episode": 0, "iteration": 1, "area": 1, "actions": [
                {"robot": "epuck1", "action": 99 if how == "action" else 3, "target": target,
                 "spray": True, "state": 0, "explored": False, "reward": None, "dd": None,
                 "de": None}]}
        print(json.dumps(out), flush=True)
    """
)


@pytest.mark.parametrize(
    ("how", "field"),
    [
        ("action", "actions[0].action: expected an integer in [0, 7], got 99"),
        ("nan", "is not JSON (NaN is not allowed"),
        ("huge", "actions[0].target.x: expected a finite number within ±1e+300, got 1e+308"),
        ("string", 'actions[0].target.x: expected a finite number within ±1e+300, got "a"'),
    ],
)
def test_case4_briq_sim_refuses_a_lying_controller(tmp_path, how, field):
    liar = tmp_path / "liar.py"
    liar.write_text(LIAR)
    log = tmp_path / "l.jsonl"
    r = briq_process(
        "sim", "--episodes", "1", "--log", str(log), "--", sys.executable, str(liar), how
    )
    assert r.returncode == 65, r.stderr
    assert field in r.stderr.decode() and b"Traceback" not in r.stderr


def test_case4_briq_sim_ends_a_silent_controller():
    r = briq_process("sim", "--episodes", "1", "--reply-timeout", "1", "--", "sleep", "1000")
    assert r.returncode == 65
    assert b"sent no reply within 1 s (--reply-timeout)" in r.stderr


# ----------------------------------------------------------------------------- 5. rule-base arithmetic


def _scaled(k: float) -> dict:
    d = rulebase_to_dict(briq.load_rulebase("reward_ch4"))
    for v in [*d["inputs"], d["output"]]:
        v["universe"] = [x * k for x in v["universe"]]
        for t in v["terms"]:
            t["params"] = [x * k for x in t["params"]]
    return d


def test_case5_universes_that_would_overflow_are_refused_and_others_never_give_nan():
    with pytest.raises(briq.RuleBaseError, match=r"universe must lie within ±1e\+100"):
        rulebase_from_dict(_scaled(1e155))
    rb = rulebase_from_dict(_scaled(1e97))  # the largest scale allowed: finite all through
    xs = np.linspace(-1e99, 1e99, 41)
    out = briq.evaluate(rb, xs[:, None], xs[None, :])
    assert np.isfinite(out).all()
    assert briq.evaluate(rb, 30e97, -40e97) / 1e97 == pytest.approx(-0.5878048780487803)


def test_case5_denormal_term_width_is_refused_at_load():
    d = rulebase_to_dict(briq.load_rulebase("reward_ch4"))
    d["output"]["terms"][0]["params"] = [0.0, 5e-324, 1e-323]
    with pytest.raises(briq.RuleBaseError, match="closer than 1e-09 of the universe's width"):
        rulebase_from_dict(d)


# ----------------------------------------------------------------------------- 6. plot and runs


def test_case6_two_runs_in_one_log_are_two_runs(tmp_path):
    pytest.importorskip("matplotlib")
    log = tmp_path / "r.jsonl"
    args = ["run", "--episodes", "2", "--quiet", "--log", str(log)]
    assert invoke(*args, "--seed", "1").exit_code == 0
    r = invoke(*args, "--seed", "2")
    assert r.exit_code == 2 and "give --append" in r.stderr  # (--log refuses an existing file)
    assert invoke(*args, "--seed", "2", "--append").exit_code == 0
    from briq.cli.plot import read_log

    runs = read_log(str(log))
    assert [r.label for r in runs] == ["run 1 (seed 1)", "run 2 (seed 2)"]
    assert [[e["episode"] for e in r.episodes] for r in runs] == [[0, 1], [0, 1]]
    r = invoke("plot", str(log), "-o", str(tmp_path / "p"))
    assert r.exit_code == 0 and (tmp_path / "p-curves.png").exists()


def test_case6_plot_draws_a_briq_step_log(tmp_path):
    pytest.importorskip("matplotlib")
    log = tmp_path / "s.jsonl"
    step = [sys.executable, "-m", "briq.cli", "step", "--seed", "1", "--log", str(log)]
    r = briq_process("sim", "--episodes", "2", "--", *step)
    assert r.returncode == 0, r.stderr
    from briq.cli.plot import read_log

    (run,) = read_log(str(log))
    assert [e["episode"] for e in run.episodes] == [0, 1]
    assert all(len(run.paths[e]) >= 1 for e in (0, 1))
    assert invoke("plot", str(log), "-o", str(tmp_path / "p")).exit_code == 0


# ----------------------------------------------------------------------------- 7. resume conflicts


def test_case7_resume_conflicts_are_refused_with_both_values(tmp_path):
    state = tmp_path / "s.json"
    assert invoke("step", "--seed", "1", "--state", str(state), input=lines(obs())).exit_code == 0
    before = state.read_bytes()
    r = invoke("step", "--state", str(state), "--rulebase", "reward_ch5", input="")
    assert r.exit_code == 2
    assert "rule base: the state learned with 'reward_ch4', the option gives 'reward_ch5'" in (
        r.stderr
    )
    r = invoke("step", "--state", str(state), "--seed", "9", input="")
    assert r.exit_code == 2 and "seed: the state has 1, --seed gives 9" in r.stderr
    assert state.read_bytes() == before
    r = invoke("step", "--state", str(state), "--seed", "9", "--force-config", input="")
    assert r.exit_code == 0 and json.loads(state.read_text())["seed"] == 9
    r = invoke("step", "--state", "", input="")
    assert r.exit_code == 2 and "--state: expected a file name" in r.stderr


# ----------------------------------------------------------------------------- 8. other internal errors


@pytest.mark.parametrize("kind", ["non-utf8", "deep"])
def test_case8_unreadable_files_are_usage_errors(tmp_path, kind):
    body = b"\xff\xfe x = 1\n" if kind == "non-utf8" else b"a = " + b"[" * 5000 + b"\n"
    for option, name in (("--arena", "a.toml"), ("--config", "c.toml"), ("--state", "s.json")):
        f = tmp_path / name
        f.write_bytes(body if name.endswith("toml") else body.replace(b"a = ", b""))
        r = invoke("step", option, str(f), input="")
        assert r.exit_code == 2, (option, r.stderr)
        no_traceback(r)
    f = tmp_path / "p.jsonl"
    f.write_bytes(body.replace(b"a = ", b""))
    r = invoke("plot", str(f))
    assert r.exit_code == 2 and "line 1" in r.output


def test_case8_absurd_options_and_parameters_are_usage_errors(tmp_path):
    r = invoke("fuzzy", "reward_ch4", "1", "2", "--resolution", "1000000000000")
    assert r.exit_code == 2 and "--resolution" in r.output
    a = _arena_dict()
    a["grid"] = [10**9, 10**9]
    f = tmp_path / "a.json"
    f.write_text(json.dumps(a))
    r = invoke("step", "--arena", str(f), input="")
    assert r.exit_code == 2 and "grid must be two integers in [1, 1000]" in r.stderr
    a = _arena_dict()
    a["goal"] = [{"x": [19, 22], "y": [1, 2**63]}]  # a cell range of 2^63 rows
    f.write_text(json.dumps(a))
    r = invoke("step", "--arena", str(f), input="")
    assert r.exit_code == 2 and "goal[0]: a range wider than the largest grid (1000)" in r.stderr
    sc = tmp_path / "s.toml"
    sc.write_text("[odor]\nsigma0_mm = 5e-324\n")
    r = invoke("run", "--episodes", "1", "--quiet", "--sim-config", str(sc))
    assert r.exit_code == 2 and "odor.sigma0_mm must be a number in [1e-06, 1e+09]" in r.stderr
    r = invoke("experiment", "ch4", "--seeds", "1", "--episodes", "1", "--jobs", "1",
               "--sim-config", str(sc))  # fmt: skip
    assert r.exit_code == 2


def test_case8_plot_into_no_folder_is_a_usage_error(tmp_path):
    log = tmp_path / "r.jsonl"
    assert invoke("run", "--episodes", "1", "--quiet", "--log", str(log)).exit_code == 0
    r = invoke("plot", str(log), "-o", str(tmp_path / "nodir" / "x"))
    assert r.exit_code == 2 and "no folder" in r.stderr


# ----------------------------------------------------------------------------- 9. hangs


def test_case9_parameters_that_would_hang_are_refused_at_once(tmp_path):
    for content, message in (
        ("[insect]\ndt_s = 1e-9\n", "insect.dt_s must be in [0.001, 10] s"),
        ("n_insects = 100000000000\n", "n_insects must be an integer in [1, 1000]"),
    ):
        sc = tmp_path / "s.toml"
        sc.write_text(content)
        r = briq_process("run", "--episodes", "1", "--quiet", "--sim-config", str(sc))  # timeout
        assert r.returncode == 2 and message in r.stderr.decode()
    d = rulebase_to_dict(briq.load_rulebase("reward_ch4"))
    xs = np.linspace(-100, 100, 200_000)
    d["inputs"][0]["terms"][0] = {
        "name": "VB", "shape": "points",
        "params": [float(v) for x in xs for v in (x, 1.0 if x < -25 else 0.0)],
    }  # fmt: skip
    with pytest.raises(briq.RuleBaseError, match="at most 1000 points, got 200000"):
        rulebase_from_dict(d)


# ----------------------------------------------------------------------------- 10. blank lines


def test_case10_briq_fuzzy_answers_a_blank_line():
    r = invoke("fuzzy", "reward_ch4", input="\n[30, -40]\n")
    out = replies(r)
    assert out[0]["type"] == "error" and out[0]["line"] == 1 and "empty line" in out[0]["error"]
    assert out[1] == {"output": -0.5878048780487803}
    assert r.exit_code == 65


# ----------------------------------------------------------------------------- Also:


def test_also_end_episode_with_no_episode_running_is_refused():
    cfg = briq.LearnerConfig()
    with pytest.raises(briq.LearnerError, match="no episode in progress"):
        briq.end_episode(cfg, briq.init_learner(cfg), "success")


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda d: d.update(area=True), "area must be one of"),
        (lambda d: d["pending"].update(state=5.9), "pending must be null or"),
        (lambda d: d["pending"]["at"].update(t="5"), "pending must be null or"),
        (lambda d: d["q"][0].__setitem__(0, "1.5"), "q[0][0] must be finite"),
        (lambda d: d["q"][0].__setitem__(0, True), "q[0][0] must be finite"),
    ],
)
def test_also_learner_from_dict_takes_no_strings_truncations_or_bools(change, message):
    cfg = briq.LearnerConfig()
    learner, _ = briq.step(
        cfg, briq.init_learner(cfg),
        briq.Observation(0.0, (START["x"], START["y"], 180.0), (2000.0, 1600.0)),
        np.random.default_rng(1),
    )  # fmt: skip
    d = copy.deepcopy(briq.learner_to_dict(learner, cfg))
    change(d)
    with pytest.raises(briq.LearnerError, match=message.replace("[", r"\[")):
        briq.learner_from_dict(d, cfg)


def test_also_a_save_keeps_the_mode_and_a_stale_temporary_goes(tmp_path):
    state = tmp_path / "s.json"
    assert invoke("step", "--seed", "1", "--state", str(state), input="").exit_code == 0
    state.chmod(0o644)
    stale = tmp_path / ".s.json.abc123.tmp"  # what a kill -9 during a save leaves
    stale.write_text("{")
    assert invoke("step", "--state", str(state), input=lines(obs())).exit_code == 0
    assert (state.stat().st_mode & 0o777) == 0o644
    assert not stale.exists()


def test_also_briq_fuzzy_into_head_ends_quietly():
    script = (
        f"yes '[1, 2]' | head -100000 | {sys.executable} -m briq.cli fuzzy reward_ch4 | head -1; "
        "exit ${PIPESTATUS[2]}"
    )
    p = subprocess.run(["/bin/bash", "-c", script], capture_output=True, timeout=120)
    assert p.stdout.startswith(b'{"output":') and p.stdout.count(b"\n") == 1
    assert p.returncode == 0 and p.stderr == b""


def test_also_a_fresh_seed_is_exact_in_any_json_parser():
    r = invoke("step", input=lines({"type": "hello"}))
    seed = replies(r)[0]["seed"]
    assert isinstance(seed, int) and 0 <= seed < 2**53
    r = invoke("step", "--seed", str(2**64), input="")
    assert r.exit_code == 2  # --seed is kept below 2^53 too


@pytest.mark.parametrize(
    "bad", ["1", True, 1 + 2j, np.array(["1"]), np.array([True]), [10**400], np.array([1j])]
)
def test_also_evaluate_takes_real_numbers_only(bad):
    with pytest.raises(briq.InferenceError, match="input 'dd' must be"):
        briq.evaluate(briq.load_rulebase("reward_ch4"), bad, 0.0)


def test_also_ids_beyond_2_53_are_refused_so_every_reply_number_is_exact():
    big = 2**60
    r = invoke("step", "--seed", "1", input=lines({"type": "hello", "id": big}, obs(id=2**53)))
    first, second = replies(r)
    assert first["type"] == "error" and "beyond ±2^53" in first["error"]
    assert second["id"] == 2**53  # the edge is echoed


def test_a_state_trained_by_briq_run_works_with_briq_step_and_back(tmp_path):
    state = tmp_path / "brain.json"
    r = invoke("run", "--episodes", "2", "--seed", "1", "--quiet", "--state", str(state))
    assert r.exit_code == 0
    assert json.loads(state.read_text())["robot_ids"] is None  # the simulator's id is kept out
    r = invoke("step", "--state", str(state), input=lines(obs(50.0)))  # hardware id "r1"
    assert r.exit_code == 0 and replies(r)[0]["type"] == "actions"
    assert replies(r)[0]["episode"] == 2
    # Back on the simulator with hardware's episode in progress: it is ended as aborted.
    r = invoke("run", "--episodes", "1", "--quiet", "--state", str(state))
    assert r.exit_code == 0, r.stderr
    assert "episodes 4-4" in r.stdout
    summary = json.loads(invoke("state", "show", str(state), "--json").stdout)
    assert summary["episodes"] == 4 and summary["aborted"] == 1
