"""Fuzzy logic: membership functions, rule bases as data, exact Mamdani inference, FCL/FLL.

``fcl`` and ``fll`` are imported on first use (a controller starts faster without
the parsers); everything else is re-exported here and from :mod:`briq`.
"""

from briq.fuzzy.inference import (
    CompiledRuleBase,
    Explanation,
    InferenceError,
    compile_rulebase,
    evaluate,
    evaluate_points,
    explain,
    firing_strengths,
)
from briq.fuzzy.loading import SHIPPED, load_rulebase, parse_rulebase_text
from briq.fuzzy.membership import MembershipError, l_shoulder, r_shoulder, trapezoid, triangle
from briq.fuzzy.rulebase import (
    Rule,
    RuleBase,
    RuleBaseError,
    Term,
    Variable,
    rulebase_from_dict,
    rulebase_to_dict,
    validate,
)

__all__ = [
    "SHIPPED",
    "CompiledRuleBase",
    "Explanation",
    "InferenceError",
    "MembershipError",
    "Rule",
    "RuleBase",
    "RuleBaseError",
    "Term",
    "Variable",
    "compile_rulebase",
    "evaluate",
    "evaluate_points",
    "explain",
    "firing_strengths",
    "l_shoulder",
    "load_rulebase",
    "parse_rulebase_text",
    "r_shoulder",
    "rulebase_from_dict",
    "rulebase_to_dict",
    "trapezoid",
    "triangle",
    "validate",
]
