"""`briq experiment ch6`: chapter 6's experiment on the simulator, printed (`briq run
--mode ch6` is every mode's `briq run`, cli/run.py).

The loop and the statistics live in the core (:func:`briq.experiments_ch6.run_ch6`,
the one loop; :mod:`briq.experiments_ch6`); this module reads files, prints tables and
writes the JSON.
"""

from __future__ import annotations

import contextlib
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import click

import briq
from briq import codec
from briq.chapters.ch6 import Ch6Config
from briq.cli.chapters import configure
from briq.cli.files import SetupError, read_mapping, require_folder
from briq.cli.run import reported
from briq.cli.statefile import write_atomic
from briq.experiments_ch6 import (
    BLOCK,
    ITERATIONS,
    experiment_ch6,
    summary_ch6,
    summary_lines_ch6,
)
from briq.protocol import ChapterError
from briq.sim.ch6 import CameraStage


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
