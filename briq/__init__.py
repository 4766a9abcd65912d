"""briq: the learning brain of a robot that entices a stag beetle with an odor puff.

A pure, dependency-light implementation of Son (2015). The rooms (docs/architecture.md):

- :mod:`briq.fuzzy`: membership functions, rule bases as data, Mamdani inference
  with an exact centroid, FCL and FLL;
- :mod:`briq.geometry`: angles and sectors, arenas and their area rules (Algorithm 1),
  chapter 6's camera (eq. 6.1–6.2), contour heading and trajectory goal;
- :mod:`briq.rl`: spaces, Q-tables and ε-greedy, schedules;
- :mod:`briq.tasks`: what is perceived, rewarded and ended (chapter 4: :mod:`briq.tasks.ch4`;
  chapter 5's two robots: :mod:`briq.tasks.ch5`; chapter 6's two levels: :mod:`briq.tasks.ch6`);
- :mod:`briq.agents`: learners over a task (:mod:`briq.agents.tabular`, Algorithm 2;
  :mod:`briq.agents.team` and :mod:`briq.agents.expertise`, chapter 5's Algorithms 4–5;
  :mod:`briq.agents.hierarchical`, chapter 6);
- :mod:`briq.protocol`: ``briq step``'s messages and its controller as a pure ``handle``;
- :mod:`briq.sim`: the embedded simulator and the one episode loop;
- :mod:`briq.experiments`: runs, the paired-seed design, the thesis' tables;
- :mod:`briq.sweeps`: parameter sweeps over the simulator and the learner (``briq.sweep``).

The names most users need are re-exported here, each imported on first use (PEP 562), so
that ``import briq`` and ``briq --version`` load none of the rooms; the trajectory's
``nearest`` and ``goal`` as ``nearest_point`` and ``trajectory_goal``. SPEC.md's decisions
are cited in each docstring.
"""

from typing import TYPE_CHECKING, Any

from briq._version import __version__

if TYPE_CHECKING:  # the same names, for mypy and IDEs (tests/unit/test_exports.py keeps them equal)
    from briq.abcsmc import (  # the calibrate extra (pyabc), imported when first used
        calibrate,
    )
    from briq.agents.expertise import (
        ExpertiseError,
        expertise_measures,
        expertise_score,
        measures_of,
        scores_of,
        share_knowledge,
        sharing_round,
        sharing_weights,
    )
    from briq.agents.hierarchical import (
        HierAgent,
        HierConfig,
        HierState,
        hier_step,
        init_hier,
    )
    from briq.agents.tabular import (
        Decision,
        Learner,
        LearnerConfig,
        LearnerError,
        Pending,
        alpha,
        config_from_dict,
        end_episode,
        epsilon,
        gamma,
        init_learner,
        learner_from_dict,
        learner_to_dict,
        step,
    )
    from briq.agents.team import (
        Team,
        TeamConfig,
        TeamDecision,
        TeamPending,
        end_team_episode,
        init_team,
        team_config_from_dict,
        team_from_dict,
        team_scores,
        team_step,
        team_to_dict,
    )
    from briq.codec import (
        JsonError,
    )
    from briq.experiments import (
        experiment,
        learn_on_sim,
        records,
    )
    from briq.fuzzy import (
        SHIPPED,
        CompiledRuleBase,
        Explanation,
        InferenceError,
        MembershipError,
        Rule,
        RuleBase,
        RuleBaseError,
        Term,
        Variable,
        compile_rulebase,
        evaluate,
        evaluate_points,
        explain,
        firing_strengths,
        l_shoulder,
        load_rulebase,
        parse_rulebase_text,
        r_shoulder,
        rulebase_from_dict,
        rulebase_to_dict,
        trapezoid,
        triangle,
        validate,
    )
    from briq.fuzzy.fcl import (
        FclError,
        from_fcl,
        to_fcl,
    )
    from briq.fuzzy.fll import (
        FllError,
        from_fll,
        to_fll,
    )
    from briq.geometry import (
        AngleError,
        Arena,
        ArenaError,
        Transition,
        arena_from_dict,
        direction_deg,
        in_goal,
        is_restricted,
        load_arena,
        location_cell,
        next_area,
        sector8,
        sector_center_deg,
        subgoal,
        validate_arena,
        wrap_angle,
    )
    from briq.geometry.camera import (
        CameraError,
        aim,
        insect_position,
    )
    from briq.geometry.contour import (
        ContourError,
        heading_from_contour,
    )
    from briq.geometry.trajectory import (
        Goal,
        Nearest,
        TrajectoryError,
    )
    from briq.geometry.trajectory import goal as trajectory_goal
    from briq.geometry.trajectory import nearest as nearest_point
    from briq.rl import (
        PRESETS,
        Discrete,
        Product,
        QLearningError,
        Schedule,
        Schedules,
        SpaceError,
        epsilon_greedy,
        q_update,
        zero_table,
    )
    from briq.sim.episode import (
        EpisodeRecord,
        run_episode,
        run_episodes,
    )
    from briq.sweeps import (
        Axis,
        SweepError,
        SweepPlan,
        SweepResult,
        plan_sweep,
        run_sweep,
        sweep,
    )
    from briq.tasks import (
        Ch4Task,
        Ch5Task,
        Observation,
        ObservationError,
        Percept,
        ReactionError,
        Snapshot,
        action_point,
        action_points,
        check_observation,
        distance_changes,
        fuzzy_reward,
        simple_reward,
        state_index,
    )
    from briq.tasks.ch6 import (
        MOTIONS,
        Act,
        Ch6Error,
        Ch6Observation,
        Ch6Params,
        Search,
        SearchCommand,
        Sighting,
        action_cell,
        behavior_state,
        cell_centre,
        ch6_params_from_dict,
        classify_motion,
        inner_search,
        is_behavior_goal,
        load_ch6_params,
        search_command,
    )

# module -> the names re-exported from it, each imported on first use (#22)
_EXPORTS = {
    "briq.abcsmc": "calibrate",
    "briq.agents.expertise": (
        "ExpertiseError expertise_measures expertise_score measures_of scores_of share_knowledge "
        "sharing_round sharing_weights"
    ),
    "briq.agents.hierarchical": "HierAgent HierConfig HierState hier_step init_hier",
    "briq.agents.tabular": (
        "Decision Learner LearnerConfig LearnerError Pending alpha config_from_dict end_episode "
        "epsilon gamma init_learner learner_from_dict learner_to_dict step"
    ),
    "briq.agents.team": (
        "Team TeamConfig TeamDecision TeamPending end_team_episode init_team team_config_from_dict "
        "team_from_dict team_scores team_step team_to_dict"
    ),
    "briq.codec": "JsonError",
    "briq.experiments": "experiment learn_on_sim records",
    "briq.fuzzy": (
        "SHIPPED CompiledRuleBase Explanation InferenceError MembershipError Rule RuleBase "
        "RuleBaseError Term Variable compile_rulebase evaluate evaluate_points explain "
        "firing_strengths l_shoulder load_rulebase parse_rulebase_text r_shoulder "
        "rulebase_from_dict rulebase_to_dict trapezoid triangle validate"
    ),
    "briq.fuzzy.fcl": "FclError from_fcl to_fcl",
    "briq.fuzzy.fll": "FllError from_fll to_fll",
    "briq.geometry": (
        "AngleError Arena ArenaError Transition arena_from_dict direction_deg in_goal "
        "is_restricted load_arena location_cell next_area sector8 sector_center_deg subgoal "
        "validate_arena wrap_angle"
    ),
    "briq.geometry.camera": "CameraError aim insect_position",
    "briq.geometry.contour": "ContourError heading_from_contour",
    "briq.geometry.trajectory": "Goal Nearest TrajectoryError nearest_point trajectory_goal",
    "briq.rl": (
        "PRESETS Discrete Product QLearningError Schedule Schedules SpaceError epsilon_greedy "
        "q_update zero_table"
    ),
    "briq.sim.episode": "EpisodeRecord run_episode run_episodes",
    "briq.sweeps": "Axis SweepError SweepPlan SweepResult plan_sweep run_sweep sweep",
    "briq.tasks": (
        "Ch4Task Ch5Task Observation ObservationError Percept ReactionError Snapshot action_point "
        "action_points check_observation distance_changes fuzzy_reward simple_reward state_index"
    ),
    "briq.tasks.ch6": (
        "MOTIONS Act Ch6Error Ch6Observation Ch6Params Search SearchCommand Sighting action_cell "
        "behavior_state cell_centre ch6_params_from_dict classify_motion inner_search "
        "is_behavior_goal load_ch6_params search_command"
    ),
}
_LAZY = {name: module for module, names in _EXPORTS.items() for name in names.split()}
_RENAMED = {"trajectory_goal": "goal", "nearest_point": "nearest"}  # less generic than their own


def __getattr__(name: str) -> Any:
    """A re-exported name, its module imported on first use (PEP 562) and the name kept here,
    so that the next look-up is an attribute's: ``import briq`` costs only ``briq._version``."""
    if name not in _LAZY:
        raise AttributeError(f"module 'briq' has no attribute {name!r}")
    import importlib

    value = getattr(importlib.import_module(_LAZY[name]), _RENAMED.get(name, name))
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    """The module's names and every re-export, imported or not."""
    return sorted({*globals(), *_LAZY})


__all__ = [
    "PRESETS",
    "SHIPPED",
    "AngleError",
    "Arena",
    "ArenaError",
    "Axis",
    "Ch4Task",
    "Ch5Task",
    "CompiledRuleBase",
    "Decision",
    "Discrete",
    "EpisodeRecord",
    "Explanation",
    "FclError",
    "FllError",
    "InferenceError",
    "JsonError",
    "Learner",
    "LearnerConfig",
    "LearnerError",
    "MembershipError",
    "Observation",
    "ObservationError",
    "Pending",
    "Percept",
    "Product",
    "QLearningError",
    "ReactionError",
    "Rule",
    "RuleBase",
    "RuleBaseError",
    "Schedule",
    "Schedules",
    "Snapshot",
    "SpaceError",
    "SweepError",
    "SweepPlan",
    "SweepResult",
    "Team",
    "TeamConfig",
    "TeamDecision",
    "TeamPending",
    "Term",
    "Transition",
    "Variable",
    "__version__",
    "action_point",
    "action_points",
    "alpha",
    "arena_from_dict",
    "check_observation",
    "compile_rulebase",
    "config_from_dict",
    "direction_deg",
    "distance_changes",
    "end_episode",
    "epsilon",
    "epsilon_greedy",
    "evaluate",
    "evaluate_points",
    "experiment",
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
    "learn_on_sim",
    "learner_from_dict",
    "learner_to_dict",
    "load_arena",
    "load_rulebase",
    "location_cell",
    "next_area",
    "parse_rulebase_text",
    "plan_sweep",
    "q_update",
    "r_shoulder",
    "records",
    "rulebase_from_dict",
    "rulebase_to_dict",
    "run_episode",
    "run_episodes",
    "run_sweep",
    "sector8",
    "sector_center_deg",
    "simple_reward",
    "state_index",
    "step",
    "subgoal",
    "sweep",
    "to_fcl",
    "to_fll",
    "trapezoid",
    "triangle",
    "validate",
    "validate_arena",
    "wrap_angle",
    "zero_table",
]
# chapter 5 (#13)
__all__ += [
    "ExpertiseError",
    "expertise_measures",
    "expertise_score",
    "measures_of",
    "scores_of",
    "share_knowledge",
    "sharing_round",
    "sharing_weights",
]
# chapter 6 (#14)
__all__ += [
    "MOTIONS",
    "Act",
    "CameraError",
    "Ch6Error",
    "Ch6Observation",
    "Ch6Params",
    "ContourError",
    "Goal",
    "HierAgent",
    "HierConfig",
    "HierState",
    "Nearest",
    "Search",
    "SearchCommand",
    "Sighting",
    "TrajectoryError",
    "action_cell",
    "aim",
    "behavior_state",
    "cell_centre",
    "ch6_params_from_dict",
    "classify_motion",
    "end_team_episode",
    "heading_from_contour",
    "hier_step",
    "init_hier",
    "init_team",
    "inner_search",
    "insect_position",
    "is_behavior_goal",
    "load_ch6_params",
    "nearest_point",
    "search_command",
    "team_config_from_dict",
    "team_from_dict",
    "team_scores",
    "team_step",
    "team_to_dict",
    "trajectory_goal",
]
# the calibration run (#24, the calibrate extra: pyabc)
__all__ += ["calibrate"]
