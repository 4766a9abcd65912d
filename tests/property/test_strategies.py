"""briq.testing.strategies: only valid values where they say so, and they reach the edges.

Each strategy is checked by the validator it targets over many examples, and
hypothesis' ``find`` must reach the boundary values a property test needs.
"""

import itertools
import math
import re
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import HealthCheck, Phase, find, given, settings
from hypothesis import strategies as st

import briq
from briq import protocol
from briq.chapters import CH4
from briq.chapters import CH5 as CHAPTER5
from briq.fuzzy.rulebase import SHAPES
from briq.testing import strategies as bst

MAZE = briq.load_arena("maze_ch4")
MANY = settings(max_examples=200, deadline=None, suppress_health_check=list(HealthCheck))
# find() stops at the first example found (no shrinking: the edge itself is the point).
FIND = settings(
    max_examples=5000,
    database=None,
    phases=[Phase.generate],
    suppress_health_check=list(HealthCheck),
)


def controller(arena):
    cfg = briq.LearnerConfig(briq.Ch4Task(arena=arena, rulebase=briq.load_rulebase("reward_ch4")))
    params = protocol.ControllerParams(CH4, "ch4", cfg, seed=1)
    return params, protocol.ControllerState(briq.init_learner(cfg))


def answer(params, state, raw):
    """briq's own controller on one line: (new state, reply); a bad line raises BAD_MESSAGE."""
    msg = protocol.parse_message(protocol.decode_line(raw), params.n_robots)
    return protocol.handle(params, state, msg, np.random.default_rng(0))


# ----------------------------------------------------------------------------- only valid values


def one_term_rulebase(term, universe):
    x, y = (briq.Variable(name, universe, (term,)) for name in "xy")
    return briq.RuleBase("one", (x,), y, (briq.Rule((term.name,), term.name),), universe[0])


@MANY
@given(term=bst.membership_terms(), smooth=bst.membership_terms("Near", (2.0, 3.0), smooth=True))
def test_membership_terms_are_valid_terms(term, smooth):
    assert briq.validate(one_term_rulebase(term, (-10.0, 10.0))) == []
    assert briq.validate(one_term_rulebase(smooth, (2.0, 3.0))) == []
    assert smooth.name == "Near"
    xs = smooth.params if smooth.shape != "points" else smooth.params[0::2]
    assert all(b - a >= 0.5 for a, b in itertools.pairwise(xs))  # smooth: no vertical edge


def test_membership_terms_reach_every_shape_and_a_vertical_edge():
    for shape in (*SHAPES, "points"):
        assert (
            find(bst.membership_terms(), lambda t, s=shape: t.shape == s, settings=FIND).shape
            == shape
        )
    tri = find(
        bst.membership_terms(),
        lambda t: t.shape == "triangle" and t.params[0] == t.params[1],
        settings=FIND,
    )
    assert tri.params[0] == tri.params[1]


@MANY
@given(rb=bst.rulebases())
def test_rulebases_are_valid_and_bounded(rb):
    assert briq.validate(rb) == []
    assert 1 <= len(rb.inputs) <= 3
    assert all(-10.0 <= v.universe[0] < v.universe[1] <= 15.0 for v in (*rb.inputs, rb.output))


@settings(max_examples=40, deadline=None, suppress_health_check=list(HealthCheck))
@given(data=st.data(), n=st.integers(1, 3))
def test_rulebases_have_the_inputs_asked_for(data, n):
    assert len(data.draw(bst.rulebases(n_inputs=n)).inputs) == n


@pytest.mark.parametrize("n", [0, -1, 1.5, "2"])
def test_rulebases_refuse_a_bad_input_count(n):
    with pytest.raises(
        ValueError, match=re.escape(f"n_inputs: expected a positive integer or None, got {n!r}")
    ):
        find(bst.rulebases(n_inputs=n), lambda rb: True)


@MANY
@given(arena=bst.arenas())
def test_arenas_pass_the_arena_validator_and_its_loader(arena):
    assert briq.validate_arena(arena) == []
    as_dict = {
        "name": arena.name,
        "size_mm": list(arena.size_mm),
        "grid": list(arena.grid),
        "walls": [list(w) for w in arena.walls],
        "restricted": [{"x": [i, i], "y": [j, j]} for i, j in sorted(arena.restricted)],
        "goal": [{"x": [i, i], "y": [j, j]} for i, j in sorted(arena.goal)],
        "subgoals": [{"area": a, "x": x, "y": y} for a, x, y in arena.subgoals],
        "transitions": [
            {"from": t.from_area, "to": t.to_area, "axis": t.axis, "op": t.op, "value": t.value}
            for t in arena.transitions
        ],
        "start_area": arena.start_area,
        "insect_start": list(arena.insect_start),
        "robot_start": list(arena.robot_start),
    }
    assert briq.arena_from_dict(as_dict) == arena


@settings(max_examples=150, deadline=None, suppress_health_check=list(HealthCheck))
@given(data=st.data())
def test_observations_are_a_stream_briqs_controller_takes(data):
    """Each message passes the schema-level parser, the observation check after the one
    before, and briq's own controller (on a generated arena), without an error."""
    arena = data.draw(st.one_of(st.just(MAZE), bst.arenas()))
    stream = data.draw(bst.observations(arena))
    params, state = controller(arena)
    last_t = None
    for msg in stream:
        parsed = protocol.parse_message(msg)
        briq.check_observation(parsed.observation, last_t, arena.size_mm)
        state, reply = answer(params, state, briq.codec.dumps(msg).encode())
        assert reply["type"] in ("actions", "episode_end")
        last_t = msg["t"]
    ts = [m["t"] for m in stream]
    assert ts == sorted(ts)
    assert len({m["robots"][0]["id"] for m in stream}) == 1


@MANY
@given(raw=bst.protocol_lines(valid=True))
def test_valid_protocol_lines_are_taken_by_briqs_controller(raw):
    params, state = controller(MAZE)
    _, reply = answer(params, state, raw)
    assert reply["type"] != "error"
    assert b"\n" not in raw


@settings(max_examples=500, deadline=None, suppress_health_check=list(HealthCheck))
@given(raw=bst.protocol_lines(valid=False), prior=bst.observations(MAZE, max_size=3))
def test_bad_protocol_lines_are_refused_whatever_came_before(raw, prior):
    params, state = controller(MAZE)
    for msg in prior:
        state, _ = answer(params, state, briq.codec.dumps(msg).encode())
    with pytest.raises(protocol.BAD_MESSAGE):
        answer(params, state, raw)
    assert b"\n" not in raw


@MANY
@given(learner=bst.learner_states("ch4"), data=st.data())
def test_learner_states_survive_the_state_file_check_and_take_a_step(learner, data):
    cfg = briq.LearnerConfig()
    saved = briq.learner_to_dict(learner, cfg)
    back = briq.learner_from_dict(saved, cfg)
    assert briq.learner_to_dict(back, cfg) == saved
    assert learner.successes + learner.failures + learner.aborted <= learner.episode
    assert np.isfinite(learner.q).all() and not learner.q.flags.writeable
    if learner.outcome is not None:
        back = briq.end_episode(cfg, back, learner.outcome)
    after = max(
        (
            t
            for t in (learner.episode_start_t, learner.pending and learner.pending.at.t)
            if t is not None
        ),
        default=0.0,
    )
    obs = data.draw(bst.observations(MAZE, max_size=1))[0]
    msg = protocol.parse_message({**obs, "t": after + obs["t"], "spray_start": None})
    briq.step(cfg, back, msg.observation, np.random.default_rng(0))


def test_learner_states_follow_the_config_they_are_given():
    arena = find(bst.arenas(), lambda a: len(a.areas()) >= 2, settings=FIND)
    cfg = briq.LearnerConfig(briq.Ch4Task(arena=arena))
    learner = find(bst.learner_states(config=cfg), lambda s: s.pending is not None, settings=FIND)
    assert learner.area in arena.areas()
    w, h = arena.size_mm
    assert 0.0 <= learner.pending.at.insect[0] <= w and 0.0 <= learner.pending.at.insect[1] <= h


# ----------------------------------------------------------------------------- the edges


def test_observations_reach_the_platform_edge():
    w, _ = MAZE.size_mm

    def on_edge(obs):
        return any(o["insect"]["x"] == w or o["robots"][0]["y"] == 0.0 for o in obs)

    assert on_edge(find(bst.observations(MAZE), on_edge, settings=FIND))


def test_observations_reach_a_heading_on_a_sector_boundary():
    stream = find(
        bst.observations(MAZE),
        lambda obs: any(o["insect"]["heading"] == 22.5 for o in obs),
        settings=FIND,
    )
    heading = next(o["insect"]["heading"] for o in stream if o["insect"]["heading"] == 22.5)
    assert briq.sector8(heading) == 1  # exactly 22.5° is still sector 1 (SPEC.md §3)


def test_observations_reach_a_repeated_time():
    stream = find(
        bst.observations(MAZE),
        lambda obs: len(obs) >= 2 and obs[0]["t"] == obs[1]["t"],
        settings=FIND,
    )
    assert stream[0]["t"] == stream[1]["t"]


def test_arenas_reach_a_start_on_the_platform_edge():
    arena = find(bst.arenas(), lambda a: a.insect_start[0] == a.size_mm[0], settings=FIND)
    assert (
        briq.location_cell(arena.insect_start[0], arena.insect_start[1], arena)[0]
        == arena.grid[0] - 1
    )


def test_rulebases_reach_an_empty_aggregate():
    rb, xs = find(
        bst.rulebases().flatmap(lambda rb: st.tuples(st.just(rb), bst.inputs_for(rb))),
        lambda p: briq.explain(p[0], *p[1]).empty,
        settings=FIND,
    )
    assert briq.evaluate(rb, *xs) == rb.default  # no rule fired: the declared default, no NaN


@pytest.mark.filterwarnings("ignore:Generating overly large repr")
@pytest.mark.parametrize(
    ("kind", "seen"),
    [
        ("a NaN token", lambda b: b'"t":NaN' in b or b":NaN," in b or b":NaN}" in b),
        ("a number no float holds", lambda b: b"1e400" in b or b"9" * 400 in b),
        ("non-UTF-8 bytes", lambda b: b.startswith(b"\xff")),
        ("deep nesting", lambda b: b.startswith(b"[" * 101)),
        ("a line over 1 MiB", lambda b: len(b) > protocol.MAX_LINE_BYTES),
        ("a wrong type", lambda b: b'"x":"' in b or b'"t":true' in b or b'"t":false' in b),
        ("a duplicate key", lambda b: b.endswith(b',"type":"hello"}')),
    ],
)
def test_bad_protocol_lines_reach_every_kind(kind, seen):
    assert seen(find(bst.protocol_lines(valid=False), seen, settings=FIND)), kind


# ----------------------------------------------------------------------------- the rest


@pytest.mark.parametrize(
    "make",
    [
        lambda: bst.observations(MAZE, task="ch6"),
        lambda: bst.protocol_lines(task="ch6"),
        lambda: bst.learner_states("ch6"),
    ],
)
def test_an_unknown_task_is_refused_by_name(make):
    with pytest.raises(
        ValueError, match=re.escape("task: unknown task 'ch6' (briq.testing knows: ch4, ch5)")
    ):
        find(make(), lambda v: True)


def test_import_briq_does_not_import_hypothesis_or_briq_testing():
    code = "import sys, briq, briq.cli.main; print(sorted(m for m in ('hypothesis', 'jsonschema', 'briq.testing') if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_headings_cover_every_sector_boundary():
    boundaries = {k * 22.5 for k in range(-16, 33)}
    seen = set()
    for b in sorted(boundaries):
        seen.add(find(bst.headings, lambda h, b=b: h == b, settings=FIND))
    assert seen == boundaries
    assert all(math.isfinite(h) for h in seen)


# ----------------------------------------------------------------------------- chapter 5 (#13)

CH5 = briq.load_arena("arena_ch5")


def team_controller(arena):
    cfg = briq.TeamConfig(briq.Ch5Task(arena=arena, rulebase=briq.load_rulebase("reward_ch5")))
    params = protocol.ControllerParams(CHAPTER5, "ch5", cfg, seed=1)
    return params, protocol.ControllerState(briq.init_team(cfg))


@settings(max_examples=100, deadline=None, suppress_health_check=list(HealthCheck))
@given(data=st.data())
def test_ch5_observations_carry_two_distinct_robots_briqs_team_takes(data):
    stream = data.draw(bst.observations(CH5, task="ch5"))
    params, state = team_controller(CH5)
    for msg in stream:
        assert len(msg["robots"]) == 2
        state, reply = answer(params, state, briq.codec.dumps(msg).encode())
        assert reply["type"] in ("actions", "episode_end")
        if reply["type"] == "actions":
            assert len(reply["actions"]) == 2
    assert len({tuple(r["id"] for r in m["robots"]) for m in stream}) == 1


@settings(max_examples=300, deadline=None, suppress_health_check=list(HealthCheck))
@given(
    raw=bst.protocol_lines(valid=False, task="ch5"),
    prior=bst.observations(CH5, task="ch5", max_size=2),
)
def test_bad_ch5_lines_are_refused_by_briqs_team(raw, prior):
    params, state = team_controller(CH5)
    for msg in prior:
        state, _ = answer(params, state, briq.codec.dumps(msg).encode())
    with pytest.raises(protocol.BAD_MESSAGE):
        answer(params, state, raw)


def test_ch5_bad_lines_include_a_missing_robot_and_a_twin():
    def robots(raw):
        try:
            msg = briq.codec.loads(raw)
        except (briq.codec.JsonError, UnicodeDecodeError):
            return None
        r = msg.get("robots") if isinstance(msg, dict) else None
        return r if isinstance(r, list) and all(isinstance(x, dict) for x in r) else None

    def one(raw):
        r = robots(raw)
        return r is not None and len(r) == 1

    def twin(raw):
        r = robots(raw)
        return r is not None and len(r) == 3 and r[2].get("id") == r[0].get("id")

    assert find(bst.protocol_lines(valid=False, task="ch5"), one, settings=FIND)
    assert find(bst.protocol_lines(valid=False, task="ch5"), twin, settings=FIND)
