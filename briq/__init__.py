"""briq: the learning brain of a robot that entices a stag beetle with an odor puff.

A pure, dependency-light implementation of Son (2015): membership functions,
Mamdani max–min inference with an exact centroid, the thesis' rule bases as data,
FCL and FLL interchange, the chapter-4 arena, rewards, Q-learning and learner
(Algorithm 2 as a pure step). SPEC.md's decisions are cited in each docstring.
"""

from typing import TYPE_CHECKING, Any

from briq.geometry.angles import AngleError, direction_deg, sector8, sector_center_deg, wrap_angle
from briq.geometry.arena import (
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
from briq.fuzzy.loading import SHIPPED, load_rulebase, parse_rulebase_text
from briq.fuzzy.membership import MembershipError, l_shoulder, r_shoulder, trapezoid, triangle
from briq.rl.qtable import PRESETS, QLearningError, Schedule, Schedules, epsilon_greedy, q_update
from briq.tasks.reaction import (
    ReactionError,
    action_points,
    distance_changes,
    fuzzy_reward,
    simple_reward,
)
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

if TYPE_CHECKING:
    from briq.fuzzy.fcl import FclError, from_fcl, to_fcl
    from briq.fuzzy.fll import FllError, from_fll, to_fll

__version__ = "0.1.0"

_LAZY = {
    "FclError": "briq.fuzzy.fcl",
    "from_fcl": "briq.fuzzy.fcl",
    "to_fcl": "briq.fuzzy.fcl",
    "FllError": "briq.fuzzy.fll",
    "from_fll": "briq.fuzzy.fll",
    "to_fll": "briq.fuzzy.fll",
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
