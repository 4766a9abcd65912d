"""Hypothesis strategies for briq's data: rule bases, arenas, observations, protocol lines.

Each strategy that says "valid" generates only values that the validator it
targets accepts (``briq.validate``, ``briq.validate_arena``,
``briq.protocol.parse_message`` with ``briq.check_observation``,
``briq.learner_from_dict``), and reaches their edges: breakpoints on a dyadic
grid (often coincident), poses on the platform's edge, headings on the 22.5°
sector boundaries, rule bases with inputs where no rule fires.

>>> from hypothesis import given
>>> import briq
>>> from briq.testing import strategies as bst
>>> @given(bst.arenas())
... def test_arena(arena):
...     assert not briq.validate_arena(arena)
>>> test_arena()

Needs the ``testing`` extra (``pip install "briq[testing]"``).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from hypothesis import assume
from hypothesis import strategies as st

from briq import codec
from briq.agents.tabular import Learner, LearnerConfig, Pending
from briq.agents.team import TeamConfig
from briq.chapters import THESIS as CHAPTERS
from briq.fuzzy.rulebase import Rule, RuleBase, Term, Variable, validate
from briq.geometry.arena import Arena, Transition, load_arena, location_cell, validate_arena
from briq.protocol.chapter import Setup
from briq.protocol.messages import MAX_LINE_BYTES, id_key
from briq.tasks.observation import RESULTS, Snapshot

TASKS = ("ch4", "ch5")
"""The tasks whose observations and lines these strategies know (learner states: ch4)."""
ROBOTS = {"ch4": 1, "ch5": TeamConfig().n_robots}
"""How many robots each task's observations carry."""
ARENAS = {task: CHAPTERS[task].configure(task, Setup()).task.arena.name for task in TASKS}
"""Each task's default arena (the mode's own, as its chapter configures it)."""


def check_task(task: str) -> str:
    """``task`` if briq.testing knows it, else a ValueError naming the known ones."""
    if task not in TASKS:
        raise ValueError(f"task: unknown task {task!r} (briq.testing knows: {', '.join(TASKS)})")
    return task


# ----------------------------------------------------------------------------- rule bases

grid = st.integers(-40, 40).map(lambda k: k / 4.0)
"""Dyadic values in [-10, 10]: exact in binary, and often equal to one another (edges!)."""

_gap = st.integers(2, 12).map(lambda k: k / 4.0)


@st.composite
def _xs(draw: st.DrawFn, k: int, smooth: bool, lo: float, hi: float) -> list[float]:
    """k sorted breakpoints near [lo, hi]; smooth: at least 0.5 apart (no vertical edge)."""
    near = st.integers(math.floor(4 * lo) - 2, math.ceil(4 * hi) + 2).map(lambda k: k / 4.0)
    if not smooth:
        return sorted(draw(st.lists(near, min_size=k, max_size=k)))
    x = draw(near)
    out = [x]
    for _ in range(k - 1):
        x += draw(_gap)
        out.append(x)
    return out


@st.composite
def _terms(draw: st.DrawFn, name: str, lo: float, hi: float, smooth: bool = False) -> Term:
    shape = draw(st.sampled_from(["lshoulder", "rshoulder", "triangle", "trapezoid", "points"]))
    n = {"lshoulder": 2, "rshoulder": 2, "triangle": 3, "trapezoid": 4}.get(shape)
    if n is None:
        k = draw(st.integers(1, 5))
        xs = draw(_xs(k, smooth, lo, hi))
        mus = draw(st.lists(st.sampled_from([0.0, 0.25, 0.5, 0.75, 1.0]), min_size=k, max_size=k))
        params = tuple(v for pair in zip(xs, mus, strict=True) for v in pair)
    else:
        params = tuple(draw(_xs(n, smooth, lo, hi)))
    return Term(name, shape, params)


def _term_problems(term: Term, universe: tuple[float, float]) -> list[str]:
    """What ``validate`` says of a rule base made of this one term (input and output)."""
    var = Variable("x", universe, (term,))
    out = Variable("y", universe, (term,))
    rb = RuleBase("t", (var,), out, (Rule((term.name,), term.name),), universe[0])
    return validate(rb)


def membership_terms(
    name: str = "T", universe: tuple[float, float] = (-10.0, 10.0), *, smooth: bool = False
) -> st.SearchStrategy[Term]:
    """Valid membership terms of every shape, for a variable over ``universe``.

    Breakpoints are quarter-integers near the universe, so vertical edges and
    coincident points come often; ``smooth=True`` keeps them at least 0.5 apart.
    Valid means: ``briq.validate`` accepts the term in a variable over ``universe``
    (its parameters are in order and its support meets the universe).
    """
    lo, hi = universe
    return _terms(name, lo, hi, smooth).filter(lambda t: not _term_problems(t, universe))


_universes = st.tuples(st.integers(-10, 5), st.integers(1, 10)).map(
    lambda p: (float(p[0]), float(p[0] + p[1]))
)


@st.composite
def _variables(draw: st.DrawFn, name: str, smooth: bool = False) -> Variable:
    lo, hi = draw(_universes)
    n = draw(st.integers(1, 4))
    ts = tuple(draw(_terms(f"T{j}", lo, hi, smooth)) for j in range(n))
    return Variable(name, (lo, hi), ts)


@st.composite
def rulebases(
    draw: st.DrawFn, n_inputs: int | None = None, smooth: bool = False, dont_care: bool = True
) -> RuleBase:
    """Valid rule bases: ``n_inputs`` inputs (default 1–3), bounded universes, 1–12 rules.

    Inputs ``x0, x1, …``, output ``y``; universes within [-10, 15]; rules may leave
    the first input out (``dont_care``); the default is the output's low end or
    middle. Every one passes ``briq.validate``.
    """
    if n_inputs is not None and not (isinstance(n_inputs, int) and n_inputs >= 1):
        raise ValueError(f"n_inputs: expected a positive integer or None, got {n_inputs!r}")
    n_in = n_inputs if n_inputs is not None else draw(st.integers(1, 3))
    ins = tuple(draw(_variables(f"x{i}", smooth)) for i in range(n_in))
    out = draw(_variables("y", smooth))
    combos = list(itertools.product(*[[t.name for t in v.terms] for v in ins]))
    chosen = draw(st.lists(st.sampled_from(combos), min_size=1, max_size=min(12, len(combos) * 2)))
    rules = []
    for c in chosen:
        ante = tuple(
            None if dont_care and len(c) > 1 and draw(st.booleans()) and k == 0 else t
            for k, t in enumerate(c)
        )
        rules.append(Rule(ante, draw(st.sampled_from([t.name for t in out.terms]))))
    default = draw(st.sampled_from([out.universe[0], 0.5 * (out.universe[0] + out.universe[1])]))
    rb = RuleBase("gen", ins, out, tuple(rules), default)
    assume(not validate(rb))
    return rb


@st.composite
def inputs_for(draw: st.DrawFn, rb: RuleBase) -> tuple[float, ...]:
    """One input per variable of ``rb``: mostly inside its universe, sometimes on a grid
    point or up to 1 outside (briq clamps those)."""
    xs = []
    for v in rb.inputs:
        lo, hi = v.universe
        xs.append(draw(st.one_of(grid, st.floats(lo - 1.0, hi + 1.0, allow_nan=False))))
    return tuple(xs)


# ----------------------------------------------------------------------------- arenas


def _rects(nx: int, ny: int) -> st.SearchStrategy[frozenset[tuple[int, int]]]:
    """A union of 0–3 inclusive cell rectangles inside the nx × ny grid."""

    @st.composite
    def rect(draw: st.DrawFn) -> frozenset[tuple[int, int]]:
        x0, x1 = sorted(draw(st.lists(st.integers(0, nx - 1), min_size=2, max_size=2)))
        y0, y1 = sorted(draw(st.lists(st.integers(0, ny - 1), min_size=2, max_size=2)))
        return frozenset((i, j) for i in range(x0, x1 + 1) for j in range(y0, y1 + 1))

    return st.lists(rect(), max_size=3).map(lambda rs: frozenset().union(*rs))


@st.composite
def _point(draw: st.DrawFn, w: float, h: float) -> tuple[float, float]:
    """A point on the [0, w] x [0, h] platform, its corners and edges included."""

    def coord(top: float) -> st.SearchStrategy[float]:
        return st.one_of(st.sampled_from([0.0, top, top / 2]), st.floats(0.0, top))

    return draw(coord(w)), draw(coord(h))


headings = st.one_of(
    st.integers(-16, 32).map(lambda k: k * 22.5),  # the sector boundaries and centres
    st.floats(-720.0, 720.0, allow_nan=False),
)
"""Headings in degrees: every multiple of 22.5° in [-360, 720], and any float in [-720, 720]."""


@st.composite
def arenas(draw: st.DrawFn, max_areas: int = 4) -> Arena:
    """Valid arenas, built by the rules of ``briq.validate_arena`` (not copies of shipped ones).

    A platform of 100–4000 mm a side (often 256, 1024 or 2200), a 1–32 × 1–32 grid,
    restricted and goal cells as rectangles (apart; the goal non-empty), 1–
    ``max_areas`` areas with sub-goals on the platform, transitions between them,
    walls, and start poses on the platform (the insect's outside restricted and goal
    cells).
    """
    side = st.one_of(st.sampled_from([256.0, 1024.0, 2200.0]), st.floats(100.0, 4000.0))
    w, h = draw(side), draw(side)
    nx, ny = draw(st.integers(1, 32)), draw(st.integers(1, 32))
    assume(nx * ny >= 2)  # one cell for the goal, one for the insect to start in
    arena0 = Arena(
        "gen", (w, h), (nx, ny), (), frozenset(), frozenset(), (), (), 1, (0, 0, 0), (0, 0, 0)
    )
    insect_xy = draw(_point(w, h))
    start_cell = location_cell(insect_xy[0], insect_xy[1], arena0)
    goal = draw(_rects(nx, ny).filter(bool)) - {start_cell}
    assume(goal)
    restricted = draw(_rects(nx, ny)) - goal - {start_cell}
    n_areas = draw(st.integers(1, max_areas))
    areas = draw(st.permutations(range(1, max_areas + 3)))[:n_areas]
    subgoals = tuple((a, *draw(_point(w, h))) for a in areas)
    transitions = tuple(
        draw(
            st.lists(
                st.builds(
                    Transition,
                    st.sampled_from(areas),
                    st.sampled_from(areas),
                    st.sampled_from(["x", "y"]),
                    st.sampled_from(["<", ">"]),
                    st.integers(-1, max(nx, ny)),
                ),
                max_size=2 * n_areas,
            )
        )
    )
    walls = tuple(
        draw(st.lists(st.tuples(*[st.floats(0.0, w), st.floats(0.0, h)] * 2), max_size=3))
    )
    arena = Arena(
        name=draw(st.sampled_from(["gen", "maze", "platform_1"])),
        size_mm=(w, h),
        grid=(nx, ny),
        walls=walls,
        restricted=restricted,
        goal=goal,
        subgoals=subgoals,
        transitions=transitions,
        start_area=draw(st.sampled_from(areas)),
        insect_start=(*insect_xy, draw(headings)),
        robot_start=(*draw(_point(w, h)), draw(headings)),
    )
    assume(not validate_arena(arena))
    return arena


# ----------------------------------------------------------------------------- observations

_robot_ids = st.one_of(st.sampled_from(["r1", "epuck1", 0, 7]), st.text(min_size=1, max_size=8))
_dt = st.one_of(st.just(0.0), st.sampled_from([0.5, 1.0, 8.0]), st.floats(0.0, 60.0))


def _pose_dict(xy: tuple[float, float], heading: float) -> dict[str, float]:
    return {"x": xy[0], "y": xy[1], "heading": heading}


def _robot_dicts(draw: st.DrawFn, ids: Sequence[Any], w: float, h: float) -> list[dict[str, Any]]:
    return [{"id": rid, **dict(zip("xy", draw(_point(w, h)), strict=True))} for rid in ids]


@st.composite
def _next_observation(
    draw: st.DrawFn, arena: Arena, last_t: float | None, robot_ids: Sequence[Any]
) -> dict[str, Any]:
    """One valid observation message after time ``last_t``, for robots called ``robot_ids``."""
    w, h = arena.size_mm
    t0 = last_t if last_t is not None else draw(st.sampled_from([0.0, 12.5, 1e6]))
    t_spray = t0 + draw(_dt)
    t = t_spray + draw(_dt)
    robots = _robot_dicts(draw, robot_ids, w, h)
    for robot in robots:
        if draw(st.booleans()):
            robot["heading"] = draw(headings)
    msg: dict[str, Any] = {
        "type": "observation",
        "t": t,
        "insect": _pose_dict(draw(_point(w, h)), draw(headings)),
        "robots": robots,
    }
    if draw(st.booleans()):
        msg["spray_start"] = {
            "t": t_spray,
            "insect": _pose_dict(draw(_point(w, h)), draw(headings)),
            "robots": _robot_dicts(draw, robot_ids, w, h),
        }
    if draw(st.integers(0, 3)) == 0:
        msg["id"] = draw(st.one_of(st.integers(0, 10**6), st.text(max_size=6)))
    return msg


def robot_ids(task: str) -> st.SearchStrategy[tuple[Any, ...]]:
    """Distinct robot ids, as many as ``task``'s observations carry (ids equal as JSON
    numbers, such as 1 and 1.0, count as one)."""
    n = ROBOTS[check_task(task)]
    return st.lists(_robot_ids, min_size=n, max_size=n, unique_by=id_key).map(tuple)


@st.composite
def observations(
    draw: st.DrawFn, arena: Arena, task: str = "ch4", *, min_size: int = 1, max_size: int = 10
) -> list[dict[str, Any]]:
    """A valid stream of observation messages (JSON-ready dicts, in the protocol's form).

    The task's robots (one for ch4, two for ch5) with the same ids throughout; every
    position on ``arena``'s platform (its
    edges and corners often); headings on the 22.5° boundaries often; ``t`` never
    decreasing, repeats included; ``spray_start`` (when present) between the
    previous observation and this one; an ``id`` sometimes. Each message passes
    ``briq.protocol.parse_message`` and then ``briq.check_observation`` after the
    one before it.
    """
    ids = draw(robot_ids(task))
    out: list[dict[str, Any]] = []
    last_t = None
    for _ in range(draw(st.integers(min_size, max_size))):
        out.append(draw(_next_observation(arena, last_t, ids)))
        last_t = out[-1]["t"]
    return out


# ----------------------------------------------------------------------------- protocol lines


def _line(value: Any) -> bytes:
    return codec.dumps(value).encode("utf-8")


def _valid_lines(arena: Arena, task: str) -> st.SearchStrategy[bytes]:
    msg_ids = st.one_of(st.integers(-(10**9), 10**9), st.text(max_size=8))
    hello = st.one_of(
        st.just({"type": "hello"}), st.builds(lambda i: {"type": "hello", "id": i}, msg_ids)
    )
    end = st.builds(
        lambda r, why: {"type": "episode_end", "result": r, **why},
        st.sampled_from(RESULTS),
        st.one_of(
            st.just({}), st.builds(lambda s: {"reason": s}, st.none() | st.text(max_size=20))
        ),
    )
    obs = robot_ids(task).flatmap(lambda ids: _next_observation(arena, None, ids))
    return st.one_of(obs, obs, hello, end).map(_line)


_NUMBER_FIELDS = ("t", "insect.x", "insect.y", "insect.heading", "robots.0.x", "robots.0.y")


def _set(msg: dict[str, Any], path: str, value: Any) -> dict[str, Any]:
    """A deep copy of ``msg`` with the field at the dotted ``path`` set to ``value``."""
    out: Any = codec.loads(codec.dumps(msg))
    node = out
    *head, last = path.split(".")
    for k in head:
        node = node[int(k)] if isinstance(node, list) else node[k]
    if isinstance(node, list):
        node[int(last)] = value
    else:
        node[last] = value
    return dict(out)


def _splice(msg: dict[str, Any], path: str, token: str) -> bytes:
    """``msg`` as a line with the number at ``path`` replaced by a raw JSON token."""
    marker = "__briq_token__"
    return _line(_set(msg, path, marker)).replace(f'"{marker}"'.encode(), token.encode())


_OVER_LONG = b'{"type":"hello","pad":"' + b"x" * MAX_LINE_BYTES + b'"}'


def bad_lines_of(
    good: st.SearchStrategy[dict[str, Any]], fields: tuple[str, ...] = ("t",)
) -> st.SearchStrategy[bytes]:
    """Lines every mode's controller answers with an error reply, whatever came before:
    the protocol's own (not JSON or UTF-8, not an object, a wrong or missing type, a bad
    ``id`` or ``episode_end`` result, duplicate keys, nesting, the size limit) and
    ``good`` observations broken in ways no mode takes (a number in ``fields`` made NaN,
    infinite, too big or of another type; ``t`` or ``robots`` missing; no robots)."""
    field = st.sampled_from(fields)
    wrong_types = st.one_of(
        st.text(max_size=5), st.booleans(), st.none(), st.just([1.0]), st.just({"v": 1})
    )
    tokens = st.sampled_from(
        ["NaN", "Infinity", "-Infinity", "1e400", "-1e400", "9" * 400, "nan", "0x10", "1.",
         "+1", "01"]
    )  # fmt: skip
    depth = st.integers(101, 3000)
    return st.one_of(
        # not JSON, not UTF-8, not an object
        st.binary(max_size=40).filter(lambda b: b"\n" not in b and not _is_json(b)),
        st.binary(min_size=1, max_size=20).map(lambda b: b"\xff" + b.replace(b"\n", b"")),
        st.sampled_from([b"", b" ", b"\t", b"{", b"}", b'{"type": "hello"', b"null", b"[]"]),
        st.one_of(st.integers(), st.text(max_size=10), st.lists(st.integers(), max_size=3)).map(
            _line
        ),
        # wrong or missing type
        st.sampled_from([{}, {"type": "Observation"}, {"type": 1}, {"type": None}, {"t": 1.0}]).map(
            _line
        ),
        st.text(max_size=10)
        .filter(lambda s: s not in ("hello", "observation", "episode_end"))
        .map(lambda s: _line({"type": s})),
        # a number that is NaN, infinite, too big for a float, or not a number at all
        st.builds(_splice, good, field, tokens),
        st.builds(lambda m, f, v: _line(_set(m, f, v)), good, field, wrong_types),
        # a missing field, an empty or wrong robot list
        st.builds(lambda m, f: _line(_drop(m, f)), good, st.sampled_from(["t", "robots"])),
        st.builds(
            lambda m, v: _line({**m, "robots": v}), good, st.sampled_from([[], {}, "r1", [1]])
        ),
        st.builds(lambda m, v: _line({**m, "id": v}), good, st.sampled_from([True, None, [1], {}])),
        # episode_end with a result briq does not know
        st.builds(
            lambda r: _line({"type": "episode_end", "result": r}),
            st.one_of(st.none(), st.text(max_size=8).filter(lambda s: s not in RESULTS)),
        ),
        # duplicate keys, nesting deeper than the codec's limit, a line over the size limit
        st.builds(lambda m: _line(m)[:-1] + b',"type":"hello"}', good),
        depth.map(lambda d: b"[" * d + b"]" * d),
        depth.map(lambda d: b'{"type":"hello","x":' + b"[" * d + b"]" * d + b"}"),
        st.just(_OVER_LONG),
    )


def _bad_lines(arena: Arena, task: str) -> st.SearchStrategy[bytes]:
    w, h = arena.size_mm
    good = robot_ids(task).flatmap(lambda ids: _next_observation(arena, None, ids))
    n = ROBOTS[task]
    off_platform = st.one_of(
        st.floats(-1e308, -1e-300), st.floats(max(w, h) * 1.0000001 + 1e-9, 1e308)
    )
    return st.one_of(
        bad_lines_of(good, _NUMBER_FIELDS + tuple(f"robots.{n - 1}.{c}" for c in "xy")),
        # a position off the platform, the insect missing
        st.builds(
            lambda m, f, v: _line(_set(m, f, v)),
            good,
            st.sampled_from(["insect.x", "insect.y", "robots.0.x", "robots.0.y"]),
            off_platform,
        ),
        st.builds(lambda m: _line(_drop(m, "insect")), good),
        # one robot too many or too few, two robots with one id
        st.builds(lambda m: _line({**_drop(m, "spray_start"), "robots": m["robots"][:-1]}), good)
        if n > 1
        else st.nothing(),
        st.builds(
            lambda m: _line({**_drop(m, "spray_start"), "robots": [*m["robots"], m["robots"][0]]}),
            good,
        ),
    )


def _drop(msg: dict[str, Any], key: str) -> dict[str, Any]:
    return {k: v for k, v in msg.items() if k != key}


def _is_json(raw: bytes) -> bool:
    try:
        codec.loads(raw)
    except (codec.JsonError, UnicodeDecodeError):
        return False
    return True


def protocol_lines(
    valid: bool = True, *, arena: Arena | None = None, task: str = "ch4"
) -> st.SearchStrategy[bytes]:
    """Lines of ``briq step``'s protocol as bytes, without the newline.

    ``valid=True``: lines any conforming controller must answer without an error
    when it is the first line of a session: ``hello``, ``episode_end``, and
    observations on ``arena``'s platform (default: the task's, ``maze_ch4``).

    ``valid=False``: lines every conforming controller must answer with an error
    reply, whatever came before: not JSON, not UTF-8, blank, not an object, a
    wrong, missing or unknown type, a number that is NaN, ±Infinity, too big for a
    float (``1e400``, 400 digits) or of the wrong type, a position off the platform,
    a missing field, an empty robot list, a robot too many or too few, two robots with
    one id, a bad ``id``, duplicate keys, nesting deeper than 100 levels, a line over
    the 1 MiB limit. ``task`` ``"ch5"`` draws two robots (default arena ``arena_ch5``).
    """
    check_task(task)
    if arena is None:
        arena = load_arena(ARENAS[task])
    return _valid_lines(arena, task) if valid else _bad_lines(arena, task)


# ----------------------------------------------------------------------------- learner states

_q_values = st.one_of(
    st.sampled_from([0.0, -0.0, 1.0, -1.0]), st.floats(-1e6, 1e6, allow_nan=False)
)


@st.composite
def learner_states(
    draw: st.DrawFn, task: str = "ch4", *, config: LearnerConfig | None = None
) -> Learner:
    """Valid learner states for ``config`` (default: ``LearnerConfig()``, chapter 4).

    A finite Q-table of the task's shape, counts that add up (successes, failures
    and aborted episodes no more than the episodes so far), an area of the arena,
    and either a pending action taken at poses on the platform or, once the step
    ended the episode, an outcome and nothing pending. Each survives
    ``briq.learner_from_dict(briq.learner_to_dict(state, config), config)``.
    """
    check_task(task)
    cfg = config if config is not None else LearnerConfig()
    t = cfg.task
    arena = t.arena
    w, h = arena.size_mm
    n_s, n_a = t.n_states, t.n_actions
    fill = draw(st.sampled_from(["zeros", "one value", "drawn"]))
    if fill == "zeros":
        q = np.zeros((n_s, n_a))
    elif fill == "one value":
        q = np.full((n_s, n_a), draw(_q_values))
    else:
        cells = draw(
            st.lists(
                st.tuples(st.integers(0, n_s - 1), st.integers(0, n_a - 1), _q_values), max_size=20
            )
        )
        q = np.zeros((n_s, n_a))
        for i, j, v in cells:
            q[i, j] = v
    q.setflags(write=False)
    episode = draw(st.integers(0, 10_000))
    ended = draw(st.integers(0, episode))
    successes = draw(st.integers(0, ended))
    failures = draw(st.integers(0, ended - successes))
    iteration = draw(st.integers(0, 10_000 if t.max_iterations is None else t.max_iterations))
    outcome = draw(st.sampled_from([None, None, "success", "failure"]))
    pending = None
    start_t = None
    if iteration > 0 or outcome is not None:
        start_t = draw(st.floats(0.0, 1e6))
    if outcome is None and iteration > 0 and draw(st.booleans()):
        at_t = start_t + draw(_dt) if start_t is not None else 0.0
        insect = (*draw(_point(w, h)), draw(headings))
        pending = Pending(
            Snapshot(at_t, (insect[0], insect[1], insect[2]), draw(_point(w, h))),
            draw(st.integers(0, n_s - 1)),
            draw(st.integers(0, n_a - 1)),
            draw(_point(w, h)),
        )
    return Learner(
        q=q,
        episode=episode,
        iteration=iteration,
        area=draw(st.sampled_from(arena.areas())),
        episode_start_t=start_t,
        pending=pending,
        outcome=outcome,
        successes=successes,
        failures=failures,
        aborted=ended - successes - failures,
        total_iterations=draw(st.integers(0, 100 * max(ended, 1))),
    )
