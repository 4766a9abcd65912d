"""The registry of chapters (#22): every mode has one chapter, configured by it alone."""

from __future__ import annotations

import re

import pytest

from briq.chapters import BUILTIN, CH4, CH5, CH6, THESIS, Registry, controller_params
from briq.protocol import ChapterError, ControllerState, Setup, handle, parse


def test_the_thesis_registry_maps_each_mode_to_its_chapter():
    assert dict(THESIS.by_mode) == {
        "ch4": CH4, "ch4-simple": CH4, "ch5": CH5, "ch5-noshare": CH5, "ch6": CH6,
    }  # fmt: skip
    assert list(THESIS) == ["ch4", "ch4-simple", "ch5", "ch5-noshare", "ch6"]
    assert "ch7" not in THESIS and len(THESIS) == 5


def test_a_mode_claimed_twice_is_refused_naming_both_chapters():
    with pytest.raises(
        ChapterError, match="mode 'ch4' is claimed by chapter 'ch4' and by chapter 'ch4'"
    ):
        Registry.of([*BUILTIN, CH4])


def test_an_unknown_mode_names_every_known_one():
    with pytest.raises(
        ChapterError,
        match=re.escape("expected one of ch4, ch4-simple, ch5, ch5-noshare, ch6, got 'x'"),
    ):
        THESIS["x"]


@pytest.mark.parametrize("mode", list(THESIS))
def test_every_mode_is_configured_by_its_chapter_and_answers_hello(mode):
    params = controller_params(mode, seed=5)
    assert params.chapter is THESIS[mode] and params.mode == mode
    assert params.n_robots == (2 if mode.startswith("ch5") else 1)
    state = ControllerState(params.chapter.init(params.config))
    same, reply = handle(params, state, parse(params, {"type": "hello", "id": "h"}), None)
    assert same is state and (reply["mode"], reply["seed"], reply["id"], reply["updates"]) == (
        mode, 5, "h", 0,
    )  # fmt: skip


def test_the_reward_modes_of_chapter_4_and_the_sharing_of_chapter_5_come_from_the_mode():
    assert controller_params("ch4").config.task.reward_mode == "fuzzy"
    assert controller_params("ch4-simple").config.task.reward_mode == "simple"
    assert controller_params("ch5").config.share is True
    assert controller_params("ch5-noshare").config.share is False


def test_a_bad_config_names_its_source():
    with pytest.raises(ChapterError, match=r"^config my.toml: .*alpha"):
        controller_params("ch4", Setup(config={"alpha": 7.0}, config_source="config my.toml"))
    with pytest.raises(ChapterError, match=r"^config c.toml: "):
        controller_params("ch6", Setup(config={"m_mm": -1.0}, config_source="config c.toml"))
