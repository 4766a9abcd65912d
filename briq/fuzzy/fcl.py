"""FCL (IEC 61131-7 Fuzzy Control Language): the subset briq can represent, both ways.

Read: ``FUNCTION_BLOCK``, ``VAR_INPUT``/``VAR_OUTPUT`` (type ``REAL``),
``FUZZIFY``/``DEFUZZIFY`` with ``TERM name := (x, μ) (x, μ) …;`` point lists (the
standard: piecewise linear, constant beyond the first and last point) or the
jFuzzyLogic dialect ``trian a b c`` / ``trape a b c d``; ``RANGE := (lo .. hi);``
(without it the universe spans the terms' points), ``METHOD : COG;``,
``DEFAULT := v;``, ``ACCU : MAX;`` (in ``DEFUZZIFY`` or ``RULEBLOCK``),
``RULEBLOCK`` with ``AND : MIN;``, ``ACT : MIN;``, ``OR : MAX;`` (declared only),
``RULE n : IF a IS x AND b IS y THEN out IS z;`` and comments ``(* … *)`` and
``// …``. Several rule blocks are concatenated.

Refused, with the line and the construct named (never silently dropped): other
methods and operators, ``OR``/``NOT``/parentheses in rules, ``WITH`` weights,
hedges, singletons and other term shapes, ``DEFAULT := NC``, more than one output.

Write: :func:`to_fcl` writes every term as a standard point list, so any FCL tool
reads it; ``from_fcl(to_fcl(rb))`` evaluates exactly as ``rb``.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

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

_TOKEN = re.compile(
    r"(?P<num>[+-]?(?:\d+(?:\.\d+)?|\.\d+)(?:[eE][+-]?\d+)?)"
    r"|(?P<id>[A-Za-z_][A-Za-z0-9_]*)"
    r"|(?P<op>:=|\.\.|[():;,])"
    r"|(?P<ws>\s+)"
    r"|(?P<bad>.)",
    re.S,
)


class FclError(RuleBaseError):
    """FCL text briq cannot read; the message names the line and the construct."""


@dataclass(frozen=True, slots=True)
class _Tok:
    kind: str
    text: str
    line: int


def _strip_comments(text: str, source: str) -> str:
    out, i, n = [], 0, len(text)
    while i < n:
        if text.startswith("(*", i):
            j = text.find("*)", i + 2)
            if j < 0:
                line = text.count("\n", 0, i) + 1
                raise FclError([f"line {line}: comment '(*' is never closed"], source)
            out.append(re.sub(r"[^\n]", " ", text[i : j + 2]))
            i = j + 2
        elif text.startswith("//", i):
            j = text.find("\n", i)
            j = n if j < 0 else j
            out.append(" " * (j - i))
            i = j
        else:
            out.append(text[i])
            i += 1
    return "".join(out)


def _tokens(text: str, source: str) -> list[_Tok]:
    toks, line = [], 1
    for m in _TOKEN.finditer(_strip_comments(text, source)):
        kind = m.lastgroup or "bad"
        s = m.group()
        if kind == "bad":
            raise FclError([f"line {line}: unexpected character {s!r}"], source)
        if kind != "ws":
            toks.append(_Tok(kind, s, line))
        line += s.count("\n")
    return toks


class _Parser:
    def __init__(self, text: str, source: str) -> None:
        self.source = source
        self.toks = _tokens(text, source)
        self.i = 0

    # -- token helpers
    def fail(self, msg: str, tok: _Tok | None = None) -> FclError:
        tok = tok or self.peek()
        line = tok.line if tok else (self.toks[-1].line if self.toks else 1)
        return FclError([f"line {line}: {msg}"], self.source)

    def peek(self, k: int = 0) -> _Tok | None:
        j = self.i + k
        return self.toks[j] if j < len(self.toks) else None

    def next(self, what: str) -> _Tok:
        tok = self.peek()
        if tok is None:
            raise self.fail(f"expected {what}, got the end of the text")
        self.i += 1
        return tok

    def at(self, text: str) -> bool:
        tok = self.peek()
        return tok is not None and tok.text == text

    def at_ident(self) -> bool:
        tok = self.peek()
        return tok is not None and tok.kind == "id"

    def is_kw(self, *words: str) -> bool:
        tok = self.peek()
        return tok is not None and tok.kind == "id" and tok.text.upper() in words

    def expect_kw(self, word: str) -> _Tok:
        tok = self.next(word)
        if tok.kind != "id" or tok.text.upper() != word:
            raise self.fail(f"expected {word}, got {tok.text!r}", tok)
        return tok

    def expect_op(self, op: str) -> _Tok:
        tok = self.next(repr(op))
        if tok.text != op:
            raise self.fail(f"expected {op!r}, got {tok.text!r}", tok)
        return tok

    def ident(self, what: str) -> str:
        tok = self.next(what)
        if tok.kind != "id":
            raise self.fail(f"expected {what}, got {tok.text!r}", tok)
        return tok.text

    def number(self, what: str) -> float:
        tok = self.next(what)
        if tok.kind != "num":
            raise self.fail(f"expected {what} (a number), got {tok.text!r}", tok)
        return float(tok.text)

    # -- grammar
    def parse(self) -> RuleBase:
        self.expect_kw("FUNCTION_BLOCK")
        name = ""
        if self.at_ident() and not self.is_kw(*_SECTIONS):
            name = self.next("name").text
        inputs: list[str] = []
        outputs: list[tuple[str, int]] = []
        fuzz: dict[str, tuple[tuple[float, float] | None, list[Term], int]] = {}
        defuzz: dict[str, tuple[tuple[float, float] | None, list[Term], float, int]] = {}
        rules: list[tuple[dict[str, str], str, str, int]] = []
        while not self.is_kw("END_FUNCTION_BLOCK"):
            tok = self.next("a section or END_FUNCTION_BLOCK")
            word = tok.text.upper()
            if word == "VAR_INPUT":
                inputs += [n for n, _ in self.var_block()]
            elif word == "VAR_OUTPUT":
                outputs += self.var_block()
            elif word == "FUZZIFY":
                vname = self.ident("a variable name")
                rng, terms, _ = self.variable_body("END_FUZZIFY")
                fuzz[vname] = (rng, terms, tok.line)
            elif word == "DEFUZZIFY":
                vname = self.ident("a variable name")
                rng, terms, default = self.variable_body("END_DEFUZZIFY")
                defuzz[vname] = (rng, terms, default, tok.line)
            elif word == "RULEBLOCK":
                rules += self.ruleblock()
            else:
                raise self.fail(f"unsupported section {tok.text!r}", tok)
        self.i += 1
        extra = self.peek()
        if extra is not None:
            raise self.fail(f"text after END_FUNCTION_BLOCK: {extra.text!r}")
        return self.build(name, inputs, outputs, fuzz, defuzz, rules)

    def var_block(self) -> list[tuple[str, int]]:
        out = []
        while not self.is_kw("END_VAR"):
            tok = self.next("a variable declaration or END_VAR")
            if tok.kind != "id":
                raise self.fail(f"expected a variable name, got {tok.text!r}", tok)
            self.expect_op(":")
            typ = self.ident("a type")
            if typ.upper() != "REAL":
                raise self.fail(
                    f"variable {tok.text!r}: only type REAL is supported, got {typ!r}", tok
                )
            self.expect_op(";")
            out.append((tok.text, tok.line))
        self.i += 1
        return out

    def term_def(self, name: str) -> Term:
        tok = self.peek()
        if tok is not None and tok.text == "(":
            params: list[float] = []
            while self.at("("):
                self.expect_op("(")
                params.append(self.number("x"))
                self.expect_op(",")
                params.append(self.number("membership"))
                self.expect_op(")")
            return Term(name, "points", tuple(params))
        if self.is_kw("TRIAN", "TRAPE"):
            kw = self.next("shape").text.upper()
            n = 3 if kw == "TRIAN" else 4
            vals = tuple(self.number(f"{kw.lower()} parameter") for _ in range(n))
            return Term(name, "triangle" if n == 3 else "trapezoid", vals)
        what = (
            "a number (a singleton)"
            if tok is not None and tok.kind == "num"
            else repr(tok.text if tok else "end")
        )
        raise self.fail(
            f"term {name!r}: unsupported term definition {what}; briq reads point lists "
            "(x, mu) ..., trian a b c and trape a b c d"
        )

    def range_def(self) -> tuple[float, float]:
        self.expect_op(":=")
        self.expect_op("(")
        lo = self.number("the range's lower end")
        self.expect_op("..")
        hi = self.number("the range's upper end")
        self.expect_op(")")
        self.expect_op(";")
        return lo, hi

    def variable_body(self, end: str) -> tuple[tuple[float, float] | None, list[Term], float]:
        """A FUZZIFY or DEFUZZIFY block's statements up to ``end``: (range, terms, default).

        TERM and RANGE may stand in both; METHOD, ACCU and DEFAULT only in DEFUZZIFY.
        """
        output = end == "END_DEFUZZIFY"
        expected = "TERM, RANGE, METHOD, DEFAULT, ACCU" if output else "TERM, RANGE"
        rng: tuple[float, float] | None = None
        terms: list[Term] = []
        default = 0.0
        while not self.is_kw(end):
            tok = self.next(f"{expected} or {end}")
            word = tok.text.upper()
            if word == "TERM":
                tname = self.ident("a term name")
                self.expect_op(":=")
                terms.append(self.term_def(tname))
                self.expect_op(";")
            elif word == "RANGE":
                rng = self.range_def()
            elif output and word == "METHOD":
                self.setting("METHOD", ("COG",))
            elif output and word == "ACCU":
                self.setting("ACCU", ("MAX",))
            elif output and word == "DEFAULT":
                self.expect_op(":=")
                if self.is_kw("NC"):
                    raise self.fail(
                        "DEFAULT := NC (keep the last value) is not supported: give a number"
                    )
                default = self.number("the default value")
                self.expect_op(";")
            else:
                raise self.fail(f"unsupported statement {tok.text!r} in {end[4:]}", tok)
        self.i += 1
        return rng, terms, default

    def setting(self, key: str, allowed: tuple[str, ...]) -> None:
        self.expect_op(":")
        tok = self.next(f"a {key} method")
        if tok.text.upper() not in allowed:
            raise self.fail(
                f"{key} : {tok.text} is not supported (briq implements {key} : {' or '.join(allowed)})",
                tok,
            )
        self.expect_op(";")

    def ruleblock(self) -> list[tuple[dict[str, str], str, str, int]]:
        if self.at_ident() and not self.is_kw(*_RB_WORDS):
            self.i += 1  # the block's name
        rules = []
        while not self.is_kw("END_RULEBLOCK"):
            tok = self.next("AND, ACT, ACCU, OR, RULE or END_RULEBLOCK")
            word = tok.text.upper()
            if word == "AND":
                self.setting("AND", ("MIN",))
            elif word == "ACT":
                self.setting("ACT", ("MIN",))
            elif word == "ACCU":
                self.setting("ACCU", ("MAX",))
            elif word == "OR":
                self.setting("OR", ("MAX",))
            elif word == "RULE":
                rules.append(self.rule(tok))
            else:
                raise self.fail(f"unsupported statement {tok.text!r} in RULEBLOCK", tok)
        self.i += 1
        return rules

    def rule(self, start: _Tok) -> tuple[dict[str, str], str, str, int]:
        label = self.next("a rule number").text
        self.expect_op(":")
        self.expect_kw("IF")
        conds: dict[str, str] = {}
        while True:
            if self.at("("):
                raise self.fail(f"rule {label}: parentheses in a condition are not supported")
            var_tok = self.next("a variable name")
            if var_tok.kind != "id":
                raise self.fail(
                    f"rule {label}: expected a variable name, got {var_tok.text!r}", var_tok
                )
            self.expect_kw("IS")
            if self.is_kw("NOT"):
                raise self.fail(f"rule {label}: NOT is not supported")
            term = self.ident("a term name")
            after = self.peek()
            if after is not None and after.kind == "id" and not self.is_kw("AND", "OR", "THEN"):
                raise self.fail(
                    f"rule {label}: hedge {term!r} before {after.text!r} is not supported"
                )
            if var_tok.text in conds:
                raise self.fail(f"rule {label}: variable {var_tok.text!r} appears twice", var_tok)
            conds[var_tok.text] = term
            if self.is_kw("AND"):
                self.i += 1
                continue
            if self.is_kw("OR"):
                raise self.fail(f"rule {label}: OR in a rule is not supported (write two rules)")
            self.expect_kw("THEN")
            break
        out_var = self.ident("the output variable")
        self.expect_kw("IS")
        out_term = self.ident("an output term")
        if self.is_kw("WITH"):
            raise self.fail(f"rule {label}: WITH weights are not supported")
        if self.at(","):
            raise self.fail(f"rule {label}: more than one consequent is not supported")
        self.expect_op(";")
        return conds, out_var, out_term, start.line

    def build(
        self,
        name: str,
        inputs: list[str],
        outputs: list[tuple[str, int]],
        fuzz: dict[str, tuple[tuple[float, float] | None, list[Term], int]],
        defuzz: dict[str, tuple[tuple[float, float] | None, list[Term], float, int]],
        rules: list[tuple[dict[str, str], str, str, int]],
    ) -> RuleBase:
        problems: list[str] = []
        if len(outputs) != 1:
            raise FclError(
                [f"briq needs exactly one output variable, got {len(outputs)}"], self.source
            )
        out_name = outputs[0][0]

        def universe(rng: tuple[float, float] | None, terms: list[Term]) -> tuple[float, float]:
            if rng is not None:
                return rng
            xs = [x for t in terms for x, _ in t.points()]
            return (min(xs), max(xs)) if xs else (0.0, 0.0)

        variables = []
        for v in inputs:
            if v not in fuzz:
                problems.append(f"input {v!r} has no FUZZIFY block")
                continue
            rng, terms, _ = fuzz[v]
            variables.append(Variable(v, universe(rng, terms), tuple(terms)))
        for v, (_, _, line) in fuzz.items():
            if v not in inputs:
                problems.append(f"line {line}: FUZZIFY {v!r} is not declared in VAR_INPUT")
        for v, (*_, line) in defuzz.items():
            if v != out_name:
                problems.append(f"line {line}: DEFUZZIFY {v!r} is not declared in VAR_OUTPUT")
        if out_name not in defuzz:
            raise FclError([*problems, f"output {out_name!r} has no DEFUZZIFY block"], self.source)
        rng, terms, default, _ = defuzz[out_name]
        output = Variable(out_name, universe(rng, terms), tuple(terms))
        rb_rules = []
        for conds, ov, ot, line in rules:
            for v in conds:
                if v not in inputs:
                    problems.append(f"line {line}: rule uses {v!r}, which is not an input variable")
            if ov != out_name:
                problems.append(
                    f"line {line}: rule concludes {ov!r}, which is not the output variable"
                )
            rb_rules.append(Rule(tuple(conds.get(v) for v in inputs), ot))
        if problems:
            raise FclError(problems, self.source)
        rb = RuleBase(name, tuple(variables), output, tuple(rb_rules), default)
        try:
            return check(rb, self.source)
        except RuleBaseError as exc:
            raise FclError(exc.problems, self.source) from None


_SECTIONS = ("VAR_INPUT", "VAR_OUTPUT", "FUZZIFY", "DEFUZZIFY", "RULEBLOCK", "END_FUNCTION_BLOCK")
_RB_WORDS = ("AND", "ACT", "ACCU", "OR", "RULE", "END_RULEBLOCK")


def from_fcl(text: str, source: str = "<fcl>") -> RuleBase:
    """Parse FCL text into a validated :class:`RuleBase` (see the module docstring)."""
    return _Parser(text_of(text), source).parse()


def _num(v: float) -> str:
    return repr(float(v))


def to_fcl(rb: RuleBase) -> str:
    """The rule base as FCL, every term a standard point list (x, μ).

    Raises :class:`FclError` if a name is not an FCL identifier.
    """
    spec_of(rb)
    check(rb)
    if rb.name and not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", rb.name):
        raise FclError([f"rule base name {rb.name!r} is not an FCL identifier"])
    lines = [f"FUNCTION_BLOCK {rb.name}".rstrip()]
    if rb.description:
        lines.append(f"(* {rb.description.replace('*)', '* )')} *)")
    lines.append("VAR_INPUT")
    lines += [f"    {v.name} : REAL;" for v in rb.inputs]
    lines += ["END_VAR", "VAR_OUTPUT", f"    {rb.output.name} : REAL;", "END_VAR"]

    def terms(v: Variable) -> list[str]:
        out = [f"    RANGE := ({_num(v.universe[0])} .. {_num(v.universe[1])});"]
        for t in v.terms:
            pts = " ".join(f"({_num(x)}, {_num(y)})" for x, y in t.points())
            out.append(f"    TERM {t.name} := {pts};")
        return out

    for v in rb.inputs:
        lines += [f"FUZZIFY {v.name}", *terms(v), "END_FUZZIFY"]
    lines += [
        f"DEFUZZIFY {rb.output.name}",
        *terms(rb.output),
        "    METHOD : COG;",
        f"    DEFAULT := {_num(rb.default)};",
        "END_DEFUZZIFY",
        "RULEBLOCK rules",
        "    AND : MIN;",
        "    ACT : MIN;",
        "    ACCU : MAX;",
    ]
    for k, r in enumerate(rb.rules, start=1):
        cond = " AND ".join(
            f"{v.name} IS {t}"
            for v, t in zip(rb.inputs, r.antecedent, strict=True)
            if t is not None
        )
        lines.append(f"    RULE {k} : IF {cond} THEN {rb.output.name} IS {r.consequent};")
    lines += ["END_RULEBLOCK", "END_FUNCTION_BLOCK", ""]
    return "\n".join(lines)
