"""`briq run --mode ch6` and `briq experiment ch6`: chapter 6 on the simulator, printed.

The loop and the statistics live in the core (:func:`briq.sim.ch6.run_ch6`,
:mod:`briq.experiments_ch6`); this module reads files, shows progress, prints
tables and writes the JSON and the log.
"""

from __future__ import annotations

import contextlib
import io
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import click
import numpy as np

import briq
from briq import codec
from briq.agents.hierarchical import behavior_value_sums
from briq.chapters.ch6 import Ch6Config
from briq.cli.chapters import configure
from briq.cli.files import SetupError, read_mapping, require_folder
from briq.cli.run import _log_writer, _run_header, reported
from briq.cli.session import fresh_seed
from briq.cli.statefile import write_atomic
from briq.experiments_ch6 import (
    BLOCK,
    ITERATIONS,
    block_distances,
    experiment_ch6,
    run_ch6,
    summary_ch6,
    summary_lines_ch6,
)
from briq.protocol import ChapterError
from briq.sim.ch6 import CameraStage
from briq.sim.episode import EpisodeRecord
from briq.sim.model import sim_params_to_dict


def setup(
    arena: str | None, config_file: str | None, sim_config: str | None
) -> tuple[Ch6Config, CameraStage]:
    """Mode ch6's config (``--arena`` names the track; ``--config`` overrides ch6.toml)
    and its stage (``--sim-config`` overrides the chapter-6 simulator), as its chapter
    builds them."""
    params = configure("ch6", arena=arena, config_file=config_file)
    raw = None if sim_config is None else read_mapping(sim_config, "sim-config")
    try:
        stage = params.chapter.stage(params.config, raw, f"sim-config {sim_config}")
    except ChapterError as exc:
        raise SetupError(str(exc)) from None
    return params.config, stage


def run_ch6_command(
    *, arena: str | None, config_file: str | None, sim_config: str | None, iterations: int | None,
    seed: int | None, state: str | None, log: str | None, quiet: bool, block: int = 50,
    append: bool = False,
) -> int:  # fmt: skip
    """`briq run --mode ch6`: one run of ``iterations`` actions (default: the thesis' 747)."""
    iterations = ITERATIONS if iterations is None else iterations

    def body(stack: contextlib.ExitStack[Any]) -> int:
        if state is not None:
            raise SetupError("--state is not supported with --mode ch6 (the run starts untrained)")
        cfg, stage = setup(arena, config_file, sim_config)
        track = cfg.track
        run_seed = fresh_seed() if seed is None else seed
        agent_ss, sim_ss = np.random.SeedSequence(run_seed).spawn(2)
        record = _log_writer(stack, log, append)
        _run_header(record, mode="ch6", arena=track.name, seed=run_seed, iterations=iterations,
                    trajectory=[list(p) for p in track.points], closed=track.closed,
                    size_mm=list(track.size_mm), sim=sim_params_to_dict(stage.sp.sim))  # fmt: skip
        with click.progressbar(length=iterations, label="ch6", file=io.StringIO() if quiet else sys.stderr,
                               show_eta=False, width=20) as bar:  # fmt: skip

            def on_iteration(it: dict[str, Any]) -> None:
                if record is not None:
                    record({"type": "iteration", **it})
                bar.update(1)

            def on_episode(e: EpisodeRecord) -> None:
                if record is not None:
                    record({"type": "episode", **e.to_dict()})

            run = run_ch6(cfg, stage, iterations, np.random.default_rng(agent_ss),
                          np.random.default_rng(sim_ss), seed=run_seed, on_iteration=on_iteration,
                          on_episode=on_episode)  # fmt: skip
        click.echo(f"briq run: mode ch6, track {track.name}, seed {run_seed}, {iterations} iterations, "
                   f"{len(run.episodes)} episodes, {run.searches} search commands")  # fmt: skip
        click.echo(f"{'iterations':<12}mean distance of the insect's path to the trajectory (mm)")
        for b, d in enumerate(block_distances(run.paths, track, block)):
            click.echo(f"{b * block + 1:>4}-{min((b + 1) * block, iterations):<7}{d:.0f}")
        sums = behavior_value_sums(run.brain.hier)
        click.echo(
            "behaviour-state value sums (Fig. 6.5-(a)): " + " ".join(f"{v:.2f}" for v in sums)
        )
        return 0

    return reported("run", body)


def experiment_ch6_command(
    *, seeds: int, iterations: int | None, block: int | None, seed: int, jobs: int,
    json_file: str | None,
    arena: str | None, config_file: str | None, sim_config: str | None,
) -> int:  # fmt: skip
    """`briq experiment ch6`: learner against no learning over ``seeds`` seeds."""
    iterations = ITERATIONS if iterations is None else iterations
    block = BLOCK if block is None else block

    def body(stack: contextlib.ExitStack[Any]) -> int:
        require_folder(json_file, "json")
        cfg, stage = setup(arena, config_file, sim_config)
        track = cfg.track
        pool_map = (
            stack.enter_context(ProcessPoolExecutor(max_workers=jobs)).map if jobs > 1 else map
        )
        results = experiment_ch6(cfg, stage.sp, seeds=seeds, iterations=iterations, block=block,
                                 seed=seed, mapper=pool_map)  # fmt: skip
        summary = summary_ch6(results, iterations, block, seed)
        click.echo(f"briq experiment ch6: {seeds} seeds x {iterations} iterations, blocks of {block}, "
                   f"root seed {seed}, track {track.name}")  # fmt: skip
        for line in summary_lines_ch6(summary, seeds):
            click.echo(line)
        if json_file is not None:
            doc = {"briq": briq.__version__, "which": "ch6", "seeds": seeds, "iterations": iterations,
                   "block": block, "root_seed": seed, "track": track.name, "summary": summary,
                   "per_seed": results}  # fmt: skip
            try:
                write_atomic(Path(json_file), (codec.dumps(doc) + "\n").encode("utf-8"))
            except OSError as exc:
                raise SetupError(f"json {json_file}: cannot write: {exc.strerror or exc}") from None
        return 0

    return reported("experiment", body)
