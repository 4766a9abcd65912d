"""A child process over real pipes, read and written with timeouts (no call can hang)."""

from __future__ import annotations

import contextlib
import os
import select
import signal
import subprocess
import tempfile
import time
from collections.abc import Sequence


class Child:
    """A command with stdin and stdout as pipes (bytes) and stderr kept in a file.

    ``PYTHONUNBUFFERED`` is removed from the child's environment, so that a Python
    controller that forgets to flush is caught, as it would be by a real shim.
    """

    def __init__(self, argv: Sequence[str], env: dict[str, str] | None = None) -> None:
        base = dict(os.environ if env is None else env)
        base.pop("PYTHONUNBUFFERED", None)
        self.argv = list(argv)
        self._err = tempfile.TemporaryFile()  # noqa: SIM115 - closed by kill()
        self.proc = subprocess.Popen(  # a session of its own: kill() stops what it started too
            self.argv,
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=self._err,
            env=base,
            start_new_session=True,
        )
        if self.proc.stdin is None or self.proc.stdout is None:  # never: both are PIPE
            raise RuntimeError("Popen gave no pipes")
        self._in = self.proc.stdin.fileno()
        self._out = self.proc.stdout.fileno()
        os.set_blocking(self._in, False)
        self._buf = b""
        self.eof = False

    def write(self, data: bytes, timeout_s: float) -> bool:
        """Write all of ``data``; False if the child stopped reading (closed its stdin or did
        not take the bytes within ``timeout_s``)."""
        end = time.monotonic() + timeout_s
        view = memoryview(data)
        while view:
            left = end - time.monotonic()
            if left <= 0:
                return False
            _, ready, _ = select.select([], [self._in], [], left)
            if not ready:
                continue
            try:
                n = os.write(self._in, view)
            except BlockingIOError:
                continue
            except (BrokenPipeError, OSError):
                return False
            view = view[n:]
        return True

    def pending(self, timeout_s: float = 0.0) -> bool:
        """Bytes of output here (read, waiting in the pipe, or coming within ``timeout_s``)."""
        return bool(self._buf) or self._fill(timeout_s)

    def _fill(self, timeout_s: float) -> bool:
        """Read what the pipe has within ``timeout_s``; True if any bytes came."""
        if self.eof:
            return False
        ready, _, _ = select.select([self._out], [], [], max(timeout_s, 0.0))
        if not ready:
            return False
        chunk = os.read(self._out, 1 << 16)
        if not chunk:
            self.eof = True
            return False
        self._buf += chunk
        return True

    def read_line(self, timeout_s: float) -> bytes | None:
        """The next output line (without its newline), or None: no whole line within
        ``timeout_s`` (see :attr:`eof` for the end of output) ."""
        end = time.monotonic() + timeout_s
        while b"\n" not in self._buf:
            left = end - time.monotonic()
            if left <= 0 or self.eof:
                return None
            self._fill(left)
        line, self._buf = self._buf.split(b"\n", 1)
        return line

    def partial(self) -> bytes:
        """Output that came without a newline after it (so far)."""
        return self._buf

    def close_stdin(self) -> None:
        stdin = self.proc.stdin
        if stdin is not None and not stdin.closed:
            with contextlib.suppress(OSError):
                stdin.close()

    def wait(self, timeout_s: float) -> int | None:
        """The exit code, or None if the child is still running after ``timeout_s``."""
        try:
            return self.proc.wait(timeout_s)
        except subprocess.TimeoutExpired:
            return None

    def drain(self, timeout_s: float) -> list[bytes]:
        """Every further output line until end of output or ``timeout_s``."""
        end = time.monotonic() + timeout_s
        lines: list[bytes] = []
        while True:
            line = self.read_line(max(end - time.monotonic(), 0.0))
            if line is None:
                return lines
            lines.append(line)

    def stderr_tail(self, n_chars: int = 600) -> str:
        """The end of what the child wrote on stderr so far."""
        self._err.flush()
        self._err.seek(0)
        text = self._err.read().decode("utf-8", "replace").strip()
        return text[-n_chars:]

    def kill(self) -> None:
        """Stop the child if it still runs, and free the pipes."""
        if self.proc.poll() is None:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(self.proc.pid, signal.SIGKILL)
            self.proc.wait()
        self.close_stdin()
        if self.proc.stdout is not None:
            self.proc.stdout.close()
        self._err.close()
