"""Reading lines from a stream: bounded, batched by read, the bytes ``readline`` gives."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

from briq.codec import MAX_LINE_BYTES


def iter_line_batches(
    stream: Any, limit: int = MAX_LINE_BYTES, chunk: int = 1 << 16
) -> Iterator[list[bytes]]:
    """The lines of a binary stream without their ``\n``/``\r\n``, in batches of what one
    read brought. An over-long line is cut to ``limit + 1`` bytes (so that it is
    reported) and the rest of it skipped; a last line without its newline comes as it
    is. These are the bytes ``readline`` gives (a test checks it against that).

    Each batch holds the complete lines of one ``read1`` (one system call on a pipe):
    a lock-step shim's single line is a batch of one; a stream's lines come hundreds
    at a time, so the caller can answer them with one write. Memory stays bounded
    by ``limit + chunk`` whatever comes in.
    """
    read = getattr(stream, "read1", None) or stream.read
    buf = b""
    skipping = False  # inside an over-long line already reported
    while True:
        data = read(chunk)
        if not data:
            if buf and not skipping:
                yield [buf]  # a last line without its newline keeps a trailing \r, as readline does
            return
        parts = data.split(b"\n")
        batch: list[bytes] = []
        if len(parts) == 1:
            if not skipping:
                buf += data
        else:
            if skipping:  # parts[0] is the rest of the over-long line
                skipping = False
                batch = parts[1:-1]
            else:
                parts[0] = buf + parts[0]
                batch = parts[:-1]
            buf = parts[-1]
            for i, p in enumerate(batch):
                if len(p) > limit:
                    batch[i] = p[: limit + 1]
                elif p.endswith(b"\r"):
                    batch[i] = p[:-1]
        if not skipping and len(buf) > limit:
            batch.append(buf[: limit + 1])
            buf = b""
            skipping = True
        if batch:
            yield batch


def iter_raw_lines(stream: Any, limit: int = MAX_LINE_BYTES) -> Iterator[bytes]:
    """The lines of :func:`iter_line_batches`, one at a time."""
    for batch in iter_line_batches(stream, limit):
        yield from batch


def _sizes(n: int) -> str:
    """``1048576 bytes (1 MiB)``: a limit as the messages say it."""
    for shift, unit in ((30, "GiB"), (20, "MiB")):
        if n >= 1 << shift and n % (1 << shift) == 0:
            return f"{n} bytes ({n >> shift} {unit})"
    return f"{n} bytes"


def too_large(limit: int, what: str) -> str:
    """The problem of a file over its size ``limit``, ``what`` naming the kind of file."""
    return f"larger than {_sizes(limit)}, the most briq reads of {what}"


def too_long(n: int) -> str:
    """The problem of line ``n`` over :data:`briq.codec.MAX_LINE_BYTES`."""
    return f"line {n} is longer than {_sizes(MAX_LINE_BYTES)}, the most briq reads in a line"
