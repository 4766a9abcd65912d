"""The shim on the emulated hardware: whole episodes, the log, the safety layer's hostile cases,
and the 20-seed agreement with the pure simulator."""

import pytest

pytest.importorskip("cv2")  # the hw extra (CI installs it, so these run there)
pytest.importorskip("serial")

import math
import sys

import briq
from briq.hw.render import Scene
from briq.hw.shim import (
    ChildController,
    InProcessController,
    ShimParams,
    run,
    target_problem,
    too_close,
)
from briq.hw.simrig import open_sim, reference_episode

ARENA = briq.load_arena("maze_ch4")
FAST = ShimParams(drive_frame_s=1.0, wait_frame_s=2.0)  # the sim camera's frames (docs/hardware.md)


class Interrupt:
    """A controller that gets Ctrl-C at its n-th observation (the run's end in these tests)."""

    def __init__(self, inner, n):
        self.inner, self.n, self.seen = inner, n, 0

    def ask(self, msg):
        if msg.get("type") == "observation":
            self.seen += 1
            if self.seen >= self.n:
                raise KeyboardInterrupt
        return self.inner.ask(msg)

    def close(self):
        return 0


def _run(seed, brain, sp=FAST, prepare=None):
    sim = open_sim(ARENA, 1, seed)
    try:
        if prepare is not None:
            prepare(sim)
        log = []
        code, why = run(sim.hw, brain, sp, log.append)
        return code, why, log, sim
    finally:
        sim.close()


def _stops(log):
    return [r["why"] for r in log if r["type"] == "stop"]


def test_an_episode_runs_and_its_log_is_what_briq_plot_reads():
    code, why, log, sim = _run(3, InProcessController("ch4", 3))
    assert (code, why) == (0, "1 episode(s) done")
    kinds = {r["type"] for r in log}
    assert {"line", "frame", "command", "spray", "step", "episode", "stop"} <= kinds
    (episode,) = [r for r in log if r["type"] == "episode"]
    assert episode["result"] in ("success", "failure") and episode["iterations"] >= 1
    assert sim.rig.wheels == [(0.0, 0.0)]  # the robot is left stopped
    # every observation sent had both bodies, and every spray has its spray_start after
    obs = [r["in"] for r in log if r["type"] == "line" and r["in"]["type"] == "observation"]
    # (the last may have none: the insect entered a cell before the spray)
    assert all("spray_start" in o for o in obs[1:-1]) and "spray_start" not in obs[0]
    assert all(o["spray_start"]["t"] <= o["t"] for o in obs if "spray_start" in o)
    # the tracker in the loop: every frame with both bodies tracked is within 5 mm of the truth
    errors = [math.hypot(r["insect"]["x"] - r["truth"]["insect"][0], r["insect"]["y"] - r["truth"]["insect"][1])
              for r in log if r["type"] == "frame" and "x" in r["insect"]]  # fmt: skip
    assert len(errors) > 20 and sum(e <= 5.0 for e in errors) >= 0.99 * len(errors)


def test_the_log_is_plotted_by_briq_plot(tmp_path):
    from briq.cli.plot import read_log
    from briq.codec import dumps

    _, _, log, _ = _run(3, InProcessController("ch4", 3))
    path = tmp_path / "hw.jsonl"
    path.write_text("".join(dumps(r) + "\n" for r in [{"type": "run", "arena": "maze_ch4"}, *log]))
    (run_,) = read_log(str(path))
    assert len(run_.episodes) == 1 and run_.paths[0]


def test_ctrl_c_stops_the_robot_and_ends_the_episode():
    code, why, log, sim = _run(4, Interrupt(InProcessController("ch4", 4), 3))
    assert (code, why) == (130, "operator stop (Ctrl-C)")
    assert _stops(log)[-1] == "operator stop (Ctrl-C)"
    assert sim.rig.wheels == [(0.0, 0.0)]


def test_a_marker_hidden_for_2_s_is_ridden_out():
    def hide(sim):
        sim.camera.scene_hook = lambda t, s: Scene(
            s.insect, s.robots, frozenset({10}) if 8.0 <= t < 10.0 else s.hidden
        )

    code, _, log, _ = _run(4, Interrupt(InProcessController("ch4", 4), 4), prepare=hide)
    lost = [r for r in log if r["type"] == "frame" and "lost" in r["robots"][0]]
    assert lost and all(8.0 <= r["t"] < 10.0 for r in lost)
    assert code == 130 and not any("tracked" in w for w in _stops(log))


def test_a_marker_hidden_longer_than_the_bound_stops_the_robot():
    def hide(sim):
        sim.camera.scene_hook = lambda t, s: Scene(
            s.insect, s.robots, frozenset({10}) if t >= 8.0 else s.hidden
        )

    _code, _, log, sim = _run(4, Interrupt(InProcessController("ch4", 4), 6), prepare=hide)
    assert any(
        w.startswith(
            ("robot epuck1 has not been tracked for 2.", "robot epuck1 not found in 2.5 s")
        )
        for w in _stops(log)
    ), _stops(log)
    (episode,) = [r for r in log if r["type"] == "episode"]
    assert episode["result"] == "aborted" and sim.rig.wheels == [(0.0, 0.0)]


def test_a_frame_with_no_platform_stops_the_robot():
    def away(sim):
        sim.camera.scene_hook = lambda t, s: Scene(s.insect, s.robots, s.hidden, platform=t < 8.0)

    _, _, log, sim = _run(4, Interrupt(InProcessController("ch4", 4), 6), prepare=away)
    frames = [r for r in log if r["type"] == "frame" and r["t"] >= 8.0]
    assert frames and frames[0]["insect"] == {"lost": "no platform in view"}
    assert any(
        "has not been tracked" in w or "not found in 2.5 s of frames" in w for w in _stops(log)
    ), _stops(log)
    assert sim.rig.wheels == [(0.0, 0.0)]


def test_an_insect_under_the_robot_is_lost_and_the_robot_stopped():
    def under(sim):  # from t = 8 s the camera sees the insect where the robot is
        sim.camera.scene_hook = lambda t, s: Scene(
            (s.robots[0][0], s.robots[0][1], 0.0) if t >= 8.0 else s.insect, s.robots, s.hidden
        )

    _, _, log, sim = _run(4, Interrupt(InProcessController("ch4", 4), 6), prepare=under)
    lost = {r["insect"].get("lost") for r in log if r["type"] == "frame" and r["t"] >= 8.0}
    assert (
        lost <= {"no dark blob on the platform", "the insect is against a robot (maybe under it)"}
        and lost
    )
    assert any(
        "the insect has not been tracked" in w or "the insect not found" in w for w in _stops(log)
    ), _stops(log)
    assert sim.rig.wheels == [(0.0, 0.0)]


def test_a_robot_that_stops_answering_ends_the_run_saying_why():
    class Silence(Interrupt):
        def ask(self, msg):
            if msg.get("type") == "observation":
                self.seen += 1
                if self.seen == self.n:
                    self.sim.robots[0].silent = True
            return self.inner.ask(msg)

    brain = Silence(InProcessController("ch4", 4), 2)
    code, why, log, _ = _run(4, brain, prepare=lambda sim: setattr(brain, "sim", sim))
    assert (
        code == 1 and why.startswith("robot: the robot at '/dev/pts/") and "did not answer" in why
    )
    assert _stops(log)[-1].startswith("robot: ")
    (episode,) = [r for r in log if r["type"] == "line" and r["in"]["type"] == "episode_end"] or [
        None
    ]
    assert episode is None or episode["in"]["reason"] == "robot not answering"


def test_garbage_on_the_robots_port_is_ridden_out():
    def garble(sim):
        sim.robots[0].garbage = True

    code, _why, log, _ = _run(4, Interrupt(InProcessController("ch4", 4), 3), prepare=garble)
    assert code == 130 and len([r for r in log if r["type"] == "command"]) > 5


CHILD = "import sys, json\nfor i, line in enumerate(sys.stdin):\n{body}"


def test_a_controller_that_exits_stops_the_robot():
    script = CHILD.format(
        body="    if i == 2: sys.exit(3)\n    print(json.dumps(__import__('briq.hw.shim', fromlist=['x']).InProcessController('ch4', 4).ask(json.loads(line))) if i == 0 else json.dumps({'type': 'actions', 'actions': [{'robot': 'epuck1', 'target': {'x': 1400.0, 'y': 1300.0}, 'spray': True}]}), flush=True)"
    )
    brain = ChildController([sys.executable, "-c", script], timeout_s=10.0)
    code, why, log, sim = _run(4, brain)
    brain.close()
    assert (code, why) == (1, "controller: the controller exited (exit code 3)")
    assert _stops(log)[-1] == "controller: the controller exited (exit code 3)"
    assert sim.rig.wheels == [(0.0, 0.0)]


def test_a_silent_controller_stops_the_robot():
    script = CHILD.format(
        body="    print(json.dumps(__import__('briq.hw.shim', fromlist=['x']).InProcessController('ch4', 4).ask(json.loads(line))), flush=True) if i == 0 else __import__('time').sleep(30)"
    )
    brain = ChildController([sys.executable, "-c", script], timeout_s=0.5)
    code, why, _log, _ = _run(4, brain)
    brain.proc.kill()
    brain.close()
    assert (code, why) == (1, "controller: the controller said nothing for 0.5 s")


def test_a_target_far_off_the_platform_is_refused():
    class Far(Interrupt):
        def ask(self, msg):
            reply = self.inner.ask(msg)
            if reply.get("type") == "actions":
                reply["actions"][0]["target"] = {"x": -1000.0, "y": 50.0}
            return reply

    code, _, log, _ = _run(4, Far(InProcessController("ch4", 4), 99))
    assert (
        "target (-1000.0, 50.0) is off the platform (0..2200 × 0..1800 mm) by more than 300 mm"
        in _stops(log)
    )
    (episode,) = [r for r in log if r["type"] == "episode"]
    assert episode["result"] == "aborted" and code == 0


def test_safety_rules_by_hand():
    assert too_close([(0.0, 0.0, 0.0)], (66.9, 0.0, 0.0), 67.0) == 0
    assert too_close([(0.0, 0.0, 0.0)], (67.0, 0.0, 0.0), 67.0) is None
    assert target_problem({"x": 2500.0, "y": 1800.0}, ARENA) is None
    assert target_problem({"x": float("nan"), "y": 0}, ARENA).startswith(
        "target: expected finite x and y"
    )
    assert target_problem([1, 2], ARENA) == "target: expected {x, y}, got [1, 2]"


@pytest.fixture(scope="module")
def twenty_seeds():
    """Seeds 1-20: the pure simulator's episode and the emulated hardware's, one controller each
    (briq step's, in process: the pipes are tested above and in tests/hw/test_cli.py)."""
    rows = []
    for seed in range(1, 21):
        ref = reference_episode(ARENA, InProcessController("ch4", seed), seed)
        sim = open_sim(ARENA, 1, seed)
        try:
            log = []
            run(sim.hw, InProcessController("ch4", seed), FAST, log.append)
        finally:
            sim.close()
        (ep,) = [r for r in log if r["type"] == "episode"]
        rows.append((ref, ep))
    return rows


def test_a_collision_margin_that_is_not_a_finite_non_negative_number_is_refused():
    for bad in (-1.0, float("nan"), float("inf"), True, "4"):
        with pytest.raises(ValueError, match="collision_margin_mm must be a finite number >= 0"):
            ShimParams(collision_margin_mm=bad)
    assert ShimParams(collision_margin_mm=0).collision_margin_mm == 0


def test_the_outcome_agrees_with_the_pure_simulator_on_90_percent_of_20_seeds(twenty_seeds):
    same = [ref["result"] == ep["result"] for ref, ep in twenty_seeds]
    assert sum(same) >= 18, [
        (r["result"], r.get("reason"), e["result"], e["reason"]) for r, e in twenty_seeds
    ]
    # and no episode ended by a crash: each ended by briq (a cell) or by a named safety stop
    assert all(isinstance(e["reason"], str) and e["reason"] for _, e in twenty_seeds)
    # the reasons too, mostly: a loop that stopped for its own reasons (lost tracking, a
    # collision) more than now and then would agree on "failure" and not on this
    assert sum(ref.get("reason") == ep["reason"] for ref, ep in twenty_seeds) >= 16


def test_chapter_5_drives_two_robots_each_with_its_marker_and_pump():
    from briq.experiments import mode_sim_params

    arena = briq.load_arena("arena_ch5")
    sim = open_sim(arena, 2, 2, params=mode_sim_params("ch5"))
    try:
        log = []
        code, _ = run(sim.hw, InProcessController("ch5", 2), FAST, log.append)
    finally:
        sim.close()
    assert code == 0
    obs = [r["in"] for r in log if r["type"] == "line" and r["in"]["type"] == "observation"]
    assert all([x["id"] for x in o["robots"]] == ["epuck1", "epuck2"] for o in obs)
    sprays = [r["robot"] for r in log if r["type"] == "spray"]
    assert sprays[:2] == ["epuck1", "epuck2"] and sim.pumps[1].log[:1] == [b"P,500"]
    assert sim.rig.wheels == [(0.0, 0.0), (0.0, 0.0)]
