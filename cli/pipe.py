"""A controller command over pipes, as an agent of the simulator's loop (``briq sim``)."""

from __future__ import annotations

import contextlib
import os
import selectors
import subprocess
import time
from collections.abc import Sequence
from typing import Any

from briq import codec
from briq.cli.files import SetupError
from briq.protocol import Chapter, ProtocolError, message_to_dict, parse_reply
from briq.protocol.messages import MAX_LINE_BYTES
from briq.sim import LoopError


class ControllerError(LoopError):
    """The controller answered what the protocol does not allow, or nothing in time:
    bad input from outside briq (exit 65), not a bug of briq's."""


class PipeAgent:
    """A controller started as a child process, spoken to one JSON line at a time.

    Its ``state`` is unused (the controller keeps its own). Once :meth:`speaks` named the
    controller's chapter (after its ``hello``), messages are encoded and every reply read
    strictly as the chapter says (:meth:`briq.protocol.Chapter.encode`,
    :meth:`~briq.protocol.Chapter.check_reply`); before, as every mode's ``hello`` and
    its reply are (:func:`briq.protocol.message_to_dict`, :func:`briq.protocol.parse_reply`).
    A reply that takes longer than ``timeout_s`` ends the run.
    """

    def __init__(
        self,
        argv: Sequence[str],
        timeout_s: float = 30.0,
    ) -> None:
        try:
            self.proc = subprocess.Popen(
                list(argv), stdin=subprocess.PIPE, stdout=subprocess.PIPE, bufsize=0
            )
        except OSError as exc:
            # A command that cannot start is a usage error of the command line (exit 2).
            raise SetupError(f"cannot start {argv[0]!r}: {exc.strerror or exc}") from None
        self.argv = list(argv)
        self.timeout_s = timeout_s
        self.lines = 0  # the lines sent so far (each gets one reply)
        self.chapter: Chapter | None = None
        self.config: Any = None
        self._buf = b""
        self.hung = False  # it missed a reply's deadline: closing it does not wait

    def speaks(self, chapter: Chapter, config: Any) -> None:
        """From now on, speak ``chapter``'s messages and read its replies (under ``config``)."""
        self.chapter, self.config = chapter, config

    def chapter_reply(self, obj: Any) -> dict[str, Any]:
        """A reply read as the controller's chapter reads it (:meth:`speaks`)."""
        assert self.chapter is not None
        return self.chapter.check_reply(self.config, obj)

    def _encode(self, message: Any) -> dict[str, Any]:
        if self.chapter is None:
            return message_to_dict(message)
        return self.chapter.encode(self.config, message)

    def _readline(self) -> bytes:
        """One line of the controller's output (b"" at its end), or ControllerError after
        ``timeout_s`` without one."""
        stdout = self.proc.stdout
        if stdout is None:  # unreachable: Popen(PIPE) sets it
            raise LoopError("controller has no pipes")
        deadline = time.monotonic() + self.timeout_s
        with selectors.DefaultSelector() as sel:
            sel.register(stdout, selectors.EVENT_READ)
            while b"\n" not in self._buf:
                left = deadline - time.monotonic()
                if left <= 0 or not sel.select(left):
                    self.hung = True
                    raise ControllerError(
                        f"controller {self.argv[0]!r} sent no reply within {self.timeout_s:g} s "
                        "(--reply-timeout)"
                    )
                data = os.read(stdout.fileno(), 1 << 16)
                if not data:
                    line, self._buf = self._buf, b""
                    return line
                self._buf += data
                if len(self._buf) > MAX_LINE_BYTES and b"\n" not in self._buf:
                    raise ControllerError(
                        f"controller {self.argv[0]!r} sent a line longer than {MAX_LINE_BYTES} bytes"
                    )
        line, _, self._buf = self._buf.partition(b"\n")
        return line + b"\n"

    def respond(self, state: None, message: Any) -> tuple[None, Any]:
        stdin = self.proc.stdin
        if stdin is None:  # unreachable: Popen(PIPE) sets it
            raise LoopError("controller has no pipes")
        self.lines += 1
        try:
            stdin.write(codec.dumps(self._encode(message)).encode("utf-8") + b"\n")
            stdin.flush()
        except BrokenPipeError:
            raise ControllerError(
                f"controller {self.argv[0]!r} exited (code {self.proc.wait()})"
            ) from None
        line = self._readline()
        if not line:
            raise ControllerError(
                f"controller {self.argv[0]!r} closed its output (code {self.proc.wait()})"
            )
        try:
            obj = codec.loads(line.rstrip(b"\r\n"))
            check = parse_reply if self.chapter is None else self.chapter_reply
            reply = check(obj)
        except codec.JsonError as exc:
            raise ControllerError(
                f"controller replied with a line that is not JSON ({exc}): {line[:200]!r}"
            ) from None
        except ProtocolError as exc:
            raise ControllerError(
                f"controller's reply to {self._encode(message)['type']} is not valid: {exc}"
            ) from None
        return None, reply

    def close(self) -> int:
        """Close its input and wait for it (killed if it does not end within the timeout,
        or at once if it already missed one)."""
        if self.proc.stdin is not None:
            with contextlib.suppress(OSError):
                self.proc.stdin.close()
        try:
            return self.proc.wait(timeout=0.0 if self.hung else self.timeout_s)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            return self.proc.wait()
