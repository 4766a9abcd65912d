"""Rule bases as data: frozen specs, validation, dict round trip.

A rule base is a Mamdani controller: input variables, one output variable, rules
``antecedent term per input → output term``, and the crisp value returned when no
rule fires (the *empty-output default*). Specs are frozen, hashable and
comparable; :func:`validate` lists every problem at once and
:func:`rulebase_from_dict` refuses a spec with problems, naming all of them.

The dict form (used by the TOML and JSON files, see ``docs/rulebase-format.md``)::

    {"name": "...", "default": 0.0, "description": "...",
     "inputs": [{"name": "dd", "universe": [-100, 100],
                 "terms": [{"name": "VB", "shape": "lshoulder", "params": [-50, -25]}, ...]}],
     "output": {...same as an input...},
     "rules": [["VB", "VB", "E"], ...]}      # one term per input, then the output term

An antecedent ``"-"`` (``None`` in a :class:`Rule`) means the input is not part of
the rule. Shapes: ``lshoulder`` (a, b), ``rshoulder`` (a, b), ``triangle``
(a, b, c), ``trapezoid`` (a, b, c, d) and ``points`` (x0, μ0, x1, μ1, …: piecewise
linear, constant beyond the first and last point, as in FCL).
"""

from __future__ import annotations

import itertools
import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from briq.codec import is_finite_number, show

SHAPES: dict[str, int] = {"lshoulder": 2, "rshoulder": 2, "triangle": 3, "trapezoid": 4}
"""Parameter count of each closed shape (``points`` takes an even number ≥ 2)."""

_TOP_KEYS = {"name", "description", "default", "reconstruction", "inputs", "output", "rules"}
_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
DONT_CARE = "-"


MAX_ABS = 1e100
"""Largest magnitude of a universe's ends and a term's breakpoints: the centroid's
closed forms take cubes of them, which stay far from float overflow."""

MIN_GAP = 1e-9
"""Two distinct breakpoints of a term lie at least this fraction of the universe's
width apart (equal ones make a vertical edge): a slope over a denormal width overflows."""

MAX_POINTS = 1000
"""Most (x, μ) points of a ``points`` term; compiling is linear in them."""

MAX_OVERLAP = 12
"""Most output terms that may be above 0 together anywhere on the output universe:
the exact centroid splits each overlap into its 2^k subsets at compile time
(12 compile in about a second; each one more doubles it)."""


def _support(term: Term) -> tuple[float, float]:
    """The hull of where the term is above 0 (±inf where it stays above 0 beyond an end)."""
    pts = term.points()
    pos = [i for i, (_, mu) in enumerate(pts) if mu > 0]
    if not pos:
        return (math.inf, -math.inf)
    lo = -math.inf if pos[0] == 0 else pts[pos[0] - 1][0]
    hi = math.inf if pos[-1] == len(pts) - 1 else pts[pos[-1] + 1][0]
    return lo, hi


def _max_overlap(terms: Sequence[Term], universe: tuple[float, float]) -> int:
    """How many of ``terms`` are above 0 together at most, on the open universe."""
    spans = [_support(t) for t in terms]
    cuts = sorted({universe[0], universe[1], *(x for s in spans for x in s if math.isfinite(x))})
    cuts = [x for x in cuts if universe[0] <= x <= universe[1]]
    most = 0
    for a, b in itertools.pairwise(cuts):
        m = 0.5 * (a + b)
        most = max(most, sum(lo < m < hi for lo, hi in spans))
    return most


def _min_width(u: tuple[float, float]) -> float:
    """The narrowest universe floats resolve: 1/MAX_ABS, and 1e-12 of its magnitude."""
    return max(1.0 / MAX_ABS, 1e-12 * max(abs(u[0]), abs(u[1])))


class RuleBaseError(ValueError):
    """A rule base spec, file or text is not valid; the message lists every problem."""

    def __init__(self, problems: Sequence[str], source: str = "") -> None:
        self.problems = tuple(problems)
        self.source = source
        head = f"{source}: " if source else ""
        if len(self.problems) == 1:
            super().__init__(head + self.problems[0])
        else:
            body = "\n".join(f"  - {p}" for p in self.problems)
            super().__init__(f"{head}{len(self.problems)} problems:\n{body}")


@dataclass(frozen=True, slots=True)
class Term:
    """A named linguistic term: a shape and its parameters (see module docstring)."""

    name: str
    shape: str
    params: tuple[float, ...]

    def points(self) -> tuple[tuple[float, float], ...]:
        """The term as an FCL point list (x, μ), constant beyond both ends.

        >>> Term("NM", "triangle", (-25.0, 0.0, 25.0)).points()
        ((-25.0, 0.0), (0.0, 1.0), (25.0, 0.0))
        """
        p = self.params
        if self.shape == "lshoulder":
            return ((p[0], 1.0), (p[1], 0.0))
        if self.shape == "rshoulder":
            return ((p[0], 0.0), (p[1], 1.0))
        if self.shape == "triangle":
            return ((p[0], 0.0), (p[1], 1.0), (p[2], 0.0))
        if self.shape == "trapezoid":
            return ((p[0], 0.0), (p[1], 1.0), (p[2], 1.0), (p[3], 0.0))
        if self.shape == "points":
            return tuple((p[i], p[i + 1]) for i in range(0, len(p), 2))
        raise RuleBaseError([f"term {self.name!r}: unknown shape {self.shape!r}"])


@dataclass(frozen=True, slots=True)
class Variable:
    """A linguistic variable: a universe [lo, hi] and its terms."""

    name: str
    universe: tuple[float, float]
    terms: tuple[Term, ...]

    def term_names(self) -> tuple[str, ...]:
        return tuple(t.name for t in self.terms)

    def term_index(self, name: str) -> int:
        for i, t in enumerate(self.terms):
            if t.name == name:
                return i
        raise KeyError(f"variable {self.name!r} has no term {name!r}")


@dataclass(frozen=True, slots=True)
class Rule:
    """``IF input_1 IS antecedent[0] AND … THEN output IS consequent``; None = not used."""

    antecedent: tuple[str | None, ...]
    consequent: str


@dataclass(frozen=True, slots=True)
class RuleBase:
    """A Mamdani rule base: AND = min, implication = min (clip), aggregation = max, COG."""

    name: str
    inputs: tuple[Variable, ...]
    output: Variable
    rules: tuple[Rule, ...]
    default: float
    description: str = ""


def _validate_term(where: str, term: Term, universe: tuple[float, float]) -> list[str]:
    problems: list[str] = []
    if not _NAME.match(term.name):
        problems.append(
            f"{where}: term name {term.name!r} is not an identifier ([A-Za-z_][A-Za-z0-9_]*)"
        )
    where = f"{where} term {term.name!r}"
    p = term.params
    if not all(is_finite_number(v) for v in p):
        return [*problems, f"{where}: parameters must be finite numbers, got {show(list(p))}"]
    if term.shape == "points" and len(p) > 2 * MAX_POINTS:
        return [*problems, f"{where}: at most {MAX_POINTS} points, got {len(p) // 2}"]
    if any(abs(v) > MAX_ABS for v in p):
        return [*problems, f"{where}: parameters must lie within ±{MAX_ABS:g}, got {show(list(p))}"]
    if term.shape in SHAPES:
        n = SHAPES[term.shape]
        if len(p) != n:
            return [*problems, f"{where}: {term.shape} expects {n} parameters, got {len(p)}: {p!r}"]
        xs = list(p)
    elif term.shape == "points":
        if len(p) < 2 or len(p) % 2:
            return [
                *problems,
                f"{where}: points expects pairs x, mu (at least one), got {len(p)} numbers",
            ]
        xs = list(p[0::2])
        mus = p[1::2]
        bad = [m for m in mus if not 0.0 <= m <= 1.0]
        if bad:
            problems.append(f"{where}: membership values must lie in [0, 1], got {bad[0]!r}")
    else:
        return [
            *problems,
            f"{where}: unknown shape {term.shape!r} (expected one of "
            f"{', '.join([*SHAPES, 'points'])})",
        ]
    if any(xs[i] > xs[i + 1] for i in range(len(xs) - 1)):
        problems.append(f"{where}: parameters must be in non-decreasing order, got {p!r}")
        return problems
    lo, hi = universe
    gap = MIN_GAP * (hi - lo)
    close = [(a, b) for a, b in itertools.pairwise(xs) if 0 < b - a < gap]
    if close:
        problems.append(
            f"{where}: breakpoints {close[0][0]!r} and {close[0][1]!r} are closer than "
            f"{MIN_GAP:g} of the universe's width (equal ones make a vertical edge)"
        )
    pts = term.points()
    # Support (where mu > 0) must meet the open universe, or the term never matters.
    left, right = pts[0][1] > 0, pts[-1][1] > 0
    inner = [
        (pts[i][0], pts[i + 1][0])
        for i in range(len(pts) - 1)
        if pts[i][1] > 0 or pts[i + 1][1] > 0
    ]
    meets = (left and pts[0][0] > lo) or (right and pts[-1][0] < hi)
    meets = meets or any(x0 < hi and x1 > lo for x0, x1 in inner)
    if not meets:
        problems.append(f"{where}: is zero everywhere on the universe [{lo!r}, {hi!r}]")
    return problems


def _validate_variable(where: str, var: Variable) -> list[str]:
    problems: list[str] = []
    if not _NAME.match(var.name):
        problems.append(f"{where}: name {var.name!r} is not an identifier ([A-Za-z_][A-Za-z0-9_]*)")
    where = f"{where} {var.name!r}"
    u = var.universe
    if len(u) != 2 or not all(is_finite_number(v) for v in u) or not u[0] < u[1]:
        return [
            *problems,
            f"{where}: universe must be two finite numbers lo < hi, got {show(list(u))}",
        ]
    if not (u[0] >= -MAX_ABS and u[1] <= MAX_ABS and u[1] - u[0] >= _min_width(u)):
        return [
            *problems,
            f"{where}: universe must lie within ±{MAX_ABS:g} and be wider than 1/{MAX_ABS:g} "
            f"and than 1e-12 of its magnitude, got {show(list(u))}",
        ]
    if not var.terms:
        problems.append(f"{where}: has no terms")
    seen: set[str] = set()
    for t in var.terms:
        if t.name in seen:
            problems.append(f"{where}: duplicate term name {t.name!r}")
        seen.add(t.name)
        problems.extend(_validate_term(where, t, u))
    return problems


def spec_of(rb: object, name: str = "rb") -> RuleBase:
    """``rb`` itself when it is a :class:`RuleBase`, else a :class:`RuleBaseError` naming it."""
    if not isinstance(rb, RuleBase):
        raise RuleBaseError([f"{name} must be a RuleBase, got {type(rb).__name__} {show(rb)}"])
    return rb


def text_of(text: object, name: str = "text") -> str:
    """``text`` itself when it is a str, else a :class:`RuleBaseError` naming it."""
    if not isinstance(text, str):
        raise RuleBaseError([f"{name} must be a str, got {type(text).__name__} {show(text)}"])
    return text


def validate(rb: RuleBase) -> list[str]:
    """Every problem of a rule base spec, as messages; an empty list means valid."""
    spec_of(rb)
    problems: list[str] = []
    if not rb.inputs:
        problems.append("rule base has no input variables")
    names: set[str] = set()
    for i, v in enumerate(rb.inputs):
        problems.extend(_validate_variable(f"input {i}", v))
        if v.name in names:
            problems.append(f"duplicate variable name {v.name!r}")
        names.add(v.name)
    problems.extend(_validate_variable("output", rb.output))
    if not problems and _max_overlap(rb.output.terms, rb.output.universe) > MAX_OVERLAP:
        problems.append(
            f"output {rb.output.name!r}: more than {MAX_OVERLAP} terms overlap "
            f"({_max_overlap(rb.output.terms, rb.output.universe)} are above 0 together somewhere); "
            "the exact centroid's compile time doubles with each"
        )
    if rb.output.name in names:
        problems.append(f"duplicate variable name {rb.output.name!r}")
    if not is_finite_number(rb.default):
        problems.append(f"default must be a finite number, got {rb.default!r}")
    if not rb.rules:
        problems.append("rule base has no rules")
    out_terms = set(rb.output.term_names())
    for k, r in enumerate(rb.rules, start=1):
        if len(r.antecedent) != len(rb.inputs):
            problems.append(
                f"rule {k}: has {len(r.antecedent)} antecedent terms but the rule base has "
                f"{len(rb.inputs)} inputs"
            )
            continue
        if all(t is None for t in r.antecedent):
            problems.append(f"rule {k}: uses no input")
        for v, t in zip(rb.inputs, r.antecedent, strict=True):
            if t is not None and t not in v.term_names():
                problems.append(
                    f"rule {k}: input {v.name!r} has no term {t!r} "
                    f"(expected one of {', '.join(v.term_names())})"
                )
        if r.consequent not in out_terms:
            problems.append(
                f"rule {k}: output {rb.output.name!r} has no term {r.consequent!r} "
                f"(expected one of {', '.join(rb.output.term_names())})"
            )
    return problems


def check(rb: RuleBase, source: str = "") -> RuleBase:
    """Return ``rb`` unchanged if valid, else raise :class:`RuleBaseError` listing all problems."""
    problems = validate(rb)
    if problems:
        raise RuleBaseError(problems, source or f"rule base {rb.name!r}")
    return rb


# ---------------------------------------------------------------------------- dict form


def _num(where: str, v: Any, problems: list[str]) -> float:
    if not is_finite_number(v):
        problems.append(f"{where}: expected a finite number, got {show(v)}")
        return math.nan
    return float(v)


def _get(where: str, d: Mapping[str, Any], key: str, kind: type, problems: list[str]) -> Any:
    if key not in d:
        problems.append(f"{where}: missing field {key!r}")
        return None
    v = d[key]
    if not isinstance(v, kind):
        problems.append(
            f"{where}.{key}: expected {kind.__name__}, got {type(v).__name__} {show(v)}"
        )
        return None
    return v


def _unknown_keys(where: str, d: Mapping[str, Any], allowed: set[str], problems: list[str]) -> None:
    for k in d:
        if k not in allowed:
            problems.append(f"{where}: unknown field {k!r} (expected {', '.join(sorted(allowed))})")


def _variable_from_dict(where: str, d: Any, problems: list[str]) -> Variable | None:
    if not isinstance(d, Mapping):
        problems.append(f"{where}: expected a table/object, got {d!r}")
        return None
    _unknown_keys(where, d, {"name", "universe", "terms"}, problems)
    name = _get(where, d, "name", str, problems)
    where = f"{where} {name!r}" if name else where
    uni = _get(where, d, "universe", list, problems)
    terms_raw = _get(where, d, "terms", list, problems)
    universe: tuple[float, float] = (math.nan, math.nan)
    if uni is not None:
        if len(uni) != 2:
            problems.append(f"{where}.universe: expected [lo, hi], got {uni!r}")
        else:
            universe = (
                _num(f"{where}.universe", uni[0], problems),
                _num(f"{where}.universe", uni[1], problems),
            )
    terms: list[Term] = []
    for j, t in enumerate(terms_raw or []):
        tw = f"{where}.terms[{j}]"
        if not isinstance(t, Mapping):
            problems.append(f"{tw}: expected a table/object, got {t!r}")
            continue
        _unknown_keys(tw, t, {"name", "shape", "params"}, problems)
        tname = _get(tw, t, "name", str, problems)
        shape = _get(tw, t, "shape", str, problems)
        params = _get(tw, t, "params", list, problems)
        if tname is None or shape is None or params is None:
            continue
        terms.append(Term(tname, shape, tuple(_num(f"{tw}.params", v, problems) for v in params)))
    if name is None or uni is None or terms_raw is None:
        return None
    return Variable(name, universe, tuple(terms))


def rulebase_from_dict(d: Mapping[str, Any], source: str = "") -> RuleBase:
    """Build and validate a rule base from its dict form; every problem is reported at once."""
    problems: list[str] = []
    if not isinstance(d, Mapping):
        raise RuleBaseError([f"expected a table/object at the top, got {type(d).__name__}"], source)
    _unknown_keys("rule base", d, _TOP_KEYS, problems)
    if not isinstance(d.get("reconstruction", False), bool):
        problems.append(f"reconstruction: expected true or false, got {d['reconstruction']!r}")
    name = _get("rule base", d, "name", str, problems) or ""
    default = _num("default", d.get("default", 0.0), problems)
    description = d.get("description", "")
    if not isinstance(description, str):
        problems.append(f"description: expected a string, got {description!r}")
        description = ""
    ins_raw = _get("rule base", d, "inputs", list, problems) or []
    inputs = [_variable_from_dict(f"inputs[{i}]", v, problems) for i, v in enumerate(ins_raw)]
    output = _variable_from_dict("output", d.get("output"), problems)
    rules: list[Rule] = []
    for k, r in enumerate(_get("rule base", d, "rules", list, problems) or [], start=1):
        if not (isinstance(r, list) and len(r) >= 2 and all(isinstance(x, str) for x in r)):
            problems.append(f"rule {k}: expected a list of term names [in_1, ..., out], got {r!r}")
            continue
        ante = tuple(None if x == DONT_CARE else x for x in r[:-1])
        rules.append(Rule(ante, r[-1]))
    if problems or output is None or any(v is None for v in inputs):
        raise RuleBaseError(problems or ["incomplete rule base"], source)
    rb = RuleBase(
        name=name,
        inputs=tuple(v for v in inputs if v is not None),
        output=output,
        rules=tuple(rules),
        default=default,
        description=description,
    )
    return check(rb, source)


def _variable_to_dict(v: Variable) -> dict[str, Any]:
    return {
        "name": v.name,
        "universe": list(v.universe),
        "terms": [{"name": t.name, "shape": t.shape, "params": list(t.params)} for t in v.terms],
    }


def rulebase_to_dict(rb: RuleBase) -> dict[str, Any]:
    """The JSON-ready dict form; ``rulebase_from_dict(rulebase_to_dict(rb)) == rb``."""
    spec_of(rb)
    return {
        "name": rb.name,
        "description": rb.description,
        "default": rb.default,
        "inputs": [_variable_to_dict(v) for v in rb.inputs],
        "output": _variable_to_dict(rb.output),
        "rules": [
            [DONT_CARE if t is None else t for t in r.antecedent] + [r.consequent] for r in rb.rules
        ],
    }
