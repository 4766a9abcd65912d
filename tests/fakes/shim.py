"""A small lock-step shim, and broken variants of it: `python shim.py MODE -- CONTROLLER...`.

MODE good keeps every promise: it sends observations of an insect walking left,
waits for each reply, reports an error reply on stderr and goes on, and exits 1
when the controller goes away. The other modes each break one promise:

- no-wait: writes each observation twice before reading;
- crash-on-error: raises (a traceback) on an error reply;
- hangs: when the controller goes away, waits for ever;
- exit-0: when the controller goes away, exits 0;
- invalid: its third observation is off the platform;
- short: sends two lines and ends.
"""

import json
import subprocess
import sys
import time


def main(mode, controller):
    proc = subprocess.Popen(controller, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    for n in range(1, 40):
        x = -5.0 if mode == "invalid" and n == 3 else 1500.0 - 10 * n
        msg = {
            "type": "observation",
            "t": float(n),
            "insect": {"x": x, "y": 1400.0, "heading": 180.0},
            "robots": [{"id": "r1", "x": 1600.0, "y": 1400.0}],
        }
        line = json.dumps(msg) + "\n"
        try:
            proc.stdin.write(line * (2 if mode == "no-wait" else 1))
            proc.stdin.flush()
        except BrokenPipeError:
            break
        reply = proc.stdout.readline()
        if mode == "no-wait":
            proc.stdout.readline()
        if not reply:
            break
        if json.loads(reply)["type"] == "error":
            if mode == "crash-on-error":
                raise RuntimeError("the controller refused a line")
            print("shim: refused", file=sys.stderr)
        if mode == "short" and n == 2:
            proc.stdin.close()
            return proc.wait()
    if mode == "hangs":
        time.sleep(3600)
    print("shim: the controller went away", file=sys.stderr)
    return 0 if mode == "exit-0" else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1], sys.argv[3:]))
