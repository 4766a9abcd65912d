"""#22, one loader for shipped-or-file data: every kind read the same strict way.

Tracks were parsed with lax ``tomllib`` (``nan`` in an unchecked field loaded, an
integer no float holds crashed with OverflowError); every loader read a FIFO by
blocking on it and a file of any size; a missing file did not say which names ship.
"""

from __future__ import annotations

import os
import re
import threading
import tomllib
from importlib import resources

import pytest
from click.testing import CliRunner

import briq
from briq.cli.main import cli
from briq.data import MAX_FILE_BYTES, read_data
from briq.experiments import THESIS
from briq.fuzzy.loading import parse_rulebase_text
from briq.fuzzy.rulebase import rulebase_from_dict
from briq.geometry.arena import SHIPPED_ARENAS, arena_from_dict
from briq.sim.ch6 import SHIPPED_TRACKS, TrackError, load_track, track_from_dict
from briq.tasks.ch6 import ch6_params_from_dict, load_ch6_params

TRACK = """name = "t"
size_mm = [100, 100]
points = [[10, 10], [90, 10], [90, 90]]
insect_start = [50, 50, 0]
robot_start = [20, 20, 0]
"""


def _lax(package: str, file: str):
    """A shipped file as the old loaders read it: lax ``tomllib``, no size or UTF-8 checks."""
    return tomllib.loads(resources.files(package).joinpath(file).read_text("utf-8"))


# ----------------------------------------------------------------------------- tracks, strictly


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (TRACK + "reconstruction = nan\n", 'NaN at $["reconstruction"] is not allowed'),
        (TRACK + "start_jitter_mm = inf\n", 'Infinity at $["start_jitter_mm"] is not allowed'),
        (TRACK.replace("[100, 100]", "[-inf, 100]"), '-Infinity at $["size_mm"][0] is not'),
    ],
    ids=["nan", "inf", "-inf"],
)
def test_a_track_file_with_nan_or_inf_is_refused_naming_file_and_field(tmp_path, text, message):
    p = tmp_path / "t.toml"
    p.write_text(text, encoding="utf-8")
    with pytest.raises(TrackError, match=re.escape(f"{p}: not valid TOML: {message}")):
        load_track(p)


def test_a_track_file_with_an_integer_no_float_holds_is_a_track_error_not_a_crash(tmp_path):
    p = tmp_path / "t.toml"
    p.write_text(TRACK.replace("[10, 10]", f"[1{'0' * 400}, 10]"), encoding="utf-8")
    with pytest.raises(TrackError, match=re.escape(f"{p}: not valid TOML: 1000000000")) as info:
        load_track(p)
    assert 'at $["points"][0][0] is not allowed (expected a finite number)' in str(info.value)
    d = tomllib.loads(TRACK)  # and from a dict (no codec in between): no OverflowError either
    d["start_jitter_mm"] = 10**400
    with pytest.raises(TrackError, match=re.escape("start_jitter_mm: expected a finite number")):
        track_from_dict(d, "t")


def test_a_track_file_that_is_not_utf8_says_so(tmp_path):
    p = tmp_path / "t.toml"
    p.write_bytes(TRACK.encode() + b'description = "\xff"\n')
    with pytest.raises(TrackError, match=re.escape(f"{p}: not UTF-8 text: 'utf-8' codec")):
        load_track(p)


# ----------------------------------------------------------------------------- every kind's files


LOADERS = [
    (briq.load_arena, briq.ArenaError, "arena", SHIPPED_ARENAS, ".json"),
    (load_track, TrackError, "track", SHIPPED_TRACKS, ".toml"),
    (briq.load_rulebase, briq.RuleBaseError, "rule base", briq.SHIPPED, ".fcl"),
]


@pytest.mark.parametrize(("load", "error", "what", "shipped", "suffix"), LOADERS)
def test_a_missing_file_lists_the_shipped_names(tmp_path, load, error, what, shipped, suffix):
    p = tmp_path / f"nosuch{suffix}"
    names = ", ".join(shipped)
    with pytest.raises(error) as info:
        load(p)
    assert str(info.value) == (
        f"{p}: cannot read: No such file or directory (nor a shipped {what}: {names})"
    )
    with pytest.raises(error) as info:  # unchanged: a name that is neither
        load("nosuch")
    assert str(info.value).startswith(f"nosuch: not a shipped {what} ({names}) and not a .")


@pytest.mark.parametrize(("load", "error", "what", "shipped", "suffix"), LOADERS)
def test_a_folder_a_fifo_and_a_large_file_are_refused(tmp_path, load, error, what, shipped, suffix):
    folder = tmp_path / f"folder{suffix}"
    folder.mkdir()
    with pytest.raises(error, match=re.escape(f"{folder}: cannot read: a folder, not a file")):
        load(folder)
    big = tmp_path / f"big{suffix}"
    big.write_bytes(b"#" * MAX_FILE_BYTES + b"\n")
    with pytest.raises(
        error, match=re.escape(f"{big}: too large: more than 1048576 bytes (1 MiB)")
    ):
        load(big)
    fifo = tmp_path / f"fifo{suffix}"
    os.mkfifo(fifo)
    got: list[BaseException] = []

    def go():
        try:
            load(fifo)
        except BaseException as exc:  # handed to the test's thread
            got.append(exc)

    t = threading.Thread(target=go, daemon=True)  # the old loaders blocked on open()
    t.start()
    t.join(10)
    assert not t.is_alive(), "the loader blocked on a FIFO with no writer"
    assert isinstance(got[0], error)
    assert str(got[0]) == f"{fifo}: cannot read: not a regular file"


def test_a_file_just_under_the_limit_loads(tmp_path):
    p = tmp_path / "t.toml"
    text = TRACK + "#" * (MAX_FILE_BYTES - len(TRACK) - 1) + "\n"
    p.write_text(text, encoding="utf-8")
    assert len(text.encode()) == MAX_FILE_BYTES
    assert load_track(p).name == "t"


def test_config_files_are_read_by_the_same_reader(tmp_path):
    bad = tmp_path / "sim.toml"
    bad.write_bytes(b'name = "\xff"\n')
    r = CliRunner().invoke(cli, ["run", "--sim-config", str(bad)])
    assert r.exit_code == 2
    assert r.output.startswith(f"briq run: sim-config {bad}: not UTF-8 text: 'utf-8' codec")
    folder = tmp_path / "cfg.toml"
    folder.mkdir()
    with pytest.raises(
        briq.data.DataFileError, match=re.escape(f"{folder}: cannot read: a folder, not a file")
    ):
        read_data(folder)
    j = tmp_path / "c.json"
    j.write_text('{"a": 1, "a": 2}', encoding="utf-8")
    with pytest.raises(briq.data.DataFileError, match=re.escape(f'{j}: duplicate key "a"')):
        read_data(j)


# ----------------------------------------------------------------------------- shipped data unchanged


@pytest.mark.parametrize("name", SHIPPED_ARENAS)
def test_shipped_arenas_are_what_the_old_reader_built(name):
    old = arena_from_dict(_lax("briq.data.arenas", f"{name}.toml"), f"{name}.toml")
    assert briq.load_arena(name) == old
    assert briq.load_arena(name) is briq.load_arena(name)  # parsed once


def test_the_shipped_track_is_what_the_old_reader_built():
    old = track_from_dict(_lax("briq.data.arenas", "track_ch6.toml"), "track_ch6.toml")
    assert load_track("track_ch6") == old
    assert load_track("track_ch6") is load_track("track_ch6")


@pytest.mark.parametrize("name", briq.SHIPPED)
def test_shipped_rulebases_are_what_the_old_reader_built(name):
    old = rulebase_from_dict(_lax("briq.data.rulebases", f"{name}.toml"), source=f"{name}.toml")
    assert briq.load_rulebase(name) == old
    assert briq.load_rulebase(name) is briq.load_rulebase(name)  # the compile cache's identity


def test_shipped_ch6_parameters_and_thesis_figures_are_what_the_old_reader_built():
    assert load_ch6_params() == ch6_params_from_dict(_lax("briq.data", "ch6.toml"))
    assert load_ch6_params() is load_ch6_params()
    assert _lax("briq.data", "thesis.toml") == THESIS


def test_parse_rulebase_text_reads_through_the_same_loader():
    text = resources.files("briq.data.rulebases").joinpath("reward_ch4.toml").read_text("utf-8")
    assert parse_rulebase_text(text, "toml") == briq.load_rulebase("reward_ch4")
    with pytest.raises(briq.RuleBaseError, match=re.escape("<text>: not valid TOML: NaN at")):
        parse_rulebase_text(text + "\ndefault = nan\n", "toml")
    with pytest.raises(
        briq.RuleBaseError,
        match=re.escape("x: unknown format 'xml' (expected toml, json, fcl or fll)"),
    ):
        parse_rulebase_text(text, "xml", source="x")
