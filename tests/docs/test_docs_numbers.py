"""The docs' numbers come out of the commands beside them (#27): benchmarks/docs_numbers.py
finds each claim, and this test reruns the cheap ones and the README's first steps in
order; `python benchmarks/docs_numbers.py --expensive` reruns the rest."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
_spec = importlib.util.spec_from_file_location(
    "docs_numbers", ROOT / "benchmarks" / "docs_numbers.py"
)
dn = importlib.util.module_from_spec(_spec)
sys.modules["docs_numbers"] = dn
_spec.loader.exec_module(dn)


@pytest.mark.parametrize(
    "claim, printed, ok",
    [
        (["b", "c"], ["a", "b", "c", "d"], True),
        (["b", "d"], ["a", "b", "c", "d"], False),  # not consecutive without a ...
        (["b", "...", "d"], ["a", "b", "c", "d"], True),
        (["d", "...", "b"], ["a", "b", "c", "d"], False),  # out of order
        (["b  "], ["b"], True),  # trailing blanks do not count
        (["B"], ["b"], False),
        (["3.6% (23/640)"], ["3.7% (24/640)"], False),
        ([], ["a"], False),  # an empty block claims nothing: it fails, never passes
        (["..."], ["a"], False),
    ],
)
def test_a_claim_holds_only_for_its_lines_in_order(claim, printed, ok):
    assert dn.holds(claim, printed) is ok


def test_a_block_with_a_wrong_number_fails_and_update_writes_what_is_printed(tmp_path, capsys):
    doc = tmp_path / "README.md"
    doc.write_text(
        "text\n<!-- docs-numbers: briq fuzzy reward_ch4 30 -40 -->\n```\n-0.5878\n```\nmore\n"
    )
    (tmp_path / "docs").mkdir()
    (tmp_path / "briq" / "data").mkdir(parents=True)
    (tmp_path / "briq" / "data" / "measured.toml").write_text("")
    claims = dn.all_claims(tmp_path)
    assert [(c.command, c.lines, c.expensive, c.line) for c in claims] == [
        ("briq fuzzy reward_ch4 30 -40", ("-0.5878",), False, 2)
    ]
    failed = dn.check(claims, tmp_path)
    assert [why for _, _, why in failed] == ["lines differ"]
    assert "FAIL" in capsys.readouterr().out
    dn.update(failed, tmp_path)
    assert doc.read_text() == (
        "text\n<!-- docs-numbers: briq fuzzy reward_ch4 30 -40 -->\n```\n"
        "-0.5878048780487803\n```\nmore\n"
    )
    assert dn.check(dn.all_claims(tmp_path), tmp_path) == []


def test_a_marker_without_its_block_is_refused(tmp_path):
    doc = tmp_path / "x.md"
    doc.write_text("<!-- docs-numbers: briq --version -->\nno block\n")
    with pytest.raises(SystemExit, match="must precede a ``` block"):
        list(dn.doc_claims(doc))


def test_the_docs_hold_claims_and_measured_toml_is_one_per_experiment():
    claims = dn.all_claims()
    assert sum(not c.expensive for c in claims) >= 1
    assert {c.entry for c in claims if c.entry} == {"ch4", "ch5"}
    assert all(c.command.split()[0] in ("briq", "python") for c in claims)


def test_every_cheap_claim_of_the_docs_holds():
    cheap = [c for c in dn.all_claims() if not c.expensive]
    assert dn.check(cheap) == []


def test_the_readme_s_briq_step_walk_runs_in_order_on_the_shipped_observations(tmp_path):
    """The README's `briq step` examples, in order, in a fresh folder: the second no
    longer meets the first's log, and both read the shipped examples/observations.jsonl."""
    steps = [c for c in dn.readme_commands() if "brain.json" in c]
    assert len(steps) == 3 and all("examples/observations.jsonl" in c for c in steps if "step" in c)
    assert dn.run_readme(steps, tmp_path, timeout=120) == []
    assert (tmp_path / "brain.json").is_file() and (tmp_path / "step.jsonl").is_file()
