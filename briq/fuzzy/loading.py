"""Loading rule bases by name or from a file: the only module of ``briq`` that reads files.

``load_rulebase(name)`` reads a rule base shipped in ``briq/data/rulebases``;
``load_rulebase(path)`` reads a user's file, chosen by its suffix: ``.toml`` and
``.json`` (the dict form of :mod:`briq.fuzzy.rulebase`), ``.fcl`` (IEC 61131-7) and
``.fll`` (fuzzylite). Every error names the file.
"""

from __future__ import annotations

from functools import cache
from importlib import resources
from pathlib import Path

from briq.codec import JsonError, loads, loads_toml
from briq.fuzzy.rulebase import RuleBase, RuleBaseError, rulebase_from_dict

SHIPPED = ("reward_ch4", "reward_ch5", "expertise_ch5")
"""Names of the rule bases that ship with briq."""


def parse_rulebase_text(text: str, fmt: str, source: str = "<text>") -> RuleBase:
    """Parse rule-base text in one of the formats ``toml``, ``json``, ``fcl``, ``fll``."""
    if fmt == "fcl":
        from briq.fuzzy.fcl import (
            from_fcl,  # imported on use: `briq step` starts faster without the parsers
        )

        return from_fcl(text, source=source)
    if fmt == "fll":
        from briq.fuzzy.fll import from_fll

        return from_fll(text, source=source)
    if fmt == "toml":
        try:
            data = loads_toml(text)  # strict: no nan/inf, no int beyond a float (briq.codec)
        except JsonError as exc:
            raise RuleBaseError([str(exc)], source) from None
    elif fmt == "json":
        try:
            data = loads(text)  # strict: no NaN/Infinity, no duplicate keys (briq.codec)
        except JsonError as exc:
            raise RuleBaseError([str(exc)], source) from None
    else:
        raise RuleBaseError([f"unknown format {fmt!r} (expected toml, json, fcl or fll)"], source)
    return rulebase_from_dict(data, source=source)


@cache  # read-only package data: parsing it once is safe
def _shipped(name: str) -> RuleBase:
    text = resources.files("briq.data.rulebases").joinpath(f"{name}.toml").read_text("utf-8")
    return parse_rulebase_text(text, "toml", source=f"{name}.toml")


def load_rulebase(name_or_path: str | Path) -> RuleBase:
    """A shipped rule base by name (see :data:`SHIPPED`) or a user's file by path.

    >>> load_rulebase("reward_ch4").output.name
    'reward'
    """
    key = str(name_or_path)
    if key in SHIPPED:
        return _shipped(key)
    path = Path(name_or_path)
    fmt = path.suffix.lower().lstrip(".")
    if fmt not in ("toml", "json", "fcl", "fll"):
        raise RuleBaseError(
            [
                f"not a shipped rule base ({', '.join(SHIPPED)}) and not a .toml, .json, .fcl "
                "or .fll file"
            ],
            key,
        )
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise RuleBaseError([f"cannot read: {exc.strerror or exc}"], key) from None
    except UnicodeDecodeError as exc:
        raise RuleBaseError([f"not UTF-8 text: {exc}"], key) from None
    return parse_rulebase_text(text, fmt, source=key)


__all__ = ["SHIPPED", "load_rulebase", "parse_rulebase_text"]
