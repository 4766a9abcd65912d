"""`briq step` answers the committed transcripts byte for byte (fixed seed)."""

from pathlib import Path

import pytest
from click.testing import CliRunner

from briq.cli.main import cli

HERE = Path(__file__).parent / "transcripts"


@pytest.mark.parametrize("mode", ["ch4", "ch4-simple"])
def test_transcript(mode):
    inp = (HERE / f"{mode}.in.jsonl").read_bytes()
    expected = (HERE / f"{mode}.out.jsonl").read_bytes()
    r = CliRunner().invoke(
        cli,
        ["step", "--mode", mode, "--seed", "7", "--config", str(HERE / "config.toml")],
        input=inp,
        catch_exceptions=False,
    )
    assert r.exit_code == 0, r.stderr
    assert r.stderr == ""
    assert r.stdout_bytes == expected
    lines = expected.splitlines()
    assert len(lines) == len(inp.splitlines())
    assert b'"reason":"max_iterations"' in lines[13] and b'"ended_by":"shim"' in lines[-1]
