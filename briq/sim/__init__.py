"""briq's embedded simulator: a seeded stag beetle, its odor, an e-puck, on a briq arena.

Pure like the rest of briq: state in, state out, randomness from an explicit
``numpy.random.Generator``. See :mod:`briq.sim.model` for the insect, odor and
robot, :mod:`briq.sim.world` for one iteration of the closed loop, and
:mod:`briq.sim.episode` for the one loop that plays it to any agent, and
:mod:`briq.sim.policies` for the scripted operator and random policies used to
calibrate it (docs/simulator.md). Chapter 6's camera and trajectory task are
:mod:`briq.sim.camera` and :mod:`briq.sim.ch6` (imported on their own).
"""

from briq.sim.episode import (
    Agent,
    Campaign,
    EpisodeRecord,
    LoopError,
    enter_episode,
    insect_of,
    leave_episode,
    observation_message,
    run_episode,
    run_episodes,
    sim_rng,
    start_campaign,
)
from briq.sim.model import (
    MODES,
    Insect,
    InsectParams,
    OdorParams,
    Puff,
    Robot,
    RobotParams,
    SimError,
    SimParams,
    antennae,
    concentration,
    contact_mm,
    day_factor,
    draw_reactivity,
    insect_step,
    interior_walls,
    reachable_target,
    response_hazard,
    robot_bounds,
    robot_retreat,
    robot_toward,
    sim_params_from_dict,
    sim_params_to_dict,
    spray_point,
)
from briq.sim.policies import POLICIES, PolicyAgent, operator_action, random_action
from briq.sim.world import Iteration, Pose, World, cell_stop, pose, run_action, start_world

__all__ = [
    "MODES",
    "POLICIES",
    "Agent",
    "Campaign",
    "EpisodeRecord",
    "Insect",
    "InsectParams",
    "Iteration",
    "LoopError",
    "OdorParams",
    "PolicyAgent",
    "Pose",
    "Puff",
    "Robot",
    "RobotParams",
    "SimError",
    "SimParams",
    "World",
    "antennae",
    "cell_stop",
    "concentration",
    "contact_mm",
    "day_factor",
    "draw_reactivity",
    "enter_episode",
    "insect_of",
    "insect_step",
    "interior_walls",
    "leave_episode",
    "observation_message",
    "operator_action",
    "pose",
    "random_action",
    "reachable_target",
    "response_hazard",
    "robot_bounds",
    "robot_retreat",
    "robot_toward",
    "run_action",
    "run_episode",
    "run_episodes",
    "sim_params_from_dict",
    "sim_params_to_dict",
    "sim_rng",
    "spray_point",
    "start_campaign",
    "start_world",
]
