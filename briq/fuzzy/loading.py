"""Loading rule bases by name or from a file, through the one loader (:mod:`briq.data`).

``load_rulebase(name)`` reads a rule base shipped in ``briq/data/rulebases``;
``load_rulebase(path)`` reads a user's file, chosen by its suffix: ``.toml`` and
``.json`` (the dict form of :mod:`briq.fuzzy.rulebase`), ``.fcl`` (IEC 61131-7) and
``.fll`` (fuzzylite). Every error names the file.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from briq.data import Kind, from_text, load
from briq.fuzzy.rulebase import RuleBase, RuleBaseError, rulebase_from_dict, text_of

SHIPPED = ("reward_ch4", "reward_ch5", "expertise_ch5")
"""Names of the rule bases that ship with briq."""


def _from_fcl(text: str, source: str) -> RuleBase:
    from briq.fuzzy.fcl import from_fcl  # imported on use: `briq step` starts faster without it

    return from_fcl(text, source=source)


def _from_fll(text: str, source: str) -> RuleBase:
    from briq.fuzzy.fll import from_fll

    return from_fll(text, source=source)


def _from_data(data: Any, source: str) -> RuleBase:
    return rulebase_from_dict(data, source=source)


def _error(source: str, problem: str) -> RuleBaseError:
    return RuleBaseError([problem], source)


RULEBASES: Kind[RuleBase] = Kind(
    "rule base",
    "briq.data.rulebases",
    SHIPPED,
    (".toml", ".json", ".fcl", ".fll"),
    _from_data,
    _error,
    texts=((".fcl", _from_fcl), (".fll", _from_fll)),
)
"""Rule bases as shipped-or-file data (:func:`briq.data.load`)."""


def parse_rulebase_text(text: str, fmt: str, source: str = "<text>") -> RuleBase:
    """Parse rule-base text in one of the formats ``toml``, ``json``, ``fcl``, ``fll``."""
    text_of(text)
    if not isinstance(fmt, str) or f".{fmt}" not in RULEBASES.suffixes:
        raise RuleBaseError([f"unknown format {fmt!r} (expected toml, json, fcl or fll)"], source)
    return from_text(RULEBASES, text, f".{fmt}", source)


def load_rulebase(name_or_path: str | Path) -> RuleBase:
    """A shipped rule base by name (see :data:`SHIPPED`) or a user's file by path.

    >>> load_rulebase("reward_ch4").output.name
    'reward'
    """
    return load(RULEBASES, name_or_path)


__all__ = ["RULEBASES", "SHIPPED", "load_rulebase", "parse_rulebase_text"]
