"""briq.sweeps: axes, designs, per-cell parameters, paired seeds, records, resuming, the summary."""

from __future__ import annotations

import math
import os
import random
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import briq
from briq import experiments, sim, stats
from briq.sweeps import (
    Axis,
    Cell,
    SweepError,
    design_cells,
    finished,
    parse_axis,
    plan_sweep,
    run_sweep,
    side_of,
    summary_rows,
    sweep,
    sweep_tasks,
)

# ----------------------------------------------------------------------------- axes


@pytest.mark.parametrize(
    ("text", "name", "values"),
    [
        ("insect.follow_speed_mm_s=15,30,60", "insect.follow_speed_mm_s", (15, 30, 60)),
        ("standoff_mm=200.5", "standoff_mm", (200.5,)),
        ("swap_unreactive=true,false", "swap_unreactive", (True, False)),
        (" robot.react_s = 3 , 6 ", "robot.react_s", (3, 6)),
        ("alpha=-1e-2,1E2", "alpha", (-0.01, 100.0)),
    ],
)
def test_parse_axis(text: str, name: str, values: tuple[Any, ...]) -> None:
    axis = parse_axis(text)
    assert axis == Axis(name, values)
    assert [type(v) for v in axis.values] == [type(v) for v in values]  # 15 stays an int


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("standoff_mm", "--set must be NAME=V1,V2,..., got 'standoff_mm'"),
        ("=1,2", "--set must be NAME=V1,V2,..., got '=1,2'"),
        ("standoff_mm=abc", "--set standoff_mm: value 'abc' is not a JSON number or true/false"),
        ("standoff_mm=1,,2", "--set standoff_mm: value '' is not a JSON number or true/false"),
        (
            "standoff_mm=1_000",
            "--set standoff_mm: value '1_000' is not a JSON number or true/false",
        ),
        ("standoff_mm=+15", "--set standoff_mm: value '+15' is not a JSON number or true/false"),
        ("standoff_mm=.5", "--set standoff_mm: value '.5' is not a JSON number or true/false"),
        ("standoff_mm=１５", "--set standoff_mm: value '１５' is not a JSON number or true/false"),
        ("max_iterations=99999999999999999999", "value '99999999999999999999' is beyond ±2^53"),
        ("standoff_mm=nan", "--set standoff_mm: value 'nan' is not a JSON number or true/false"),
        (
            "standoff_mm=1e400",
            "--set standoff_mm: value '1e400' is not a JSON number or true/false",
        ),
        ("standoff_mm=200,200", "standoff_mm: value 200 is given twice"),
        ("insect..x=1", "parameter name must be a dotted name, got 'insect..x'"),
    ],
)
def test_parse_axis_refuses(text: str, message: str) -> None:
    with pytest.raises(SweepError) as exc:
        parse_axis(text)
    assert message in str(exc.value)


def test_parse_axis_keeps_int_and_float_apart() -> None:
    """15 and 15.0 are two values (their records' bytes differ), not a duplicate."""
    assert parse_axis("x=15,15.0").values == (15, 15.0)


@pytest.mark.parametrize(
    ("name", "side"),
    [
        ("insect.follow_speed_mm_s", "sim"),
        ("odor.decay_per_s", "sim"),
        ("robot.react_s", "sim"),
        ("n_insects", "sim"),
        ("max_episode_s", "sim"),
        ("swap_unreactive", "sim"),
        ("standoff_mm", "learner"),
        ("alpha", "learner"),
        ("task.standoff_mm", "learner"),
    ],
)
def test_side_of(name: str, side: str) -> None:
    assert side_of(name) == side


# ----------------------------------------------------------------------------- designs


def test_grid_is_the_cartesian_product_first_axis_slowest() -> None:
    cells = design_cells([Axis("a", (1, 2)), Axis("b", (3, 4, 5))])
    assert [c.values for c in cells] == [
        (("a", 1), ("b", 3)), (("a", 1), ("b", 4)), (("a", 1), ("b", 5)),
        (("a", 2), ("b", 3)), (("a", 2), ("b", 4)), (("a", 2), ("b", 5)),
    ]  # fmt: skip
    assert [c.index for c in cells] == list(range(6))


def test_one_at_a_time_is_the_base_then_each_value_alone() -> None:
    axes = [Axis("a", (1, 2)), Axis("b", (3,))]
    cells = design_cells(axes, "one-at-a-time")
    assert [c.values for c in cells] == [(), (("a", 1),), (("a", 2),), (("b", 3),)]
    assert cells[0].columns(axes) == {"a": None, "b": None}
    assert cells[3].columns(axes) == {"a": None, "b": 3}


@given(st.lists(st.integers(1, 4), min_size=1, max_size=4))
def test_design_sizes(sizes: list[int]) -> None:
    axes = [Axis(f"p{i}", tuple(range(n))) for i, n in enumerate(sizes)]
    grid = design_cells(axes)
    assert len(grid) == math.prod(sizes)
    assert len({c.values for c in grid}) == len(grid)  # no cell twice
    assert all(tuple(k for k, _ in c.values) == tuple(a.name for a in axes) for c in grid)
    assert len(design_cells(axes, "one-at-a-time")) == 1 + sum(sizes)


def test_unknown_design() -> None:
    with pytest.raises(SweepError, match="design must be one of grid, one-at-a-time, got 'lhs'"):
        design_cells([Axis("a", (1,))], "lhs")


# ----------------------------------------------------------------------------- the plan


def test_cells_get_their_parameters_and_nothing_else() -> None:
    plan = plan_sweep(
        "ch4", {"insect.follow_speed_mm_s": [15, 60], "standoff_mm": [200]}, seeds=1, episodes=1
    )
    base_sim, base_task = sim.SimParams(), briq.Ch4Task()
    for params, configs, speed in zip(plan.params, plan.arms, (15.0, 60.0), strict=True):
        assert params.insect.follow_speed_mm_s == speed
        assert params.insect.walk_speed_mm_s == base_sim.insect.walk_speed_mm_s
        assert params.robot == base_sim.robot
        ((mode, cfg),) = configs
        assert mode == "ch4"
        assert cfg.task.standoff_mm == 200.0
        assert cfg.task.reward_mode == base_task.reward_mode == "fuzzy"
        assert cfg.schedules == briq.LearnerConfig().schedules


def test_ch5_cells_start_from_chapter_5s_simulator() -> None:
    plan = plan_sweep("ch5", {"robot.react_s": [3]}, modes=["ch5", "ch5-noshare"], seeds=1)
    assert plan.params[0].n_robots == 2 and plan.params[0].robot.react_s == 3.0
    assert [m for m, _ in plan.arms[0]] == ["ch5", "ch5-noshare"]
    assert [c.share for _, c in plan.arms[0]] == [True, False]
    assert plan.episodes == 30  # the thesis' 30 episodes per experiment


@pytest.mark.parametrize(
    ("chapter", "axes", "kw", "message"),
    [
        ("ch2", {"a": [1]}, {}, "chapter must be one of ch3, ch4, ch5, got 'ch2'"),
        ("ch4", {"standoff_mm": [-3]}, {}, "cell standoff_mm=-3: standoff_mm must be positive"),
        ("ch4", {"insect.nope": [1]}, {}, "cell insect.nope=1: insect.nope: unknown parameter"),
        ("ch4", {"foo": [1]}, {}, "cell foo=1: unknown config key 'foo'"),
        ("ch4", {"task.standoff_mm": [1]}, {}, "task.standoff_mm: not a simulator parameter"),
        (
            "ch4",
            {"n_robots": [2]},
            {},
            "cell n_robots=2: the controller drives 1 robot(s), the simulator's n_robots is 2",
        ),
        ("ch3", {"standoff_mm": [200]}, {}, "standoff_mm: chapter 3 runs scripted policies"),
        (
            "ch4",
            {"a": [1]},
            {"modes": ["ch5"]},
            "mode 'ch5' is not one of chapter ch4's (ch4, ch4-simple)",
        ),
        ("ch4", {"a": [1]}, {"seeds": 0}, "seeds must be an integer in [1, 2^53), got 0"),
        ("ch4", [Axis("a", (1,)), Axis("a", (2,))], {}, "a: the axis is given twice"),
        ("ch4", {"standoff_mm": 230}, {}, "standoff_mm: the values must be a list, got 230"),
        (
            "ch4",
            {"insect.c_half.x": [1], "insect.c_half": [0.4]},
            {},
            "insect.c_half: a value, and insect.c_half.x: a table inside it",
        ),
        ("ch4", {"standoff_mm": "230"}, {}, 'standoff_mm: the values must be a list, got "230"'),
    ],
)
def test_plan_refuses(chapter: str, axes: Any, kw: dict[str, Any], message: str) -> None:
    with pytest.raises(SweepError) as exc:
        plan_sweep(chapter, axes, **kw)
    assert message in str(exc.value)


# ----------------------------------------------------------------------------- running


@pytest.fixture(scope="module")
def small() -> Any:
    """Two cells x 3 seeds x 2 episodes of ch4 and ch4-simple, run once."""
    plan = plan_sweep(
        "ch4", {"insect.follow_speed_mm_s": [20, 40]}, modes=["ch4", "ch4-simple"],
        seeds=3, episodes=2, seed=5,
    )  # fmt: skip
    return plan, run_sweep(plan)


def test_a_cell_is_an_experiment_on_the_same_seeds(small: Any) -> None:
    """Differential: cell c of a sweep is `briq.experiment` on that cell's parameters and
    root seed, record for record (the paired design across cells)."""
    plan, result = small
    for c in plan.cells:
        configs = dict(plan.arms[c.index])
        runs = experiments.experiment(configs, plan.params[c.index], seeds=3, episodes=2, seed=5)
        theirs = experiments.records(runs)
        mine = [r for r in result.records if r["cell"] == c.index]
        cols = {"cell": c.index, **c.columns(plan.axes), "sweep": plan.fingerprint, "root_seed": 5}
        assert mine == [{**cols, **r} for r in theirs]


def test_records_are_ordered_and_complete(small: Any) -> None:
    plan, result = small
    keys = [
        (r["cell"], r["seed"], plan.modes.index(r["mode"]), r["episode"]) for r in result.records
    ]
    assert keys == sorted(keys)
    assert len(keys) == len(set(keys)) == 2 * 3 * 2 * 2
    assert set(result.by_task) == {(c, s) for c in range(2) for s in range(3)}


def test_seeds_are_paired_across_cells(small: Any) -> None:
    """Seed i draws the same insect pool in every cell: the first episode's insect
    reactivity (drawn before any parameter of the cells acts) is the same."""
    _plan, result = small
    first = {(r["cell"], r["seed"]): r["reactivity"] for r in result.records
             if r["episode"] == 0 and r["mode"] == "ch4"}  # fmt: skip
    for s in range(3):
        assert first[(0, s)] == first[(1, s)]
    assert len({first[(0, s)] for s in range(3)}) == 3  # and the seeds differ


def test_results_do_not_depend_on_the_executor(small: Any) -> None:
    plan, result = small
    order: list[tuple[int, int]] = []
    with ThreadPoolExecutor(max_workers=3) as pool:
        threaded = run_sweep(plan, executor=pool, on_task=lambda d: order.append(d.key))
    assert threaded.records == result.records
    assert sorted(order) == sorted(result.by_task)


def test_resume_runs_only_the_rest_and_gives_the_same_records(small: Any) -> None:
    plan, result = small
    keep = {(0, 1), (1, 2)}
    done = {k: v for k, v in result.by_task.items() if k in keep}
    ran: list[tuple[int, int]] = []
    resumed = run_sweep(plan, done=done, on_task=lambda d: ran.append(d.key))
    assert sorted(ran) == sorted(set(result.by_task) - keep)
    assert resumed.records == result.records


def test_a_longer_sweep_extends_a_shorter_one(small: Any) -> None:
    """Seeds 0..2 of a 4-seed sweep are the 3-seed sweep's: --seeds extends, re-runs nothing."""
    _plan, result = small
    longer = plan_sweep(
        "ch4", {"insect.follow_speed_mm_s": [20, 40]}, modes=["ch4", "ch4-simple"],
        seeds=4, episodes=2, seed=5,
    )  # fmt: skip
    done = finished(longer, result.records)
    assert set(done) == set(result.by_task)
    ran: list[tuple[int, int]] = []
    out = run_sweep(longer, done=done, on_task=lambda d: ran.append(d.key))
    assert sorted(ran) == [(0, 3), (1, 3)]
    assert [r for r in out.records if r["seed"] < 3] == result.records


# ----------------------------------------------------------------------------- finished()


@given(st.data())
def test_finished_keeps_exactly_the_complete_pairs(small: Any, data: st.DataObject) -> None:
    """Any subset of finished tasks, journalled in any order, then a last task cut short
    anywhere: finished() gives back that subset, record for record."""
    plan, result = small
    keys = sorted(result.by_task)
    subset = data.draw(st.lists(st.sampled_from(keys), unique=True), label="finished")
    order = data.draw(st.permutations(subset), label="order")
    journal = [r for k in order for r in result.by_task[k]]
    rest = [k for k in keys if k not in subset]
    cut = None
    if rest and data.draw(st.booleans(), label="cut short"):
        cut = data.draw(st.sampled_from(rest), label="cut task")
        torn = data.draw(st.integers(1, len(result.by_task[cut]) - 1), label="records kept")
        journal += list(result.by_task[cut][:torn])
    done = finished(plan, journal)
    assert set(done) == set(subset)
    for k in subset:
        assert done[k] == result.by_task[k]


def _refused(plan: Any, recs: list[dict[str, Any]], message: str) -> None:
    with pytest.raises(SweepError) as exc:
        finished(plan, recs)
    assert message in str(exc.value)


def test_finished_refuses_records_of_another_sweep(small: Any) -> None:
    plan, result = small
    recs = result.records
    one = recs[0]
    _refused(plan, [{**one, "root_seed": 6}], "record 1: root seed 6, this sweep's is 5")
    _refused(plan, [*recs[:3], {**recs[3], "insect.follow_speed_mm_s": 20.0}],
             "record 4: cell 0 has insect.follow_speed_mm_s=20 in this sweep, the record 20.0")  # fmt: skip
    _refused(plan, [{**one, "cell": 2}], "record 1: cell 2 is not one of this sweep's 0-1")
    _refused(plan, [{**one, "seed": 3}], "record 1: seed 3 is not in this sweep's 0-2")
    _refused(plan, [{**one, "episode": 2}], "record 1: episode 2 is not in this sweep's 0-1")
    _refused(plan, [{**one, "mode": "ch5"}], 'record 1: mode "ch5" is not one of ch4, ch4-simple')
    _refused(plan, [one, one], "record 2: cell 0, seed 0, mode ch4, episode 0 twice")
    extra = {**one, "note": 1}
    _refused(plan, [extra], "record 1: not a record of this sweep")
    _refused(plan, [[1, 2]], "record 1: not a record of this sweep, but [1,2]")


def test_finished_refuses_an_incomplete_pair_before_the_last(small: Any) -> None:
    """Only a write cut short, at the end, leaves a pair incomplete; elsewhere it means
    another sweep (other --episodes), and its records must not be dropped silently."""
    plan, result = small
    a, b = result.by_task[(0, 0)], result.by_task[(0, 1)]
    _refused(plan, [*a[:2], *b], "cell 0, seed 0 has 2 of 4 records and is not the last")


# ----------------------------------------------------------------------------- summary


def test_summary_by_hand() -> None:
    """Two seeds x 4 episodes: seed 0 wins episodes 2 and 3, seed 1 episode 3."""
    plan = plan_sweep("ch4", {"standoff_mm": [230]}, seeds=2, episodes=4, seed=0)
    wins = {(0, 2), (0, 3), (1, 3)}
    recs = [
        {"cell": 0, "standoff_mm": 230, "root_seed": 0, "mode": "ch4", "seed": s, "episode": e,
         "insect": 1, "outcome": "success" if (s, e) in wins else "failure", "reason": "goal",
         "iterations": 10 * (e + 1) + s, "lap_s": 100.0, "reactivity": 1.0}
        for s in range(2) for e in range(4)
    ]  # fmt: skip
    header, row = summary_rows(plan, recs)
    assert header[:4] == ["#", "standoff_mm", "mode", "success"]
    # Wilson for 3/8: (p + z²/2n ± z sqrt(p(1-p)/n + z²/4n²)) / (1 + z²/n), z = 1.959964
    z, n, p = 1.959963984540054, 8, 3 / 8
    centre, half = p + z * z / (2 * n), z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    lo, hi = (centre - half) / (1 + z * z / n), (centre + half) / (1 + z * z / n)
    blo, bhi = stats.bootstrap_mean_interval([0.5, 0.25], np.random.default_rng([0, 0, 0]))
    assert row == [
        "0", "230", "ch4", "37.5% (3/8)", f"[{100 * lo:.1f}, {100 * hi:.1f}]%",
        f"[{100 * blo:.1f}, {100 * bhi:.1f}]%",
        "0.0% / 75.0%",  # halves: episodes 0-1 won none of 4, episodes 2-3 three of 4
        "25.5",  # iterations 10, 20, 30, 40 and 11, 21, 31, 41
        "25.5",  # the first four episodes are all of them
    ]  # fmt: skip
    assert f"[{100 * lo:.1f}, {100 * hi:.1f}]%" == "[13.7, 69.4]%"


def test_one_at_a_time_summary_labels_the_cell() -> None:
    plan = plan_sweep("ch4", {"standoff_mm": [200]}, design="one-at-a-time", seeds=1, episodes=1)
    header, base, cell = summary_rows(plan, [])
    assert header[:3] == ["#", "cell", "mode"]
    assert base[:3] == ["0", "(base)", "ch4"] and cell[:3] == ["1", "standoff_mm=200", "ch4"]
    assert base[3:] == ["-"] * 6  # no records yet: nothing made up


def test_to_pandas(small: Any) -> None:
    if not os.environ.get("CI"):  # CI installs the pandas extra: there a missing one fails
        pytest.importorskip("pandas")
    import pandas as pd

    _plan, result = small
    df = result.to_pandas()
    assert isinstance(df, pd.DataFrame)
    assert list(df.columns) == list(result.records[0])
    assert len(df) == len(result.records)
    rate = df.groupby(["insect.follow_speed_mm_s", "mode"])["outcome"].apply(
        lambda s: (s == "success").mean()
    )
    for (speed, mode), v in rate.items():
        mine = [
            r
            for r in result.records
            if r["insect.follow_speed_mm_s"] == speed and r["mode"] == mode
        ]
        assert v == sum(r["outcome"] == "success" for r in mine) / len(mine)


def test_sweep_in_one_call_ch3() -> None:
    react = sim.SimParams().robot.react_s  # the default: the cell is the base
    r = sweep("ch3", {"robot.react_s": [react]}, modes=["operator", "random"], seeds=2, episodes=2)
    assert [(x["mode"], x["seed"], x["episode"]) for x in r.records] == [
        ("operator", 0, 0), ("operator", 0, 1), ("random", 0, 0), ("random", 0, 1),
        ("operator", 1, 0), ("operator", 1, 1), ("random", 1, 0), ("random", 1, 1),
    ]  # fmt: skip
    policy = experiments.policy_experiment(
        ("operator", "random"), briq.load_arena("open_ch3"),
        experiments.ch3_params(sim.SimParams()), seeds=2, episodes=2,
    )  # fmt: skip
    assert [{k: v for k, v in x.items() if k not in ("cell", "robot.react_s", "sweep", "root_seed")}
            for x in r.records] == experiments.records(policy)  # fmt: skip


def test_tasks_are_small() -> None:
    """What goes to a worker: a task pickles to a few kB (docs/scaling.md)."""
    import pickle

    plan = plan_sweep("ch4", {"standoff_mm": [200, 230]}, seeds=2, episodes=32)
    sizes = [len(pickle.dumps(t)) for t in sweep_tasks(plan)]
    assert len(sizes) == 4 and max(sizes) < 20_000


def test_cell_label() -> None:
    assert Cell(0, (("a", 1), ("b", True))).label == "a=1, b=true"
    assert Cell(0, ()).label == "(base)"


def test_random_is_not_used_globally(small: Any) -> None:
    """A sweep leaves the global random state alone (randomness is the seeds')."""
    plan, _ = small
    state = random.getstate(), np.random.get_state()[1].tobytes()
    run_sweep(plan, done={k: v for k, v in small[1].by_task.items() if k != (0, 0)})
    assert (random.getstate(), np.random.get_state()[1].tobytes()) == state


def test_a_job_run_twice_in_one_process_runs_the_same() -> None:
    """Regression: run_seed used ``job.seed.spawn(2)``, which counts its children, so the
    second run of the same job in a process (a serial sweep's next cell) drew other
    streams than a worker given a pickled copy: serial and parallel sweeps differed."""
    plan = plan_sweep("ch4", {"standoff_mm": [230]}, seeds=1, episodes=2, seed=3)
    (job,) = [t.job for t in sweep_tasks(plan)]
    assert isinstance(job, experiments.SeedJob)
    first, second = experiments.run_seed(job), experiments.run_seed(job)
    assert experiments.records([first]) == experiments.records([second])
    ss = np.random.SeedSequence(9).spawn(3)[2]
    fresh = [c.generate_state(2).tolist() for c in experiments.seed_children(ss, 2)]
    assert fresh == [c.generate_state(2).tolist() for c in ss.spawn(2)]


def test_a_ch5_sweep_runs_the_team() -> None:
    """Chapter 5's cells run both modes of Table 5.3 on the two-robot simulator; each is
    `briq.experiment` on the cell's parameters."""
    plan = plan_sweep("ch5", {"robot.react_s": [6]}, modes=["ch5", "ch5-noshare"], seeds=1,
                      episodes=2, seed=2)  # fmt: skip
    got = run_sweep(plan).records
    runs = experiments.experiment(dict(plan.arms[0]), plan.params[0], seeds=1, episodes=2, seed=2)
    assert [{k: v for k, v in r.items() if k not in ("cell", "robot.react_s", "sweep", "root_seed")}
            for r in got] == experiments.records(runs)  # fmt: skip
    assert [r["mode"] for r in got] == ["ch5", "ch5", "ch5-noshare", "ch5-noshare"]


def test_a_sweep_runs_any_sweepable_design_it_is_given() -> None:
    """briq.sweeps knows no chapter: a design object (here chapter 4's comparison under
    another name, as a plugin would declare it) is swept like the thesis' own, with the
    same records but its own name in the fingerprint."""
    mine = experiments.ComparisonDesign("mine", experiments.CH4)
    assert isinstance(mine, experiments.Sweepable)
    plan = plan_sweep("mine", {"standoff_mm": [230]}, seeds=1, episodes=2, experiment=mine)
    thesis = plan_sweep("ch4", {"standoff_mm": [230]}, seeds=1, episodes=2)
    assert plan.modes == ("ch4",) and plan.fingerprint != thesis.fingerprint
    strip = [{k: v for k, v in r.items() if k != "sweep"} for r in run_sweep(plan).records]
    assert strip == [
        {k: v for k, v in r.items() if k != "sweep"} for r in run_sweep(thesis).records
    ]
    with pytest.raises(SweepError, match="chapter must be one of ch3, ch4, ch5, got 'ch6'"):
        plan_sweep("ch6", {"standoff_mm": [230]})  # chapter 6's design has no sweep
