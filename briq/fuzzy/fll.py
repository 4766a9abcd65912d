"""FLL (the FuzzyLite Language of fuzzylite/pyfuzzylite): the subset briq represents.

Read and written: ``Engine``, ``InputVariable`` and one ``OutputVariable`` with
``range`` and terms ``Triangle a b c``, ``Trapezoid a b c d``, ``Ramp s e``
(``Ramp b a`` with b > a is an L-shoulder, ``Ramp a b`` an R-shoulder) and
``Discrete x y …`` (a point list); ``RuleBlock`` with ``conjunction: Minimum``,
``implication: Minimum``, ``activation: General``, output ``aggregation: Maximum``
and ``defuzzifier: Centroid [resolution]`` (briq integrates exactly; the
resolution is ignored on import and written as 10000). Rules
``if a is x and b is y then out is z``. Comments start with ``#``.

Refused with the line named: other terms, norms and defuzzifiers, ``or``, ``not``,
hedges, ``with`` weights, term heights, ``default: nan`` (briq never returns NaN:
give a number), ``lock-previous: true``, disabled components, several outputs.
``lock-range`` is accepted either way: briq always clamps inputs to the range.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from briq.fuzzy.rulebase import (
    Rule,
    RuleBase,
    RuleBaseError,
    Term,
    Variable,
    check,
    spec_of,
    text_of,
)

_RESOLUTION = 10000


class FllError(RuleBaseError):
    """FLL text briq cannot read; the message names the line and the construct."""


def _fmt(v: float) -> str:
    return repr(float(v))


def _term_fll(t: Term) -> str:
    p = t.params
    if t.shape == "triangle":
        return f"term: {t.name} Triangle {' '.join(map(_fmt, p))}"
    if t.shape == "trapezoid":
        return f"term: {t.name} Trapezoid {' '.join(map(_fmt, p))}"
    if t.shape == "lshoulder" and p[0] < p[1]:
        return f"term: {t.name} Ramp {_fmt(p[1])} {_fmt(p[0])}"
    if t.shape == "rshoulder" and p[0] < p[1]:
        return f"term: {t.name} Ramp {_fmt(p[0])} {_fmt(p[1])}"
    pts = " ".join(f"{_fmt(x)} {_fmt(y)}" for x, y in t.points())
    return f"term: {t.name} Discrete {pts}"


def to_fll(rb: RuleBase) -> str:
    """The rule base in FLL, readable by fuzzylite and pyfuzzylite (``Centroid 10000``)."""
    check(spec_of(rb))
    lines = [f"Engine: {rb.name}"]
    if rb.description:
        lines.append(f"  description: {rb.description}")
    for v in rb.inputs:
        lines += [
            f"InputVariable: {v.name}",
            "  enabled: true",
            f"  range: {_fmt(v.universe[0])} {_fmt(v.universe[1])}",
            "  lock-range: true",
            *(f"  {_term_fll(t)}" for t in v.terms),
        ]
    o = rb.output
    lines += [
        f"OutputVariable: {o.name}",
        "  enabled: true",
        f"  range: {_fmt(o.universe[0])} {_fmt(o.universe[1])}",
        "  lock-range: false",
        "  aggregation: Maximum",
        f"  defuzzifier: Centroid {_RESOLUTION}",
        f"  default: {_fmt(rb.default)}",
        "  lock-previous: false",
        *(f"  {_term_fll(t)}" for t in o.terms),
        "RuleBlock: rules",
        "  enabled: true",
        "  conjunction: Minimum",
        "  disjunction: none",
        "  implication: Minimum",
        "  activation: General",
    ]
    for r in rb.rules:
        cond = " and ".join(
            f"{v.name} is {t}"
            for v, t in zip(rb.inputs, r.antecedent, strict=True)
            if t is not None
        )
        lines.append(f"  rule: if {cond} then {o.name} is {r.consequent}")
    return "\n".join(lines) + "\n"


@dataclass
class _VarDraft:
    name: str
    line: int
    range: tuple[float, float] | None = None
    terms: list[Term] = field(default_factory=list)


class _Reader:
    def __init__(self, source: str) -> None:
        self.source = source

    def fail(self, line: int, msg: str) -> FllError:
        return FllError([f"line {line}: {msg}"], self.source)

    def number(self, line: int, text: str, what: str) -> float:
        try:
            v = float(text)
        except ValueError:
            raise self.fail(line, f"{what}: expected a number, got {text!r}") from None
        if v != v or v in (float("inf"), float("-inf")):
            raise self.fail(line, f"{what}: expected a finite number, got {text!r}")
        return v

    def term(self, line: int, value: str) -> Term:
        parts = value.split()
        if len(parts) < 2:
            raise self.fail(line, f"expected 'term: name Type parameters', got {value!r}")
        name, kind, raw = parts[0], parts[1], parts[2:]
        nums = [self.number(line, x, f"term {name!r}") for x in raw]
        need = {"Triangle": 3, "Trapezoid": 4, "Ramp": 2}
        if kind in need:
            if len(nums) == need[kind] + 1:
                if nums[-1] != 1.0:
                    raise self.fail(line, f"term {name!r}: a height other than 1 is not supported")
                nums = nums[:-1]
            if len(nums) != need[kind]:
                raise self.fail(
                    line, f"term {name!r}: {kind} expects {need[kind]} parameters, got {len(nums)}"
                )
            if kind == "Triangle":
                return Term(name, "triangle", tuple(nums))
            if kind == "Trapezoid":
                return Term(name, "trapezoid", tuple(nums))
            s, e = nums
            if s == e:
                raise self.fail(line, f"term {name!r}: Ramp with start == end is undefined")
            return Term(name, "rshoulder", (s, e)) if s < e else Term(name, "lshoulder", (e, s))
        if kind == "Discrete":
            if len(nums) < 2 or len(nums) % 2:
                raise self.fail(
                    line, f"term {name!r}: Discrete expects pairs x y, got {len(nums)} numbers"
                )
            return Term(name, "points", tuple(nums))
        raise self.fail(
            line,
            f"term {name!r}: term type {kind!r} is not supported (Triangle, Trapezoid, Ramp, Discrete)",
        )

    def rule(self, line: int, value: str) -> tuple[dict[str, str], str, str]:
        words = value.split()
        low = [w.lower() for w in words]
        for bad, what in (("or", "'or'"), ("not", "'not'"), ("with", "'with' (a rule weight)")):
            if bad in low:
                raise self.fail(line, f"rule {value!r}: {what} is not supported")
        if not low or low[0] != "if" or "then" not in low:
            raise self.fail(line, f"rule {value!r}: expected 'if ... then ...'")
        t = low.index("then")
        conds: dict[str, str] = {}
        ante = words[1:t]
        chunks: list[list[str]] = [[]]
        for w in ante:
            if w.lower() == "and":
                chunks.append([])
            else:
                chunks[-1].append(w)
        for c in chunks:
            if len(c) != 3 or c[1].lower() != "is":
                raise self.fail(
                    line,
                    f"rule {value!r}: expected 'variable is term', got {' '.join(c)!r} (hedges are not supported)",
                )
            if c[0] in conds:
                raise self.fail(line, f"rule {value!r}: variable {c[0]!r} appears twice")
            conds[c[0]] = c[2]
        cons = words[t + 1 :]
        if len(cons) != 3 or cons[1].lower() != "is":
            raise self.fail(line, f"rule {value!r}: expected one consequent 'output is term'")
        return conds, cons[0], cons[2]

    def read(self, text: str) -> RuleBase:
        name = ""
        description = ""
        section: str | None = None
        variables: list[_VarDraft] = []
        outputs: list[_VarDraft] = []
        rules: list[tuple[int, dict[str, str], str, str]] = []
        current: _VarDraft | None = None
        default: float | None = None
        for n, raw in enumerate(text.splitlines(), start=1):
            line = raw.split("#", 1)[0].strip()
            if not line:
                continue
            if ":" not in line:
                raise self.fail(n, f"expected 'key: value', got {line!r}")
            key, value = (s.strip() for s in line.split(":", 1))
            if key in ("Engine", "InputVariable", "OutputVariable", "RuleBlock"):
                section = key
                if key == "Engine":
                    name = value
                elif key in ("InputVariable", "OutputVariable"):
                    current = _VarDraft(value, n)
                    (variables if key == "InputVariable" else outputs).append(current)
                continue
            if section is None:
                raise self.fail(
                    n, f"{key!r} before any Engine, InputVariable, OutputVariable or RuleBlock"
                )
            if key == "description":
                if section == "Engine":
                    description = value
                continue
            if key == "enabled":
                if value != "true":
                    raise self.fail(
                        n, f"disabled components are not supported ({section} enabled: {value})"
                    )
                continue
            if section in ("InputVariable", "OutputVariable"):
                if current is None:  # unreachable: a variable section always sets it
                    raise self.fail(n, f"{key!r} outside a variable")
                if key == "range":
                    parts = value.split()
                    if len(parts) != 2:
                        raise self.fail(n, f"range: expected two numbers, got {value!r}")
                    current.range = (
                        self.number(n, parts[0], "range"),
                        self.number(n, parts[1], "range"),
                    )
                elif key == "lock-range":
                    pass
                elif key == "term":
                    current.terms.append(self.term(n, value))
                elif section == "OutputVariable" and key == "aggregation":
                    if value != "Maximum":
                        raise self.fail(n, f"aggregation: {value} is not supported (Maximum)")
                elif section == "OutputVariable" and key == "defuzzifier":
                    if value.split()[:1] != ["Centroid"]:
                        raise self.fail(n, f"defuzzifier: {value} is not supported (Centroid)")
                elif section == "OutputVariable" and key == "default":
                    if value.lower() in ("nan", "-nan"):
                        raise self.fail(
                            n,
                            "default: nan is not supported: give a number (briq never returns NaN)",
                        )
                    default = self.number(n, value, "default")
                elif section == "OutputVariable" and key == "lock-previous":
                    if value != "false":
                        raise self.fail(n, "lock-previous: true is not supported")
                else:
                    raise self.fail(n, f"{key!r} is not supported in {section}")
            else:  # RuleBlock
                allowed = {
                    "conjunction": ("Minimum", "none"),
                    "disjunction": ("Maximum", "none"),
                    "implication": ("Minimum",),
                    "activation": ("General", "none"),
                }
                if key in allowed:
                    if value not in allowed[key]:
                        raise self.fail(
                            n, f"{key}: {value} is not supported ({' or '.join(allowed[key])})"
                        )
                elif key == "rule":
                    rules.append((n, *self.rule(n, value)))
                else:
                    raise self.fail(n, f"{key!r} is not supported in RuleBlock")
        if len(outputs) != 1:
            raise FllError(
                [f"briq needs exactly one OutputVariable, got {len(outputs)}"], self.source
            )

        def var(d: _VarDraft) -> Variable:
            if d.range is None:
                raise self.fail(d.line, f"variable {d.name!r} has no range")
            return Variable(d.name, d.range, tuple(d.terms))

        ins = [var(v) for v in variables]
        out = var(outputs[0])
        names = [v.name for v in ins]
        problems = []
        rb_rules = []
        for n, conds, ov, ot in rules:
            for v in conds:
                if v not in names:
                    problems.append(f"line {n}: rule uses {v!r}, which is not an input variable")
            if ov != out.name:
                problems.append(
                    f"line {n}: rule concludes {ov!r}, which is not the output variable"
                )
            rb_rules.append(Rule(tuple(conds.get(v) for v in names), ot))
        if problems:
            raise FllError(problems, self.source)
        rb = RuleBase(
            name, tuple(ins), out, tuple(rb_rules), 0.0 if default is None else default, description
        )
        try:
            return check(rb, self.source)
        except RuleBaseError as exc:
            raise FllError(exc.problems, self.source) from None


def from_fll(text: str, source: str = "<fll>") -> RuleBase:
    """Parse FLL text into a validated :class:`RuleBase` (see the module docstring)."""
    return _Reader(source).read(text_of(text))
