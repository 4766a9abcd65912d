"""Options that several commands share, defined once."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import click


def default_mode(ctx: click.Context, param: click.Parameter, value: str | None) -> str:
    """The mode given, else the registry's default (:data:`briq.chapters.DEFAULT_MODE`),
    read when a command that takes a mode runs (and imports the chapters anyway)."""
    if value is not None:
        return value
    from briq.chapters import DEFAULT_MODE

    return DEFAULT_MODE


mode = click.option(
    "--mode",
    default=None,
    callback=default_mode,
    help="ch4: fuzzy reward (Exp. 1); ch4-simple: Algorithm 3's reward (Exp. 2); "
    "ch5: two robots sharing knowledge (Exp. B); ch5-noshare: the control group (Exp. A); "
    "ch6: camera, hierarchical learning, trajectory (track_ch6); or a mode of an installed "
    'chapter plugin (docs/architecture.md, "Adding a chapter").  [default: ch4]',
)
iterations = click.option(
    "--iterations",
    type=click.IntRange(min=1),
    default=None,
    help="Run episodes until this many actions were taken in all (default: the mode's own "
    "length: 747 for ch6, the thesis' run).",
)
run_episodes = click.option(
    "--episodes",
    type=click.IntRange(min=1),
    default=None,
    help="Episodes to run (default: the mode's own length: 32 for ch4 and ch5).",
)
arena = click.option(
    "--arena", default="maze_ch4", show_default=True, help="Shipped arena name or .toml/.json file."
)
mode_arena = click.option(
    "--arena",
    default=None,
    help="Shipped arena name or .toml/.json file (default: the mode's own: maze_ch4 for ch4, "
    "arena_ch5 for ch5, track_ch6 for ch6).",
)
rulebase = click.option(
    "--rulebase",
    default=None,
    help="Reward rule base: shipped name or .toml/.json/.fcl/.fll file (default: the mode's "
    "own: reward_ch4 for ch4, reward_ch5 for ch5).",
)
config = click.option(
    "--config",
    "config_file",
    type=click.Path(dir_okay=False),
    default=None,
    help="TOML/JSON file: alpha, gamma, epsilon, max_iterations, max_seconds; ch4 also "
    "standoff_mm, simple_threshold; ch5 also delta, measures_over (docs/protocol.md).",
)
sim_config = click.option(
    "--sim-config",
    type=click.Path(dir_okay=False),
    default=None,
    help="TOML/JSON file overriding simulator parameters (docs/simulator.md).",
)
episodes = click.option("--episodes", type=click.IntRange(min=1), default=32, show_default=True)


MAX_SEED = 2**53 - 1
"""Seeds are kept below 2^53, so that every JSON parser (JavaScript's, ROS's) reads
them exactly; ``--seed`` refuses more and a fresh seed is drawn in that range."""


def seed(
    help: str, default: int | None = None
) -> Callable[[Callable[..., Any]], Callable[..., Any]]:
    """``--seed``, with the command's own help and default."""
    return click.option(
        "--seed", type=click.IntRange(min=0, max=MAX_SEED), default=default,
        show_default=default is not None, help=f"{help} Below 2^53.",
    )  # fmt: skip


def state(help: str) -> Callable[[Callable[..., Any]], Callable[..., Any]]:
    """``--state``, with the command's own help."""
    return click.option("--state", type=click.Path(dir_okay=False), default=None, help=help)


def log(help: str) -> Callable[[Callable[..., Any]], Callable[..., Any]]:
    """``--log`` (a new file) and ``--append`` (add to an existing one), with the command's own help."""

    def both(f: Callable[..., Any]) -> Callable[..., Any]:
        f = click.option(
            "--append", is_flag=True, help="Add to an existing --log file (refused otherwise)."
        )(f)
        return click.option("--log", type=click.Path(dir_okay=False), default=None, help=help)(f)

    return both


force_config = click.option(
    "--force-config",
    is_flag=True,
    help="Resume a --state under a --seed or rule base other than the saved one.",
)
