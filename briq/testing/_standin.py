"""A scripted ``briq step`` for :func:`briq.testing.check_shim`: ``python -m briq.testing._standin``.

It answers like ``briq step --mode ch4`` (the same pure ``briq.protocol.handle``),
except where the script says otherwise: line ``--error-at`` gets an error reply
(and changes nothing), and after line ``--exit-after`` it exits: with code 0 after
replying, or with ``--crash`` at once, without a reply, with code 1. Before each
reply it waits ``--delay`` seconds and notes whether the next line had already
arrived (a shim that does not wait for replies). Every line is recorded as one
JSON line in ``--record``, for the checker to judge.
"""

from __future__ import annotations

import argparse
import os
import select
import sys
import time
from typing import Any

import numpy as np

from briq import codec
from briq.chapters import THESIS as CHAPTERS
from briq.chapters import controller_params
from briq.protocol import (
    BAD_MESSAGE,
    ControllerState,
    Setup,
    decode_line,
    error_reply,
    handle,
    parse_message,
)

SCRIPTED_ERROR = "scripted error reply from check_shim's stand-in controller"


class _Input:
    """stdin as lines, with a look at whether more has arrived (no blocking)."""

    def __init__(self) -> None:
        self.buf, self.eof = b"", False

    def _read(self) -> None:
        chunk = os.read(0, 1 << 16)
        if chunk:
            self.buf += chunk
        else:
            self.eof = True

    def line(self) -> bytes | None:
        while b"\n" not in self.buf:
            if self.eof:
                return None
            self._read()
        out, self.buf = self.buf.split(b"\n", 1)
        return out.rstrip(b"\r")

    def more_arrived(self) -> bool:
        if self.buf:
            return True
        if not self.eof and select.select([0], [], [], 0.0)[0]:
            self._read()
        return bool(self.buf)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0] if __doc__ else None)
    ap.add_argument("--record", required=True)
    ap.add_argument("--arena", default="maze_ch4")
    ap.add_argument("--mode", default="ch4")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--error-at", type=int, default=0)
    ap.add_argument("--exit-after", type=int, default=0)
    ap.add_argument("--crash", action="store_true")
    ap.add_argument("--delay", type=float, default=0.02)
    args = ap.parse_args(argv)
    ch4_modes = CHAPTERS["ch4"].modes  # a scripted chapter-4 controller: one robot, reward_ch4
    if args.mode not in ch4_modes:
        ap.error(f"--mode: the stand-in runs {', '.join(ch4_modes)}, got {args.mode!r}")
    params = controller_params(args.mode, Setup(arena=args.arena), args.seed)
    state = ControllerState(params.chapter.init(params.config))
    rng = np.random.default_rng(args.seed)
    src = _Input()
    with open(args.record, "a", encoding="utf-8") as rec:

        def note(**event: Any) -> None:
            rec.write(codec.dumps(event) + "\n")
            rec.flush()

        n = 0
        while (raw := src.line()) is not None:
            n += 1
            if args.crash and n == args.exit_after:
                note(n=n, line=raw.hex(), crashed=True)
                return 1
            time.sleep(args.delay)
            early = src.more_arrived()
            if n == args.error_at:
                reply, refused = error_reply(n, SCRIPTED_ERROR), None
            else:
                try:
                    msg = parse_message(decode_line(raw), params.n_robots)
                    state, reply = handle(params, state, msg, rng)
                    refused = None
                except BAD_MESSAGE as exc:
                    reply, refused = error_reply(n, str(exc)), str(exc)
            note(n=n, line=raw.hex(), early=early, refused=refused, reply=reply["type"])
            try:
                sys.stdout.buffer.write(codec.dumps(reply).encode("utf-8") + b"\n")
                sys.stdout.buffer.flush()
            except BrokenPipeError:
                note(n=n, gone=True)
                return 0
            if n == args.exit_after:
                note(n=n, exited=True)
                return 0
        note(n=n, eof=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
