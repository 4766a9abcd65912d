"""briq: the learning brain of a robot that entices a stag beetle with an odor puff.

A pure, dependency-light implementation of Son (2015): membership functions,
Mamdani max–min inference with an exact centroid, the thesis' rule bases as data,
FCL and FLL interchange. See ``SPEC.md`` decisions cited in each docstring.
"""

from briq.fcl import FclError, from_fcl, to_fcl
from briq.fll import FllError, from_fll, to_fll
from briq.inference import (
    CompiledRuleBase,
    Explanation,
    InferenceError,
    compile_rulebase,
    evaluate,
    evaluate_points,
    explain,
    firing_strengths,
)
from briq.loaders import SHIPPED, load_rulebase, parse_rulebase_text
from briq.membership import MembershipError, l_shoulder, r_shoulder, trapezoid, triangle
from briq.rulebase import (
    Rule,
    RuleBase,
    RuleBaseError,
    Term,
    Variable,
    rulebase_from_dict,
    rulebase_to_dict,
    validate,
)

__version__ = "0.1.0"

__all__ = [
    "SHIPPED",
    "CompiledRuleBase",
    "Explanation",
    "FclError",
    "FllError",
    "InferenceError",
    "MembershipError",
    "Rule",
    "RuleBase",
    "RuleBaseError",
    "Term",
    "Variable",
    "__version__",
    "compile_rulebase",
    "evaluate",
    "evaluate_points",
    "explain",
    "firing_strengths",
    "from_fcl",
    "from_fll",
    "l_shoulder",
    "load_rulebase",
    "parse_rulebase_text",
    "r_shoulder",
    "rulebase_from_dict",
    "rulebase_to_dict",
    "to_fcl",
    "to_fll",
    "trapezoid",
    "triangle",
    "validate",
]
