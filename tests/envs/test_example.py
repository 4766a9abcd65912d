"""examples/gym_agents.py runs and prints its table (the README shows it)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("gymnasium")

ROOT = Path(__file__).resolve().parents[2]


def test_gym_agents_example_prints_both_agents_side_by_side():
    r = subprocess.run(
        [sys.executable, str(ROOT / "examples" / "gym_agents.py"), "--episodes", "12", "--seed", "1"],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert lines[0] == "briq/Beetle-v0, seed 1: the fuzzy reward's return per episode"
    assert lines[1].split() == ["agent", "episodes", "successes", "iterations/ep", "return",
                                "first", "10", "last", "10"]  # fmt: skip
    assert lines[2].split()[:3] == ["briq", "learner", "12"]
    assert lines[3].split()[:2] == ["random", "12"]
    assert len(lines) == 4
