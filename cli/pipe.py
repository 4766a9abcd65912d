"""A controller command over pipes, as an agent of the simulator's loop (``briq sim``)."""

from __future__ import annotations

import subprocess
from collections.abc import Sequence
from typing import Any

from briq import codec
from briq.protocol import Message, message_to_dict
from briq.sim import LoopError


class PipeAgent:
    """A controller started as a child process, spoken to one JSON line at a time.

    Its ``state`` is unused (the controller keeps its own); messages are encoded
    with :func:`briq.protocol.message_to_dict`, replies decoded strictly.
    """

    def __init__(self, argv: Sequence[str]) -> None:
        try:
            self.proc = subprocess.Popen(
                list(argv), stdin=subprocess.PIPE, stdout=subprocess.PIPE, bufsize=0
            )
        except OSError as exc:
            raise LoopError(f"cannot start {argv[0]!r}: {exc.strerror or exc}") from None
        self.argv = list(argv)

    def respond(self, state: None, message: Message) -> tuple[None, Any]:
        stdin, stdout = self.proc.stdin, self.proc.stdout
        if stdin is None or stdout is None:  # unreachable: Popen(PIPE) sets both
            raise LoopError("controller has no pipes")
        try:
            stdin.write(codec.dumps(message_to_dict(message)).encode("utf-8") + b"\n")
            stdin.flush()
        except BrokenPipeError:
            raise LoopError(
                f"controller {self.argv[0]!r} exited (code {self.proc.wait()})"
            ) from None
        line = stdout.readline()
        if not line:
            raise LoopError(
                f"controller {self.argv[0]!r} closed its output (code {self.proc.wait()})"
            )
        try:
            reply = codec.loads(line.rstrip(b"\r\n"))
        except codec.JsonError as exc:
            raise LoopError(
                f"controller replied with a line that is not JSON ({exc}): {line[:200]!r}"
            ) from None
        return None, reply  # the loop checks that it is an object

    def close(self) -> int:
        if self.proc.stdin is not None:
            self.proc.stdin.close()
        return self.proc.wait()
