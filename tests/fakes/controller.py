"""briq's own controller in a few lines, and broken variants of it: `python controller.py MODE`.

MODE good keeps every promise: each line goes through `briq.protocol.handle`, as in
`briq step` (its replies are whatever the shipped schema says they are). The other
modes each break one promise:

- silent: says nothing to a bad line;
- two-replies: answers every observation twice;
- invalid-reply: drops a field the schema requires from an observation's reply;
- nan-reply: writes NaN in an observation's reply;
- buffered: never flushes (its replies wait in a buffer for more input);
- exit-on-bad: stops at the first bad line, without a reply;
- stops-after-error: stops after its error reply to the first bad line;
- wrong-exit: exits 0 although lines were bad;
- refuses: answers every observation with an error;
- no-errors: answers a bad line with the last good reply.
"""

import json
import math
import sys

import numpy as np

import briq
from briq import protocol
from briq.chapters import controller_params

PARAMS = controller_params("ch4", seed=1)
CONFIG = PARAMS.config


def main(mode):
    state, rng = protocol.ControllerState(briq.init_learner(CONFIG)), np.random.default_rng(1)
    bad, last = False, None
    out = sys.stdout
    for n, raw in enumerate(sys.stdin.buffer, start=1):
        replies = []
        try:
            msg = protocol.parse_message(protocol.decode_line(raw.rstrip(b"\r\n")))
            state, reply = protocol.handle(PARAMS, state, msg, rng)
            last = reply
            observed = isinstance(msg, protocol.ObservationMsg)
            if mode == "refuses" and observed:
                reply = protocol.error_reply(n, "no")
            elif mode == "invalid-reply" and observed:
                reply = {k: v for k, v in reply.items() if k != "episode"}
            elif mode == "nan-reply" and observed:
                reply = {**reply, "episode": math.nan}
            replies = [reply, reply] if mode == "two-replies" and observed else [reply]
        except protocol.BAD_MESSAGE as exc:
            bad = True
            if mode == "exit-on-bad":
                return 65
            if mode == "no-errors" and last is not None:
                replies = [last]
            elif mode != "silent":
                replies = [protocol.error_reply(n, str(exc))]
        for r in replies:
            out.write(json.dumps(r) + "\n")
        if mode != "buffered":
            out.flush()
        if mode == "stops-after-error" and bad:
            return 65
    return 65 if bad and mode != "wrong-exit" else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
