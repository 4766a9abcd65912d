"""A hardware shim for `briq step`: copy this file and replace the two hardware functions.

A shim owns the camera and the robot; `briq step` owns the learning. The shim
starts `briq step` as a child process and speaks the protocol of docs/protocol.md
in lock-step: one JSON line out (an observation), one JSON line back (what to do).

    python examples/shim.py --episodes 2          # runs on briq's simulator as fake hardware

What to replace for a real robot:

- ``Hardware.poses()``: the camera's poses now: the insect (x, y, heading) and the
  robot (x, y, heading), mm and degrees in the arena's frame.
- ``Hardware.drive_and_spray(target)``: drive the robot to ``target`` (x, y), spray,
  wait for the reaction; return the poses from when the spray began (t_s).
- ``Hardware.stopped()``: what only the shim knows: a collision, an operator stop, a
  lost insect. Return a reason string to end the episode as a failure, or None.

Everything else (the protocol, the episode loop) stays as it is.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from typing import Any

import numpy as np

import briq
from briq import sim


class Hardware:
    """Fake hardware: briq's simulator stands in for the camera, the insect and the robot."""

    def __init__(self, arena: briq.Arena, seed: int) -> None:
        self.arena, self.params = arena, sim.SimParams()
        self.rng = np.random.default_rng(seed)
        self.world = sim.start_world(arena, reactivity=1.0)
        self.stop: str | None = None

    def new_episode(self) -> None:
        self.world, self.stop = sim.start_world(self.arena, reactivity=1.0), None

    def poses(self) -> sim.Pose:  # REPLACE: read the camera
        return sim.pose(self.world)

    def drive_and_spray(self, target: tuple[float, float]) -> sim.Pose | None:  # REPLACE
        it = sim.run_action(self.world, target, self.arena, self.params, self.rng)
        self.world = it.world
        self.stop = it.stop if it.stop in ("collision", "time-out") else None
        return it.spray_start

    def stopped(self) -> str | None:  # REPLACE: collision sensor, operator button, ...
        return self.stop


def observation(now: sim.Pose, spray: sim.Pose | None) -> dict[str, Any]:
    def robots(p: sim.Pose) -> list[dict[str, Any]]:
        return [{"id": "epuck1", "x": p.robot[0], "y": p.robot[1], "heading": p.robot[2]}]

    def insect(p: sim.Pose) -> dict[str, float]:
        return {"x": p.insect[0], "y": p.insect[1], "heading": p.insect[2]}

    msg = {"type": "observation", "t": now.t, "insect": insect(now), "robots": robots(now)}
    if spray is not None:
        msg["spray_start"] = {"t": spray.t, "insect": insect(spray), "robots": robots(spray)}
    return msg


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=2)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--arena", default="maze_ch4")
    args = ap.parse_args()

    # The controller: `briq step` as a child process (add --state FILE to keep what it learns).
    cmd = [sys.executable, "-m", "briq.cli", "step", "--mode", "ch4", "--arena", args.arena,
           "--seed", str(args.seed)]  # fmt: skip
    brain = subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    assert brain.stdin is not None and brain.stdout is not None

    def ask(msg: dict[str, Any], tries: int = 3) -> dict[str, Any]:
        for _ in range(tries):
            brain.stdin.write(json.dumps(msg) + "\n")
            brain.stdin.flush()  # lock-step: the reply comes before we write again
            reply = json.loads(brain.stdout.readline())
            if reply["type"] != "error" or not reply["error"].startswith("state not saved:"):
                break
            # The brain did not take the line (its disk refused the save): do not act on
            # it; send it again in a while (docs/protocol.md, recovery recipe).
            print(f"briq step: {reply['error']}; retrying", file=sys.stderr)
            time.sleep(1.0)
        if reply["type"] == "error":
            raise RuntimeError(f"briq step refused a line: {reply['error']}")
        return reply

    hello = ask({"type": "hello"})
    print(f"controller: briq {hello['briq']}, mode {hello['mode']}, arena {hello['arena']['name']}")
    hw = Hardware(briq.load_arena(args.arena), args.seed)
    for _ in range(args.episodes):
        hw.new_episode()
        spray = None
        while True:
            reply = ask(observation(hw.poses(), spray))
            if reply["type"] == "episode_end":  # briq saw the goal, a restricted cell, the limit
                print(f"episode {reply['episode'] + 1}: {reply['result']} ({reply['reason']}), "
                      f"{reply['iterations']} iterations")  # fmt: skip
                break
            act = reply["actions"][0]
            spray = hw.drive_and_spray((act["target"]["x"], act["target"]["y"]))
            reason = hw.stopped()
            if reason is not None:  # what only the shim can see
                end = ask({"type": "episode_end", "result": "failure", "reason": reason})
                print(
                    f"episode {end['episode'] + 1}: failure ({reason}), {end['iterations']} iterations"
                )
                break
    brain.stdin.close()
    return brain.wait()


if __name__ == "__main__":
    sys.exit(main())
