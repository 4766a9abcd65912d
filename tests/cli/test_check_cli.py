"""briq.testing's checkers over real pipes, and `briq check`: briq's own processes pass,
and each deliberately broken controller or shim fails with the promise it broke."""

import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

import briq
from briq import protocol
from briq.chapters import controller_params
from briq.cli.main import cli
from briq.testing import CheckError, check_controller, check_shim
from briq.testing import controller as promises
from briq.testing import shim as shim_promises

ROOT = Path(__file__).resolve().parents[2]
STEP = [sys.executable, "-m", "briq.cli", "step"]
FAKE_CONTROLLER = [sys.executable, str(ROOT / "tests" / "fakes" / "controller.py")]
FAKE_SHIM = [sys.executable, str(ROOT / "tests" / "fakes" / "shim.py")]
EXAMPLE_SHIM = [sys.executable, str(ROOT / "examples" / "shim.py")]


def refused_by_briq(raw):
    """Whether briq's own controller gives this line an error reply in a fresh session."""
    params = controller_params("ch4")
    cfg = params.config
    try:
        msg = protocol.parse_message(protocol.decode_line(raw))
        protocol.handle(
            params, protocol.ControllerState(briq.init_learner(cfg)), msg, np.random.default_rng(0)
        )
    except protocol.BAD_MESSAGE:
        return True
    return False


# ----------------------------------------------------------------------------- check_controller


@pytest.mark.parametrize("mode", ["ch4", "ch4-simple"])
def test_briq_step_keeps_every_promise(mode):
    report = check_controller([*STEP, "--mode", mode], examples=200 if mode == "ch4" else 60)
    assert report.lines == (200 if mode == "ch4" else 60)
    assert 0 < report.bad_lines < report.lines
    assert report.exit_code == 65


@pytest.mark.parametrize("mode", ["ch5", "ch5-noshare"])
def test_briq_step_keeps_every_promise_with_two_robots(mode):
    report = check_controller([*STEP, "--mode", mode], task="ch5", examples=80)
    assert report.lines == 80 and 0 < report.bad_lines < report.lines
    assert report.exit_code == 65


def test_a_one_robot_controller_fails_the_two_robot_check():
    with pytest.raises(CheckError, match=re.escape("this mode drives 1 robot(s), got 2")):
        check_controller([*STEP, "--mode", "ch4"], task="ch5", examples=40, arena="maze_ch4")


def test_a_small_controller_of_ones_own_keeps_every_promise():
    report = check_controller([*FAKE_CONTROLLER, "good"], examples=120)
    assert (report.lines, report.exit_code) == (120, 65)


BROKEN = [
    ("silent", promises.ONE_REPLY, "got no reply within 3.0 s, nor when stdin was closed", True),
    (
        "two-replies",
        promises.ONE_REPLY,
        'got a second reply before the next line was written: \'{"type": ',
        False,
    ),
    (
        "invalid-reply",
        promises.VALID_REPLY,
        "_reply at (top): 'episode' is a required property",
        False,
    ),
    ("nan-reply", promises.VALID_REPLY, "NaN is not allowed (expected a finite number)", False),
    (
        "buffered",
        promises.LOCK_STEP,
        "got no reply within 3.0 s; it came only when stdin was closed",
        False,
    ),
    (
        "exit-on-bad",
        promises.ONE_REPLY,
        "got no reply: the command closed its output and exited with code 65",
        True,
    ),
    (
        "stops-after-error",
        promises.GOES_ON,
        "the command closed its output and exited with code 65, after the error reply to line",
        None,
    ),
    ("no-errors", promises.ERROR_FOR_BAD, 'is bad but got \'{"type": "', True),
    ("refuses", promises.NO_ERROR_FOR_VALID, 'is valid but got \'{"type": "error", "line":', False),
]


@pytest.mark.parametrize(
    ("mode", "promise", "detail", "line_is_bad"), BROKEN, ids=[b[0] for b in BROKEN]
)
def test_a_broken_controller_fails_naming_the_promise_and_the_line(
    mode, promise, detail, line_is_bad
):
    with pytest.raises(CheckError) as info:
        # 3 s: long enough for a loaded machine to start Python, short for the silent ones
        check_controller([*FAKE_CONTROLLER, mode], examples=100, timeout_s=3.0)
    exc = info.value
    assert exc.promise == promise
    assert str(exc).startswith(f"{promise}: line {exc.line_number}")
    assert detail in str(exc)
    if line_is_bad is not None:  # the line quoted is the one that broke the promise
        assert refused_by_briq(exc.line) == line_is_bad


def test_an_exit_code_that_hides_bad_lines_fails():
    with pytest.raises(
        CheckError, match=r"^exit code: exited with 0, expected 65 \(\d+ of 100 lines were bad\)"
    ):
        check_controller([*FAKE_CONTROLLER, "wrong-exit"], examples=100)


def test_the_same_seed_sends_the_same_lines_and_another_seed_others():
    def first_line_of_failure(seed):
        with pytest.raises(CheckError) as info:
            check_controller([*FAKE_CONTROLLER, "no-errors"], examples=100, seed=seed)
        return info.value.line_number, info.value.line

    a = first_line_of_failure(1)
    assert first_line_of_failure(1) == a
    assert {first_line_of_failure(s) for s in (2, 3)} != {a}


def test_a_command_that_cannot_start_is_named():
    with pytest.raises(
        CheckError,
        match=re.escape("start: cannot run no-such-controller-x: No such file or directory"),
    ):
        check_controller(["no-such-controller-x"])


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        (
            {"task": "ch7"},
            "task: unknown task 'ch7' (briq.testing knows: ch4, ch5 and the modes ch4, "
            "ch4-simple, ch5, ch5-noshare, ch6; a plugin's mode with its chapter)",
        ),
        ({"examples": 0}, "examples: expected a positive integer, got 0"),
        ({"timeout_s": 0}, "timeout_s: expected a positive number of seconds, got 0"),
    ],
)
def test_check_controller_refuses_bad_arguments_by_name(kwargs, message):
    with pytest.raises(ValueError, match=re.escape(message)):
        check_controller(STEP, **kwargs)


# ----------------------------------------------------------------------------- check_shim


def test_the_example_shim_keeps_every_promise():
    report = check_shim([*EXAMPLE_SHIM, "--episodes", "10", "--"])
    assert report.lines == (8, 8)  # scenario 1 ends where the controller exits, 2 where it dies
    assert report.exit_codes == (1, 1)


def test_a_small_shim_keeps_every_promise_and_the_controller_token_is_replaced():
    report = check_shim([*FAKE_SHIM, "good", "--", "{controller}"], error_at=2, exit_after=5)
    assert report.lines == (5, 5)


BROKEN_SHIMS = [
    (
        "no-wait",
        shim_promises.WAITS,
        "line 1 ",
        "line 2 arrived before the reply to this line was written",
    ),
    (
        "crash-on-error",
        shim_promises.HANDLES_ERRORS,
        "",
        "the shim crashed (a traceback) after the scripted error reply to line 3",
    ),
    (
        "hangs",
        shim_promises.HANDLES_EXIT,
        "",
        "the shim was still running 6.0 s after it started; the controller exited after line 8",
    ),
    (
        "exit-0",
        shim_promises.HANDLES_EXIT,
        "",
        "the controller died at line 8 (exit code 1) but the shim exited with 0",
    ),
    (
        "invalid",
        shim_promises.VALID_LINES,
        "line 3 ",
        "briq's controller refused it: insect position (-5.0, 1400.0) is outside the platform",
    ),
    (
        "short",
        shim_promises.RUNS_LONG_ENOUGH,
        "",
        "the shim ended after 2 line(s) (exit code 0), before line 3",
    ),
]


@pytest.mark.parametrize(
    ("mode", "promise", "where", "detail"), BROKEN_SHIMS, ids=[b[0] for b in BROKEN_SHIMS]
)
def test_a_broken_shim_fails_naming_the_promise(mode, promise, where, detail):
    with pytest.raises(CheckError) as info:
        check_shim([*FAKE_SHIM, mode, "--"], timeout_s=6.0)
    assert info.value.promise == promise
    assert str(info.value).startswith(f"{promise}: {where}")
    assert detail in str(info.value)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"task": "ch6"}, "task: unknown task 'ch6' (briq.testing knows: ch4, ch5)"),
        (
            {"error_at": 5, "exit_after": 5},
            "error_at, exit_after: expected 1 <= error_at < exit_after, got 5, 5",
        ),
        (
            {"arena": briq.load_arena("maze_ch4")},
            "arena: check_shim runs a process: pass a shipped name or a file path",
        ),
        ({"task": "ch5"}, "task: check_shim's stand-in controller runs ch4 only, got 'ch5'"),
    ],
)
def test_check_shim_refuses_bad_arguments_by_name(kwargs, message):
    with pytest.raises(ValueError, match=re.escape(message)):
        check_shim(FAKE_SHIM, **kwargs)


# ----------------------------------------------------------------------------- briq check


def invoke(*args):
    return CliRunner().invoke(cli, ["check", *args], catch_exceptions=False)


def test_briq_check_passes_briq_step():
    r = invoke("--examples", "40", "--", *STEP, "--mode", "ch4")
    assert r.exit_code == 0, r.output
    assert re.fullmatch(
        r"ok: .* step --mode ch4 kept every promise over 40 lines \(\d+ bad\), exit code 65\n",
        r.stdout,
    )
    assert r.stderr == ""


def test_briq_check_reports_a_broken_promise_with_exit_65():
    r = invoke("--examples", "40", "--timeout", "3", "--", *FAKE_CONTROLLER, "buffered")
    assert r.exit_code == 65
    assert r.stdout == ""
    assert "broke a promise: lock-step: line 1 " in r.stderr


def test_briq_check_shim_passes_the_example_shim():
    r = invoke("--shim", "--", *EXAMPLE_SHIM, "--episodes", "10", "--")
    assert r.exit_code == 0, r.output
    assert "kept every promise (lines 8 and 8, exit codes 1 and 1)" in r.stdout


@pytest.mark.parametrize(
    ("args", "message"),
    [
        ((), "give the command to check after --, e.g. briq check -- briq step"),
        (
            ("--", "no-such-controller-x"),
            "start: cannot run no-such-controller-x: No such file or directory",
        ),
        (
            ("--task", "ch7", "--", *STEP),
            "task: unknown task 'ch7' (briq.testing knows: ch4, ch5 and",
        ),
    ],
)
def test_briq_check_usage_errors_exit_2_without_a_traceback(args, message):
    r = invoke(*args)
    assert r.exit_code == 2
    assert f"Error: {message}" in r.stderr
    assert "Traceback" not in r.output


def test_briq_check_leaves_no_hypothesis_folder_behind(tmp_path):
    env = {k: v for k, v in os.environ.items() if k != "HYPOTHESIS_STORAGE_DIRECTORY"}
    r = subprocess.run(
        [sys.executable, "-m", "briq.cli", "check", "--examples", "5", "--", *STEP],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 0, r.stderr
    assert list(tmp_path.iterdir()) == []


def test_the_example_shim_stops_cleanly_on_a_reply_that_is_not_json():
    fake = [sys.executable, "-c", "import sys; sys.stdin.readline(); print('not json', flush=True)"]
    r = subprocess.run(
        [*EXAMPLE_SHIM, "--episodes", "1", "--", *fake], capture_output=True, text=True, timeout=60
    )
    assert r.returncode == 1
    assert (
        r.stderr
        == "shim: the controller's reply is not JSON: 'not json\\n' (exit code 0); stopping\n"
    )


def test_briq_check_has_a_ch6_task_from_chapter_6s_own_stage():
    """#22 item 6: briq check had no ch6 task. Its valid lines are what chapter 6's stage
    sends its own controller, its bad lines every mode's; a ch4 controller fails it."""
    step = [sys.executable, "-m", "briq.cli.main", "step"]
    r = CliRunner().invoke(
        cli, ["check", "--task", "ch6", "--examples", "60", "--", *step, "--mode", "ch6"]
    )
    assert r.exit_code == 0, r.output
    assert r.output.startswith("ok: ") and "kept every promise over 60 lines" in r.output
    r = CliRunner().invoke(
        cli, ["check", "--task", "ch6", "--examples", "20", "--", *step, "--mode", "ch4"]
    )
    assert r.exit_code == 65
    assert "broke a promise: no error for a valid line: line 1" in r.output
