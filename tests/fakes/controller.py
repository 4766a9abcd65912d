"""A small controller of the protocol, and broken variants of it: `python controller.py MODE`.

MODE good keeps every promise (briq's parser decides what is bad; its policy sprays
at the insect). The other modes each break one promise:

- silent: says nothing to a bad line;
- two-replies: answers every observation twice;
- invalid-reply: an actions reply without its "actions";
- buffered: never flushes (its replies wait in a buffer for more input);
- exit-on-bad: stops at the first bad line, without a reply;
- stops-after-error: stops after its error reply to the first bad line;
- wrong-exit: exits 0 although lines were bad;
- refuses: answers every observation with an error;
- no-errors: answers a bad line with an (empty) actions reply;
- nan-reply: writes NaN as an observation's reward.
"""

import json
import math
import sys

from briq import check_observation, load_arena, protocol

ARENA = load_arena("maze_ch4")


def reply_to(n, raw):
    msg = protocol.parse_message(protocol.decode_line(raw))
    if isinstance(msg, protocol.Hello):
        return {
            "type": "hello",
            "briq": "fake",
            "protocol": 1,
            "mode": "ch4",
            "episodes": 0,
            "arena": {},
        }
    if isinstance(msg, protocol.EpisodeEnd):
        return {
            "type": "episode_end",
            "result": msg.result,
            "episode": 0,
            "iterations": 0,
            "ended_by": "shim",
        }
    check_observation(msg.observation, None, ARENA.size_mm)
    x, y, _ = msg.observation.insect
    action = {
        "robot": msg.robot_ids[0],
        "action": 0,
        "target": {"x": x, "y": y},
        "spray": True,
        "state": 0,
        "explored": False,
        "reward": None,
        "dd": None,
        "de": None,
    }
    return {"type": "actions", "episode": 0, "iteration": n, "area": 1, "actions": [action]}


def main(mode):
    bad = False
    out = sys.stdout
    for n, raw in enumerate(sys.stdin.buffer, start=1):
        replies = []
        try:
            reply = reply_to(n, raw.rstrip(b"\r\n"))
            if mode == "refuses" and reply["type"] == "actions":
                reply = {"type": "error", "line": n, "error": "no"}
            replies.append(reply)
            if mode == "two-replies" and reply["type"] == "actions":
                replies.append(reply)
            if mode == "invalid-reply" and reply["type"] == "actions":
                del reply["actions"]
        except ValueError as exc:
            bad = True
            if mode == "exit-on-bad":
                return 65
            if mode == "no-errors":
                replies.append(
                    {"type": "actions", "episode": 0, "iteration": n, "area": 1, "actions": []}
                )
            elif mode != "silent":
                replies.append({"type": "error", "line": n, "error": str(exc)})
        for r in replies:
            if mode == "nan-reply" and r["type"] == "actions":
                r["actions"][0]["reward"] = math.nan
            out.write(json.dumps(r) + "\n")
        if mode != "buffered":
            out.flush()
        if mode == "stops-after-error" and bad:
            return 65
    return 65 if bad and mode != "wrong-exit" else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
