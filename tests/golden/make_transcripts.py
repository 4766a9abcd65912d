"""Regenerate the golden `briq step` transcripts (run only when the protocol changes on purpose).

    python tests/golden/make_transcripts.py

For each mode, a short session in the follow-the-puff world of tests/worlds.py:
hello, one episode cut by max_iterations = 12 (config.toml), three observations
of a second episode, an episode_end from the shim. The input lines are written
from an in-process run of the core with seed 7; the output is what `briq step
--seed 7` answers, byte for byte.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np

import briq

HERE = Path(__file__).parent / "transcripts"
CONFIG = HERE / "config.toml"


def _pose(x, y, h):
    return {"x": x, "y": y, "heading": h}


def session_lines(mode: str) -> list[str]:
    cfg = briq.config_from_dict(
        {"max_iterations": 12}, briq.LearnerConfig(briq.Ch4Task(reward_mode=mode))
    )
    learner = briq.init_learner(cfg)
    rng = np.random.default_rng(7)
    lines = [json.dumps({"type": "hello", "id": "h1"})]
    for episode, limit in ((0, None), (1, 3)):
        x, y, h = cfg.task.arena.insect_start
        robot = cfg.task.arena.robot_start[:2]
        t = 100.0 * episode
        spray = None
        for k in range(limit or 10**6):
            obs = {
                "type": "observation",
                "id": f"e{episode}o{k}",
                "t": t,
                "insect": _pose(x, y, h),
                "robots": [{"id": "r1", "x": robot[0], "y": robot[1], "heading": 0.0}],
            }
            if spray is not None:
                obs["spray_start"] = spray
            lines.append(json.dumps(obs))
            sp = (
                None
                if spray is None
                else briq.Snapshot(
                    spray["t"],
                    (spray["insect"]["x"], spray["insect"]["y"], spray["insect"]["heading"]),
                    (spray["robots"][0]["x"], spray["robots"][0]["y"]),
                )
            )
            learner, d = briq.step(cfg, learner, briq.Observation(t, (x, y, h), robot, sp), rng)
            if d.outcome is not None:
                learner = briq.end_episode(cfg, learner, d.outcome)
                break
            tx, ty = d.target
            spray = {
                "t": t + 4.0,
                "insect": _pose(x, y, h),
                "robots": [{"id": "r1", "x": tx, "y": ty}],
            }
            dist = math.hypot(tx - x, ty - y)
            h = math.degrees(math.atan2(ty - y, tx - x)) % 360.0
            x, y = x + 30.0 * (tx - x) / dist, y + 30.0 * (ty - y) / dist
            robot = (tx, ty)
            t += 10.0
    lines.append(
        json.dumps(
            {"type": "episode_end", "result": "aborted", "reason": "operator stop", "id": "end"}
        )
    )
    return lines


def main() -> None:
    HERE.mkdir(exist_ok=True)
    CONFIG.write_text("max_iterations = 12\n", encoding="utf-8")
    for mode, reward in (("ch4", "fuzzy"), ("ch4-simple", "simple")):
        inp = HERE / f"{mode}.in.jsonl"
        inp.write_text("\n".join(session_lines(reward)) + "\n", encoding="utf-8")
        out = subprocess.run(
            [
                sys.executable,
                "-m",
                "briq.cli",
                "step",
                "--mode",
                mode,
                "--seed",
                "7",
                "--config",
                str(CONFIG),
            ],
            input=inp.read_bytes(),
            capture_output=True,
            check=True,
        ).stdout
        (HERE / f"{mode}.out.jsonl").write_bytes(out)
        print(f"{mode}: {len(out.splitlines())} replies")


def ch6_session_lines() -> list[str]:
    """Chapter 6 (#14): hello, the observations of 14 actions (and the searches between
    them) taken from the simulator with the learner seeded 7 in the loop, contours on
    the first six sightings, an episode_end from the shim."""
    from briq.chapters import controller_params
    from briq.protocol import Controller, ControllerState
    from briq.sim import run_episodes
    from briq.tasks.ch6 import Ch6ObservationMsg

    params = controller_params("ch6", seed=7)
    inner = Controller(params, np.random.default_rng(7))
    lines = [json.dumps({"type": "hello", "id": "h1"})]
    sightings = []

    class Recorder:  # the shim's lines, as the learner in the loop saw them
        def respond(self, state, message):
            if not isinstance(message, Ch6ObservationMsg):
                return inner.respond(state, message)
            k, obs = len(lines), message.observation
            s = obs.sighting
            if s is not None:
                sightings.append(k)
            if s is not None and len(sightings) > 6:
                obs = obs._replace(sighting=s._replace(contour=None))
                s = obs.sighting
            if s is not None and s.contour is not None:
                rounded = tuple((round(x, 3), round(y, 3)) for x, y in s.contour)
                obs = obs._replace(sighting=s._replace(contour=rounded))
            message = Ch6ObservationMsg(obs, ("r1",), f"o{k}")
            d = params.chapter.encode(params.config, message)
            lines.append(json.dumps({"type": "observation", "id": d["id"], "t": d["t"],
                                     "robots": d["robots"], "camera": d["camera"]}))  # fmt: skip
            return inner.respond(state, message)

    stage = params.chapter.stage(params.config, None)
    start = ControllerState(params.chapter.init(params.config))
    run_episodes(Recorder(), start, stage, None, np.random.default_rng(8), iterations=14)
    lines.append(
        json.dumps(
            {"type": "episode_end", "result": "aborted", "reason": "operator stop", "id": "end"}
        )
    )
    return lines


def main_ch6() -> None:
    inp = HERE / "ch6.in.jsonl"
    inp.write_text("\n".join(ch6_session_lines()) + "\n", encoding="utf-8")
    out = subprocess.run(
        [sys.executable, "-m", "briq.cli", "step", "--mode", "ch6", "--seed", "7"],
        input=inp.read_bytes(),
        capture_output=True,
        check=True,
    ).stdout
    (HERE / "ch6.out.jsonl").write_bytes(out)
    print(f"ch6: {len(out.splitlines())} replies")


def ch5_session_lines() -> list[str]:
    """Chapter 5 (#13): two robots; hello, one episode cut by max_iterations = 12, three
    observations of a second, an episode_end from the shim. The insect walks 30 mm
    toward robot 1's spraying position each iteration; robot 2 stays where it sprayed."""
    cfg = briq.team_config_from_dict({"max_iterations": 12}, briq.TeamConfig())
    team = briq.init_team(cfg)
    rng = np.random.default_rng(7)
    arena = cfg.task.arena
    lines = [json.dumps({"type": "hello", "id": "h1"})]
    for episode, limit in ((0, None), (1, 3)):
        x, y, h = arena.insect_start
        robots = [p[:2] for p in arena.robot_starts]
        t = 100.0 * episode
        spray = None
        for k in range(limit or 10**6):
            obs = {
                "type": "observation",
                "id": f"e{episode}o{k}",
                "t": t,
                "insect": _pose(x, y, h),
                "robots": [
                    {"id": rid, "x": r[0], "y": r[1], "heading": 0.0}
                    for rid, r in zip(("r1", "r2"), robots, strict=True)
                ],
            }
            if spray is not None:
                obs["spray_start"] = spray
            lines.append(json.dumps(obs))
            sp = (
                None
                if spray is None
                else briq.Snapshot(
                    spray["t"],
                    (spray["insect"]["x"], spray["insect"]["y"], spray["insect"]["heading"]),
                    (spray["robots"][0]["x"], spray["robots"][0]["y"]),
                    ((spray["robots"][1]["x"], spray["robots"][1]["y"]),),
                )
            )
            o = briq.Observation(t, (x, y, h), robots[0], sp, 0.0, (robots[1],), (0.0,))
            team, d = briq.team_step(cfg, team, o, rng)
            if d.outcome is not None:
                team = briq.end_team_episode(cfg, team, d.outcome)
                break
            spray = {
                "t": t + 4.0,
                "insect": _pose(x, y, h),
                "robots": [
                    {"id": rid, "x": tx, "y": ty}
                    for rid, (tx, ty) in zip(("r1", "r2"), d.targets, strict=True)
                ],
            }
            (tx, ty) = d.targets[0]
            dist = math.hypot(tx - x, ty - y)
            h = math.degrees(math.atan2(ty - y, tx - x)) % 360.0
            x, y = x + 30.0 * (tx - x) / dist, y + 30.0 * (ty - y) / dist
            robots = list(d.targets)
            t += 10.0
    lines.append(
        json.dumps(
            {"type": "episode_end", "result": "aborted", "reason": "operator stop", "id": "end"}
        )
    )
    return lines


def main_ch5() -> None:
    for mode in ("ch5", "ch5-noshare"):
        inp = HERE / f"{mode}.in.jsonl"
        inp.write_text("\n".join(ch5_session_lines()) + "\n", encoding="utf-8")
        out = subprocess.run(
            [sys.executable, "-m", "briq.cli", "step", "--mode", mode, "--seed", "7",
             "--config", str(CONFIG)],
            input=inp.read_bytes(),
            capture_output=True,
            check=True,
        ).stdout  # fmt: skip
        (HERE / f"{mode}.out.jsonl").write_bytes(out)
        print(f"{mode}: {len(out.splitlines())} replies")


if __name__ == "__main__":
    main()
    main_ch5()
    main_ch6()
