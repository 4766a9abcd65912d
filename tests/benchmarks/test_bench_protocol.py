"""benchmarks/bench_protocol.py (#22) runs end to end with a tiny stream: the table has its
shape and every mode's controller answered every line validly. No timing is asserted."""

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parents[2] / "benchmarks" / "bench_protocol.py"
TINY = ["--lines", "20", "--rounds", "2", "--warmup", "5", "--startup-runs", "1"]
ROWS = ["echo", "ch4", "ch4-simple", "ch5", "ch5-noshare", "ch6 contour", "ch6 other"]
VALID = {"hello", "actions", "search", "episode_end"}
NUMBER = r"-?\d+(\.\d+)?"


def run(*args):
    out = subprocess.run(
        [sys.executable, str(SCRIPT), *args], capture_output=True, text=True, timeout=300
    )
    assert out.returncode == 0, out.stderr
    return out.stdout


@pytest.fixture(scope="module")
def table():
    return run(*TINY, "--importtime").splitlines()


def test_table_has_a_row_per_mode_and_the_columns_of_the_issue(table):
    head = table.index(next(line for line in table if line.startswith("mode ")))
    assert table[head].split() == [
        "mode", "n", "median", "µs", "p90", "µs", "-", "echo", "µs", "x", "ch4", "net",
        "x", "ch4", "gross", "target", "met", "replies",
    ]  # fmt: skip
    rows = table[head + 1 : head + 1 + len(ROWS)]
    assert [re.split(r"\s{2,}", r.strip())[0] for r in rows] == ROWS
    for r in rows:
        cells = re.split(r"\s{2,}", r.strip())
        name, n, median, p90, net, xnet, xgross, target, met, replies = cells
        assert re.fullmatch(r"\d+", n) and int(n) > 0
        for v in (median, p90, net, xgross):
            assert re.fullmatch(NUMBER, v), (name, v)
        if name == "echo":
            assert (xnet, target, met, replies) == ("-", "-", "-", "-")
            continue
        assert re.fullmatch(NUMBER, xnet), (name, xnet)
        assert replies == "ok", r
        targeted = {"ch4": "<= 200 µs", "ch5": "<= 1.5 x ch4", "ch6 contour": "<= 2 x ch4"}
        assert target == targeted.get(name, "-")
        assert met in (("met", "MISSED") if name in targeted else ("-",))
    assert table[head + 1 + len(ROWS)] == ""  # no reply problem listed under the table


def test_startup_and_import_time_are_reported(table):
    at = table.index(next(line for line in table if line.startswith("start-up")))
    names = [re.split(r"\s{2,}", line.strip())[0] for line in table[at + 1 : at + 4]]
    assert names == [
        "python -c 'import numpy, click'", "briq --version", "briq step --mode ch4 (one hello)",
    ]  # fmt: skip
    at = table.index(next(line for line in table if "importtime" in line))
    imports = table[at + 2 :]
    assert len(imports) == 10
    assert all(re.match(r"\s*\d+\.\d ms\s+\d+\.\d ms\s+\S", line) for line in imports)


def test_json_every_mode_answered_every_line_with_a_valid_reply():
    res = json.loads(run(*TINY, "--json", "--modes", "ch4,ch5,ch6"))
    rows = {r["row"]: r for r in res["rows"]}
    assert set(rows) == {"echo", "ch4", "ch5", "ch6 contour", "ch6 other"}
    per_round = res["lines"] + res["warmup"]
    for name in ("ch4", "ch5", "ch6 contour"):
        r = rows[name]
        assert r["replies_ok"] is True and r["problems"] == [], r
        assert set(r["reply_types"]) <= VALID
        assert sum(r["reply_types"].values()) == per_round * res["rounds"]
        assert r["reply_types"]["hello"] == res["rounds"]
    assert rows["ch4"]["n"] == rows["ch5"]["n"] == res["lines"] * res["rounds"]
    assert rows["ch6 contour"]["n"] + rows["ch6 other"]["n"] == res["lines"] * res["rounds"]
    assert rows["ch6 contour"]["n"] > 0  # the stream reaches sightings with a contour
    assert set(res["startup"]) == {
        "python -c 'import numpy, click'", "briq --version", "briq step --mode ch4 (one hello)",
    }  # fmt: skip


def test_profile_prints_per_line_entries():
    out = run("--profile", "ch6", "--lines", "20", "--warmup", "5").splitlines()
    assert re.fullmatch(r"cProfile, mode ch6: [1-9]\d* lines profiled; µs per line", out[0])
    assert out[1].split() == ["cumulative", "own", "calls/line", "function"]
    assert len(out) > 3
    assert all(re.match(r"\s*\d+\.\d\s+\d+\.\d\s+\d+\.\d\s+\S", line) for line in out[2:])
