"""`briq step` as a real child process over real pipes: lock-step, locks, kill -9, signals."""

import json
import os
import random
import select
import signal
import subprocess
import sys
import time

import pytest

import briq
from briq.cli.statefile import load_state

START = {"x": 1695.8333333333333, "y": 1406.25, "heading": 180.0}


def obs(t, x=START["x"], y=START["y"]):
    return (
        json.dumps(
            {
                "type": "observation",
                "t": t,
                "insect": {"x": x, "y": y, "heading": 180.0},
                "robots": [{"id": "r1", "x": 2000.0, "y": 1600.0}],
            }
        )
        + "\n"
    )


def spawn(*args, stdout=subprocess.PIPE):
    env = {k: v for k, v in os.environ.items() if k != "PYTHONUNBUFFERED"}
    return subprocess.Popen(
        [sys.executable, "-m", "briq.cli", "step", *args],
        stdin=subprocess.PIPE,
        stdout=stdout,
        stderr=subprocess.DEVNULL if stdout is subprocess.DEVNULL else subprocess.PIPE,
        env=env,
    )


def read_line(p, timeout=30.0):
    ready, _, _ = select.select([p.stdout], [], [], timeout)
    assert ready, "no reply within the timeout: the reply is stuck in a buffer"
    return p.stdout.readline()


def test_each_reply_arrives_before_the_next_line_is_written():
    p = spawn("--seed", "1")
    try:
        for k in range(5):
            p.stdin.write(obs(10.0 * k, START["x"] - 5 * k).encode())
            p.stdin.flush()
            reply = json.loads(read_line(p))
            assert reply["type"] == "actions" and reply["iteration"] == k + 1
    finally:
        p.stdin.close()
        assert p.wait(10) == 0


def test_a_second_process_on_the_same_state_refuses_at_once(tmp_path):
    state = tmp_path / "s.json"
    first = spawn("--state", str(state), "--seed", "1")
    try:
        first.stdin.write(obs(0.0).encode())
        first.stdin.flush()
        read_line(first)
        t0 = time.monotonic()
        second = subprocess.run(
            [sys.executable, "-m", "briq.cli", "step", "--state", str(state)],
            input=obs(0.0).encode(),
            capture_output=True,
            timeout=30,
        )
        assert time.monotonic() - t0 < 10
        assert second.returncode == 75
        assert b"is in use by briq step pid" in second.stderr
        assert second.stdout == b""
    finally:
        first.stdin.close()
        first.wait(10)
    assert load_state(state)["learner"]["iteration"] == 1


def _valid(state):
    saved = load_state(state)  # raises on a torn file
    briq.learner_from_dict(saved["learner"], briq.LearnerConfig())
    return saved


def test_kill_9_at_random_moments_never_leaves_a_torn_state(tmp_path):
    rng = random.Random(20151201)
    state = tmp_path / "s.json"
    lines = "".join(obs(10.0 * k, START["x"] - (k % 40), START["y"]) for k in range(3000)).encode()
    kills = 0
    for _ in range(12):
        p = spawn(
            "--state", str(state), stdout=subprocess.DEVNULL
        )  # nobody reads: no pipe may fill up
        try:
            p.stdin.write(lines[: rng.randrange(1000, len(lines))])
            p.stdin.flush()
        except BrokenPipeError:
            pass
        time.sleep(rng.uniform(0.05, 0.6))
        p.send_signal(signal.SIGKILL)
        p.wait(10)
        kills += 1
        _valid(state)
    assert kills == 12


def _wait_for_lines(path, n, timeout=60.0):
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        if path.exists() and len(path.read_text().splitlines()) >= n:
            return
        time.sleep(0.02)
    raise AssertionError(f"briq step logged fewer than {n} lines in {timeout} s")


def test_sigterm_saves_and_exits_143(tmp_path):
    state, log = tmp_path / "s.json", tmp_path / "log.jsonl"
    p = spawn(
        "--state",
        str(state),
        "--save-every",
        "1000",
        "--seed",
        "2",
        "--log",
        str(log),
        stdout=subprocess.DEVNULL,
    )
    p.stdin.write(obs(0.0).encode() + obs(10.0, START["x"] - 20).encode())
    p.stdin.flush()
    _wait_for_lines(log, 2)  # both lines handled (the log is flushed line by line)
    p.send_signal(signal.SIGTERM)
    assert p.wait(30) == 143
    assert (
        _valid(state)["learner"]["iteration"] == 2
    )  # saved although --save-every had not come round


def test_closed_stdout_ends_quietly_after_saving(tmp_path):
    state = tmp_path / "s.json"
    p = spawn("--state", str(state), "--save-every", "1000", "--seed", "2")
    p.stdin.write(obs(0.0).encode())
    p.stdin.flush()
    read_line(p)
    p.stdout.close()  # the shim went away
    try:
        p.stdin.write(obs(10.0, START["x"] - 20).encode())
        p.stdin.close()
    except BrokenPipeError:
        pass
    assert p.wait(10) == 0
    assert b"Traceback" not in p.stderr.read()
    assert _valid(state)["learner"]["iteration"] >= 1


def test_eof_on_dev_null_is_a_clean_exit(tmp_path):
    state = tmp_path / "new" / "s.json"
    state.parent.mkdir()
    r = subprocess.run(
        [sys.executable, "-m", "briq.cli", "step", "--state", str(state), "--seed", "5"],
        stdin=subprocess.DEVNULL,
        capture_output=True,
        timeout=30,
    )
    assert r.returncode == 0 and r.stdout == b"" and r.stderr == b""
    assert _valid(state)["seed"] == 5  # created at start


@pytest.mark.parametrize("debug", [False, True])
def test_internal_failures_are_one_line_unless_debug(debug):
    # A bug of briq's (here planted: the rule-base loader raises) is one line, exit 1.
    code = (
        "import sys, briq, briq.cli.main as m\n"
        "def boom(*a, **k): raise RuntimeError('planted bug')\n"
        "briq.load_rulebase = boom\n"
        f"sys.argv = ['briq', *{['--debug'] if debug else []!r}, 'fuzzy', 'reward_ch4', '1', '2']\n"
        "m.main()\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, timeout=30)
    assert r.returncode == 1
    assert (b"Traceback" in r.stderr) == debug
    if not debug:
        assert r.stderr == (
            b"briq: internal error: RuntimeError: planted bug (run with --debug for details)\n"
        )
