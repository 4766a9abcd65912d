"""A hardware shim for `briq step`: copy this file and replace the three hardware functions.

A shim owns the camera and the robot; `briq step` owns the learning. The shim
starts `briq step` as a child process and speaks the protocol of docs/protocol.md
in lock-step: one JSON line out (an observation), one JSON line back (what to do).

    python examples/shim.py --episodes 2          # runs on briq's simulator as fake hardware
    python examples/shim.py -- briq step --mode ch4 --state brain.json   # another controller

An error reply (briq refused a line) is reported on stderr and the shim goes on
with fresh poses; a controller that exits ends the shim with a message and exit
code 1 (or the controller's own code), never a traceback. `briq.testing.check_shim`
checks exactly this (tests/cli/test_check_cli.py runs it on this file).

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
import contextlib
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


class ControllerGone(Exception):
    """The controller exited or crashed, or refused too many lines in a row."""


class Controller:
    """`briq step` (or any controller command) as a child process, asked in lock-step."""

    MAX_REFUSED_IN_A_ROW = 3

    def __init__(self, cmd: list[str]) -> None:
        self.proc = subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
        self.refused = 0

    def ask(self, msg: dict[str, Any], tries: int = 3) -> dict[str, Any]:
        """Send one line and wait for its one reply (an error reply is returned too).

        A "state not saved" reply means the brain did not take the line (its disk
        refused the save): it is not acted on, and the line is sent again in a while
        (docs/protocol.md, the recovery recipe), up to ``tries`` times.
        """
        for _ in range(tries):
            reply = self._exchange(msg)
            error = str(reply.get("error", "")) if reply.get("type") == "error" else ""
            if not error.startswith("state not saved:"):
                break
            print(f"shim: briq step: {error}; retrying", file=sys.stderr)
            time.sleep(1.0)
        if reply.get("type") != "error":
            self.refused = 0
            return reply
        # A bad line changes nothing: report it and go on, unless it keeps happening.
        print(f"shim: the controller refused a line: {reply.get('error')}", file=sys.stderr)
        self.refused += 1
        if self.refused >= self.MAX_REFUSED_IN_A_ROW:
            raise ControllerGone(f"the controller refused {self.refused} lines in a row")
        return reply

    def _exchange(self, msg: dict[str, Any]) -> dict[str, Any]:
        """One line out, its one reply in (lock-step)."""
        stdin, stdout = self.proc.stdin, self.proc.stdout
        if stdin is None or stdout is None:
            raise ControllerGone("no pipes to the controller")
        try:
            stdin.write(json.dumps(msg) + "\n")
            stdin.flush()  # lock-step: the reply comes before we write again
        except BrokenPipeError:
            raise ControllerGone("the controller stopped reading") from None
        line = stdout.readline()
        if not line:
            raise ControllerGone("the controller closed its output")
        try:
            reply: dict[str, Any] = json.loads(line)
        except ValueError:
            raise ControllerGone(f"the controller's reply is not JSON: {line[:80]!r}") from None
        return reply

    def close(self) -> int:
        if self.proc.stdin is not None:
            with contextlib.suppress(BrokenPipeError):
                self.proc.stdin.close()
        return self.proc.wait()


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=2)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--arena", default="maze_ch4")
    ap.add_argument("controller", nargs="*", help="after --: the controller command")
    args = ap.parse_args()

    # The controller: `briq step` as a child process (add --state FILE to keep what it learns).
    cmd = args.controller or [sys.executable, "-m", "briq.cli", "step", "--mode", "ch4",
                              "--arena", args.arena, "--seed", str(args.seed)]  # fmt: skip
    try:
        brain = Controller(cmd)
    except OSError as exc:
        print(
            f"shim: cannot start the controller {cmd[0]!r}: {exc.strerror or exc}", file=sys.stderr
        )
        return 1
    try:
        run(brain, args)
    except ControllerGone as exc:
        code = brain.close()
        print(f"shim: {exc} (exit code {code}); stopping", file=sys.stderr)
        return code or 1
    return brain.close()


def run(brain: Controller, args: argparse.Namespace) -> None:
    """The episodes: observe, ask, drive and spray, until briq or the hardware ends each."""
    hello = brain.ask({"type": "hello"})
    if hello["type"] == "hello":
        print(
            f"controller: briq {hello['briq']}, mode {hello['mode']}, arena {hello['arena']['name']}"
        )
    hw = Hardware(briq.load_arena(args.arena), args.seed)
    for _ in range(args.episodes):
        hw.new_episode()
        spray = None
        while True:
            reply = brain.ask(observation(hw.poses(), spray))
            if reply["type"] == "error":  # nothing happened: observe afresh
                spray = None
                continue
            if reply["type"] == "episode_end":  # briq saw the goal, a restricted cell, the limit
                print(f"episode {reply['episode'] + 1}: {reply['result']} ({reply['reason']}), "
                      f"{reply['iterations']} iterations")  # fmt: skip
                break
            act = reply["actions"][0]
            spray = hw.drive_and_spray((act["target"]["x"], act["target"]["y"]))
            reason = hw.stopped()
            if reason is not None:  # what only the shim can see
                end = brain.ask({"type": "episode_end", "result": "failure", "reason": reason})
                if end["type"] == "episode_end":
                    print(f"episode {end['episode'] + 1}: failure ({reason}), "
                          f"{end['iterations']} iterations")  # fmt: skip
                break


if __name__ == "__main__":
    sys.exit(main())
