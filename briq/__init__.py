"""briq: the learning brain of a robot that entices a stag beetle with an odor puff.

A pure, dependency-light implementation of Son (2015): membership functions,
Mamdani max–min inference with an exact centroid, the thesis' rule bases as data,
FCL and FLL interchange, the chapter-4 arena, rewards, Q-learning and learner
(Algorithm 2 as a pure step). SPEC.md's decisions are cited in each docstring.
"""

from typing import TYPE_CHECKING, Any

from briq.angles import AngleError, direction_deg, sector8, sector_center_deg, wrap_angle
from briq.arena import (
    Arena,
    ArenaError,
    Transition,
    arena_from_dict,
    in_goal,
    is_restricted,
    load_arena,
    location_cell,
    next_area,
    subgoal,
    validate_arena,
)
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
from briq.learner import (
    Decision,
    Learner,
    LearnerConfig,
    LearnerError,
    Observation,
    Snapshot,
    alpha,
    end_episode,
    epsilon,
    gamma,
    init_learner,
    learner_from_dict,
    learner_to_dict,
    state_index,
    step,
)
from briq.loaders import SHIPPED, load_rulebase, parse_rulebase_text
from briq.membership import MembershipError, l_shoulder, r_shoulder, trapezoid, triangle
from briq.qlearning import PRESETS, QLearningError, Schedule, Schedules, epsilon_greedy, q_update
from briq.reaction import (
    ReactionError,
    action_points,
    distance_changes,
    fuzzy_reward,
    simple_reward,
)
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

if TYPE_CHECKING:
    from briq.fcl import FclError, from_fcl, to_fcl
    from briq.fll import FllError, from_fll, to_fll

__version__ = "0.1.0"

_LAZY = {
    "FclError": "briq.fcl",
    "from_fcl": "briq.fcl",
    "to_fcl": "briq.fcl",
    "FllError": "briq.fll",
    "from_fll": "briq.fll",
    "to_fll": "briq.fll",
}


def __getattr__(name: str) -> Any:
    """FCL and FLL support is imported on first use (PEP 562): a controller starts faster."""
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'briq' has no attribute {name!r}")


__all__ = [
    "PRESETS",
    "SHIPPED",
    "AngleError",
    "Arena",
    "ArenaError",
    "CompiledRuleBase",
    "Decision",
    "Explanation",
    "FclError",
    "FllError",
    "InferenceError",
    "Learner",
    "LearnerConfig",
    "LearnerError",
    "MembershipError",
    "Observation",
    "QLearningError",
    "ReactionError",
    "Rule",
    "RuleBase",
    "RuleBaseError",
    "Schedule",
    "Schedules",
    "Snapshot",
    "Term",
    "Transition",
    "Variable",
    "__version__",
    "action_points",
    "alpha",
    "arena_from_dict",
    "compile_rulebase",
    "direction_deg",
    "distance_changes",
    "end_episode",
    "epsilon",
    "epsilon_greedy",
    "evaluate",
    "evaluate_points",
    "explain",
    "firing_strengths",
    "from_fcl",
    "from_fll",
    "fuzzy_reward",
    "gamma",
    "in_goal",
    "init_learner",
    "is_restricted",
    "l_shoulder",
    "learner_from_dict",
    "learner_to_dict",
    "load_arena",
    "load_rulebase",
    "location_cell",
    "next_area",
    "parse_rulebase_text",
    "q_update",
    "r_shoulder",
    "rulebase_from_dict",
    "rulebase_to_dict",
    "sector8",
    "sector_center_deg",
    "simple_reward",
    "state_index",
    "step",
    "subgoal",
    "to_fcl",
    "to_fll",
    "trapezoid",
    "triangle",
    "validate",
    "validate_arena",
    "wrap_angle",
]
