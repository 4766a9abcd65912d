"""Chapter 5: two robots learn together on ``arena_ch5``, sharing their knowledge by
expertise (mode ``ch5``, Exp. B) or not (mode ``ch5-noshare``, Exp. A, the control group).

The chapter is :data:`CH5`; its pieces live in their rooms: the task
(:class:`briq.tasks.ch5.Ch5Task`), the team (:mod:`briq.agents.team`, the expertise of
:mod:`briq.agents.expertise`), the replies
(:func:`briq.protocol.replies.team_decision_reply`, :func:`~briq.protocol.replies.sharing_dict`).
"""

from __future__ import annotations

from collections.abc import Mapping
from types import MappingProxyType
from typing import TYPE_CHECKING, Any

import numpy as np

from briq.agents.team import (
    Team,
    TeamConfig,
    end_team_episode,
    init_team,
    team_config_from_dict,
    team_from_dict,
    team_step,
    team_to_dict,
)
from briq.chapters.ch4 import TabularChapter, configured
from briq.fuzzy.loading import load_rulebase
from briq.geometry.arena import load_arena
from briq.protocol.chapter import Setup
from briq.protocol.controller import ControllerParams
from briq.protocol.messages import EpisodeEnd, ObservationMsg
from briq.protocol.replies import (
    episode_end_reply,
    sharing_dict,
    team_decision_reply,
)
from briq.tasks.ch5 import Ch5Task

if TYPE_CHECKING:
    from briq.sim.model import SimParams


class Ch5Chapter(TabularChapter):
    """Chapter 5 behind the protocol's interface (:class:`briq.protocol.chapter.Chapter`)."""

    name = "ch5"
    modes: Mapping[str, str] = MappingProxyType(
        {"ch5": "two robots sharing knowledge (Exp. B)",
         "ch5-noshare": "two robots, no sharing: the control group (Exp. A)"}
    )  # fmt: skip
    share: Mapping[str, bool] = MappingProxyType({"ch5": True, "ch5-noshare": False})
    arena = "arena_ch5"
    rulebase = "reward_ch5"

    @property
    def experiments(self) -> Mapping[str, Any]:
        from briq import experiments  # it uses the chapters

        return {"ch5": experiments.CH5_DESIGN}

    def sim_base(self, base: SimParams | None = None) -> SimParams:
        from briq.sim.model import ch5_sim_params  # where a stage is made (chapters.ch4)

        return ch5_sim_params(base)

    def configure(self, mode: str, setup: Setup) -> TeamConfig:
        def build() -> TeamConfig:
            task = Ch5Task(
                arena=load_arena(setup.arena or self.arena),
                rulebase=load_rulebase(setup.rulebase or self.rulebase),
            )
            return TeamConfig(task, share=self.share[mode])

        config: TeamConfig = configured(setup, build, team_config_from_dict)
        return config

    def env_tasks(self, mode: str) -> dict[str, Any]:
        own = self.configure(mode, Setup()).task
        return {"fuzzy": own, "none": own}  # Algorithm 3 is chapter 4's

    def n_robots(self, config: TeamConfig) -> int:
        return config.n_robots

    def init(self, config: TeamConfig) -> Team:
        return init_team(config)

    def end(
        self, params: ControllerParams, brain: Team, msg: EpisodeEnd, robot_ids: Any
    ) -> tuple[Team, dict[str, Any]]:
        config = params.config
        reply = episode_end_reply(
            msg.result, msg.reason, brain.episode, brain.iteration, msg.id, True
        )
        team = end_team_episode(config, brain, msg.result)
        reply["sharing"] = sharing_dict(team, config.task.fields, robot_ids)
        return team, reply

    def observe(
        self, params: ControllerParams, brain: Team, msg: ObservationMsg, rng: np.random.Generator
    ) -> tuple[Team, dict[str, Any]]:
        config = params.config
        team, td = team_step(config, brain, msg.observation, rng)
        if td.outcome is not None:
            team = end_team_episode(config, team, td.outcome)
        explain_with = config.task.rulebase if params.explain else None
        reply = team_decision_reply(td, msg.robot_ids, msg.id, explain_with)
        if td.outcome is not None:
            reply["sharing"] = sharing_dict(team, config.task.fields, msg.robot_ids)
        return team, reply

    def learner_to_dict(self, config: TeamConfig, brain: Team) -> dict[str, Any]:
        return team_to_dict(brain, config)

    def from_saved(self, config: TeamConfig, saved: Mapping[str, Any]) -> Team:
        return team_from_dict(saved.get("learner"), config)


CH5 = Ch5Chapter()
"""Chapter 5 (modes ``ch5`` and ``ch5-noshare``)."""
