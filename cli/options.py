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
Decorator = Callable[[Callable[..., Any]], Callable[..., Any]]


def count(name: str, help: str, default: int | None = None, **kw: Any) -> Decorator:
    """A positive count (``--episodes``, ``--block``, ``--jobs``) with the command's own help."""
    return click.option(name, type=click.IntRange(min=1), default=default, help=help, **kw)


def real(name: str, lo: float, hi: float, default: float | None, help: str) -> Decorator:
    """A number in [``lo``, ``hi``] (``--spray-s``, ``--tick-s``), shown with its default."""
    return click.option(name, type=click.FloatRange(min=lo, max=hi), default=default,
                        show_default=default is not None, help=help)  # fmt: skip


def whole(name: str, lo: int, hi: int, default: int | None, help: str) -> Decorator:
    """An integer in [``lo``, ``hi``] (``--frames``, a rig's ``--seed``), with its default."""
    return click.option(name, type=click.IntRange(min=lo, max=hi), default=default,
                        show_default=default is not None, help=help)  # fmt: skip


def choice(name: str, choices: list[str], help: str) -> Decorator:
    """One of ``choices``, the first the default, with the command's own help."""
    return click.option(
        name, type=click.Choice(choices), default=choices[0], show_default=True, help=help
    )


def file(name: str, dest: str | None, help: str) -> Decorator:
    """A file option (``--json``, ``--config``), stored as ``dest`` (None: from ``name``)."""
    names = (name,) if dest is None else (name, dest)
    return click.option(*names, type=click.Path(dir_okay=False), default=None, help=help)


iterations = count(
    "--iterations",
    "Run episodes until this many actions were taken in all (default: the mode's own "
    "length: 747 for ch6, the thesis' run).",
)
run_episodes = count(
    "--episodes", "Episodes to run (default: the mode's own length: 32 for ch4 and ch5)."
)
quiet = click.option(
    "--quiet", is_flag=True, help="No progress bar (there is none off a terminal either)."
)
episodes = count("--episodes", "Episodes to run.", default=32, show_default=True)
seeds = count("--seeds", "Paired seeds (seed i is the same in every arm).", default=20,
              show_default=True)  # fmt: skip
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
config = file(
    "--config",
    "config_file",
    "TOML/JSON file: alpha, gamma, epsilon, max_iterations, max_seconds; ch4 also "
    "standoff_mm, simple_threshold; ch5 also delta, measures_over (docs/protocol.md).",
)
sim_config = file(
    "--sim-config", None, "TOML/JSON file overriding simulator parameters (docs/simulator.md)."
)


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
    return file("--state", None, help)


def log(help: str) -> Callable[[Callable[..., Any]], Callable[..., Any]]:
    """``--log`` (a new file) and ``--append`` (add to an existing one), with the command's own help."""

    def both(f: Callable[..., Any]) -> Callable[..., Any]:
        f = click.option(
            "--append", is_flag=True, help="Add to an existing --log file (refused otherwise)."
        )(f)
        return file("--log", None, help)(f)

    return both


force_config = click.option(
    "--force-config",
    is_flag=True,
    help="Resume a --state under a --seed or rule base other than the saved one.",
)


def executors(f: Callable[..., Any]) -> Callable[..., Any]:
    """``--executor``, ``--jobs`` and ``--scheduler`` (cli/executors.py), as `briq sweep` and
    `briq calibrate` take them."""
    for deco in reversed((
        choice("--executor", ["process", "dask"],
               "process: --jobs worker processes here; dask: dask.distributed at --scheduler "
               "(the dask extra). The results do not depend on it."),
        count("--jobs", "--executor process: worker processes (default: the number of CPUs)."),
        click.option(
            "--scheduler", default=None, metavar="local:N|ADDRESS",
            help="--executor dask: local:N starts a LocalCluster of N workers here; any other "
            "value is a running scheduler's address, such as tcp://host:8786.",
        ),
    )):  # fmt: skip
        f = deco(f)
    return f
