"""``briq``: parse (pure) → core → format (pure) → echo. No logic lives here.

Exit codes (the one rule of #11): 0 all fine; 65 (EX_DATAERR) some input line was
bad; 2 a usage error or an unusable file, said at start-up; 74 (EX_IOERR) the system
refused a read or a write; 1 only for briq's own bugs, reported in one line
(``--debug`` for the traceback).
"""

from __future__ import annotations

import math
import os
import sys
from collections.abc import Iterator
from typing import Any

import click

import briq
from briq import codec
from briq.cli import options
from briq.cli.files import SetupError
from briq.cli.lines import iter_raw_lines
from briq.codec import MAX_LINE_BYTES
from briq.fuzzy.inference import MAX_RESOLUTION

EX_DATAERR, EX_IOERR = 65, 74


def parse_input_line(line: str, names: tuple[str, ...]) -> tuple[float, ...]:
    """A JSON line ``[x1, x2, ...]`` or ``{"name": x, ...}`` → the inputs in rule-base order."""
    try:
        obj = codec.loads(line)
    except codec.JsonError as exc:  # briq fuzzy has always said "not JSON: ..." for all of these
        msg = str(exc)
        raise ValueError(msg if msg.startswith("not JSON") else f"not JSON: {msg}") from None
    if isinstance(obj, dict):
        missing = [n for n in names if n not in obj]
        extra = [k for k in obj if k not in names]
        if missing or extra:
            raise ValueError(
                f"expected the fields {', '.join(names)}"
                + (f"; missing {', '.join(missing)}" if missing else "")
                + (f"; unknown {', '.join(map(str, extra))}" if extra else "")
            )
        values = [obj[n] for n in names]
    elif isinstance(obj, list):
        if len(obj) != len(names):
            raise ValueError(f"expected {len(names)} numbers ({', '.join(names)}), got {len(obj)}")
        values = obj
    else:
        raise ValueError(f"expected a JSON array or object, got {type(obj).__name__}")
    out = []
    for n, v in zip(names, values, strict=True):
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            raise ValueError(f"{n}: expected a finite number, got {codec.dumps(v)}")
        out.append(float(v))
    return tuple(out)


def format_explanation(e: briq.Explanation, rb: briq.RuleBase) -> Iterator[str]:
    """The firing table as text lines."""
    for v, x, m in zip(rb.inputs, e.inputs, e.memberships, strict=True):
        terms = "  ".join(f"{t}={mu:.4g}" for t, mu in m if mu > 0)
        yield f"{v.name} = {x:g}: {terms}"
    width = max((len(v.name) for v in rb.inputs), default=1)
    yield (
        "rule  "
        + "  ".join(f"{v.name:>{width}}" for v in rb.inputs)
        + f"  -> {rb.output.name:<6} strength"
    )
    for n in e.fired_rules:
        r = rb.rules[n - 1]
        ante = "  ".join(f"{t or '-':>{width}}" for t in r.antecedent)
        yield f"{n:>4}  {ante}  -> {r.consequent:<6} {e.strengths[n - 1]:.4g}"
    levels = "  ".join(f"{t}={lv:.4g}" for t, lv in e.levels if lv > 0)
    yield f"levels: {levels or '(none)'}"
    tag = "  (no rule fired: the rule base's default)" if e.empty else ""
    yield f"{rb.output.name} = {e.output!r}{tag}"


def iter_lines(stream: Any) -> Iterator[tuple[int, str | None, str | None]]:
    """(line number, text, error) for each input line; an over-long or non-UTF-8 line is an
    error (read with the protocol's bounded reader, so memory stays flat). A blank line is
    a line too: it gets an error reply, so that a lock-step client never waits for nothing."""
    for n, raw in enumerate(iter_raw_lines(stream, MAX_LINE_BYTES), start=1):
        if len(raw) > MAX_LINE_BYTES:
            yield n, None, f"line is longer than {MAX_LINE_BYTES} bytes"
            continue
        try:
            text = raw.decode("utf-8")
        except UnicodeDecodeError as exc:
            yield n, None, f"not UTF-8: {exc}"
            continue
        yield n, text.rstrip("\r\n"), None


def echo_line(s: str) -> None:
    click.echo(s)
    sys.stdout.flush()


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(briq.__version__, prog_name="briq")
@click.option("--debug", is_flag=True, help="Show tracebacks of internal failures.")
@click.pass_context
def cli(ctx: click.Context, debug: bool) -> None:
    """briq: a robot learns to entice a stag beetle with an odor puff (Son, 2015)."""
    ctx.obj = {"debug": debug}


@cli.command(context_settings={"ignore_unknown_options": True})
@click.argument("rulebase")
@click.argument("inputs", nargs=-1, type=float)
@click.option("--explain", "show_explain", is_flag=True, help="Print the firing table.")
@click.option("--fcl", "as_fcl", is_flag=True, help="Print the rule base as FCL and exit.")
@click.option("--fll", "as_fll", is_flag=True, help="Print the rule base as FLL and exit.")
@click.option(
    "--resolution",
    type=click.IntRange(min=1, max=MAX_RESOLUTION),
    default=None,
    help="Sampled (midpoint) centroid over N points instead of the exact one (N <= 1000000).",
)
def fuzzy(
    rulebase: str,
    inputs: tuple[float, ...],
    show_explain: bool,
    as_fcl: bool,
    as_fll: bool,
    resolution: int | None,
) -> None:
    """Evaluate RULEBASE (a shipped name or a .toml/.json/.fcl/.fll file).

    With INPUTS, print the output; without, read one JSON line per input
    ([dd, de] or {"dd": .., "de": ..}) from stdin and print one JSON line each.

    \b
    Examples:
      briq fuzzy reward_ch4 30 -40
      briq fuzzy reward_ch4 30 -40 --explain
      briq fuzzy expertise_ch5 --fcl
      echo '[30, -40]' | briq fuzzy reward_ch4
    """
    if as_fcl and as_fll:
        raise click.UsageError("--fcl and --fll: give one of them")
    try:
        rb = briq.load_rulebase(rulebase)
    except briq.RuleBaseError as exc:
        raise click.UsageError(str(exc)) from None
    if as_fcl or as_fll:
        click.echo(briq.to_fcl(rb) if as_fcl else briq.to_fll(rb), nl=False)
        return
    names = tuple(v.name for v in rb.inputs)
    crb = briq.compile_rulebase(rb)
    if inputs:
        if len(inputs) != len(names):
            raise click.UsageError(
                f"{rb.name} takes {len(names)} inputs ({', '.join(names)}), got {len(inputs)}"
            )
        try:
            if show_explain:
                for line in format_explanation(briq.explain(crb, *inputs), rb):
                    click.echo(line)
            else:
                click.echo(repr(briq.evaluate(crb, *inputs, resolution=resolution)))
        except briq.InferenceError as exc:
            raise click.UsageError(str(exc)) from None
        return
    bad = False
    try:
        bad = _fuzzy_lines(crb, rb, names, show_explain, resolution)
    except BrokenPipeError:  # the reader has all it wanted (`| head -1`): a normal end
        _quiet_stdout()
    if bad:
        sys.exit(EX_DATAERR)


def _fuzzy_lines(
    crb: briq.CompiledRuleBase,
    rb: briq.RuleBase,
    names: tuple[str, ...],
    show_explain: bool,
    resolution: int | None,
) -> bool:
    """Answer stdin's lines, one JSON line each; True if some line was bad."""
    bad = False
    for n, text, err in iter_lines(sys.stdin.buffer):
        try:
            if err is not None or text is None or not text.strip():
                raise ValueError(err or 'empty line (expected [dd, de] or {"dd": .., "de": ..})')
            xs = parse_input_line(text, names)
            if show_explain:
                from briq.protocol import explanation_to_dict

                reply = explanation_to_dict(briq.explain(crb, *xs), rb)
            else:
                reply = {"output": briq.evaluate(crb, *xs, resolution=resolution)}
        except ValueError as exc:
            bad = True
            msg = str(exc)
            echo_line(codec.dumps({"type": "error", "line": n, "error": msg}))
            click.echo(f"briq: line {n}: {msg}", err=True)
            continue
        echo_line(codec.dumps(reply))
    return bad


@cli.command()
@options.mode
@options.mode_arena
@options.rulebase
@options.config
@options.seed(
    "RNG seed (default: fresh entropy, reported in the hello reply and saved with --state)."
)
@options.state("Learner state file: loaded at start (created if absent), saved atomically.")
@options.force_config
@options.count(
    "--save-every",
    "Save the state after every N updates (episode ends and exit always save).",
    default=1,
    show_default=True,
)
@options.log("Write every line and reply as JSON lines (a new file; see --append).")
@click.option("--explain", is_flag=True, help="Add the fuzzy firing table to each reply.")
@options.choice(
    "--on-error",
    ["continue", "stop"],
    "On a bad line: reply with an error and go on, or stop.",
)
def step(**kwargs: Any) -> None:
    """The controller a hardware shim talks to: JSON lines in, one JSON line out each.

    See docs/protocol.md. Exit codes: 0 all lines fine, 65 some line was bad, 2 usage
    or unusable files, 74 a save, log or stdout write failed (replies say so), 75 the
    state file is locked by another briq step, 1 internal failure, 130/143 after
    SIGINT/SIGTERM (the state is saved first).
    """
    from briq.cli.step import main_step  # imported here: `briq fuzzy` does not pay for it

    main_step(**kwargs)


@cli.command()
@options.mode
@options.mode_arena
@options.rulebase
@options.config
@options.sim_config
@options.run_episodes
@options.iterations
@click.option(
    "--explain",
    is_flag=True,
    help="Each reply explains itself as in briq step --explain (ch4's firing table of the "
    "fuzzy reward; ch6's behaviour-level value sums, which briq plot draws as Fig. 6.5-(a)).",
)
@options.seed("Seed of the learner and the simulator (default: fresh entropy, printed).")
@options.state("Learner state file: continue learning from it, saved at every episode's end.")
@options.force_config
@options.log("Write every step as JSON lines (for briq plot; a new file, see --append).")
@options.quiet
def run(**kwargs: Any) -> None:
    """The closed loop on the embedded simulator: the learner entices a simulated beetle.

    Runs the mode's controller through the same handle and protocol messages as
    briq step, on its chapter's stage of the simulator, for --episodes episodes or
    until --iterations actions were taken (neither: the mode's own length), shows
    progress on stderr and prints the chapter's summary: laid out like Table 4.2
    (Table 5.3 for ch5 and ch5-noshare); for ch6 (the camera and the trajectory, on
    track_ch6: 747 actions) the insect's mean distance to the trajectory per block of
    50 iterations.

    \b
    Example:
      briq run --mode ch4 --episodes 32 --seed 1
      briq run --mode ch6 --seed 1 --explain --log ch6.jsonl
    """
    from briq.cli.run import run_command

    sys.exit(run_command(**kwargs))


@cli.command(context_settings={"ignore_unknown_options": True})
@click.option(
    "--arena",
    default=None,
    help="Shipped arena name or .toml/.json file (default: the arena the controller's hello "
    "names, if shipped, else maze_ch4).",
)
@options.sim_config
@options.episodes
@options.seed("Seed of the simulator (the controller has its own).", default=1)
@options.log("Write every step as JSON lines (for briq plot; a new file, see --append).")
@click.option(
    "--compare",
    "mode_label",
    default="none",
    show_default=True,
    help="Thesis column to print beside the summary: a mode whose table the thesis prints "
    "(ch4, ch4-simple, ch5, ch5-noshare), or none.",
)
@click.option(
    "--reply-timeout",
    type=click.FloatRange(min=0.001, max=86400.0),
    default=30.0,
    show_default=True,
    help="Seconds to wait for each controller reply; a silent controller ends the run (exit 65).",
)
@options.quiet
@click.argument("controller", nargs=-1, type=click.UNPROCESSED)
def sim(**kwargs: Any) -> None:
    """Play the simulated arena and beetle to a controller command over pipes.

    \b
    A controller whose hello names mode ch5 or ch5-noshare gets two robots, four
    insects and 15-minute episodes (chapter 5), on its own arena.

    \b
    Example:
      briq sim --episodes 5 -- briq step --mode ch4 --seed 1
      briq sim --episodes 5 --compare ch5 -- briq step --mode ch5 --seed 1
    """
    from briq.cli.run import sim_command

    sys.exit(sim_command(**kwargs))


@cli.command(
    context_settings={"ignore_unknown_options": True},
    short_help="Check that a controller (or, with --shim, a shim) keeps the protocol's promises.",
)
@click.option(
    "--task",
    default=None,
    callback=options.default_mode,
    help="The mode whose lines to send, as its chapter's simulator sends them: ch4 (one "
    "robot), ch5 (two, briq step --mode ch5), ch6, or an installed chapter's.  [default: ch4]",
)
@click.option("--examples", type=click.IntRange(min=1), default=200, show_default=True)
@click.option(
    "--arena",
    default=None,
    help="Shipped arena name or .toml/.json file (default: the task's, maze_ch4 or arena_ch5).",
)
@click.option(
    "--timeout", type=click.FloatRange(min=0, min_open=True), default=None,
    help="Seconds: the longest wait for one reply, write or exit (default 10); with --shim,"
    " the longest run of one scenario (default 30).",
)  # fmt: skip
@click.option("--seed", type=int, default=0, show_default=True, help="Seed of the lines sent.")
@click.option("--shim", is_flag=True, help="COMMAND is a shim: run it against a stand-in.")
@click.argument("command", nargs=-1, type=click.UNPROCESSED)
def check(**kwargs: Any) -> None:
    """Run COMMAND over pipes and check the promises of docs/protocol.md (briq.testing).

    Exit codes: 0 every promise held, 65 one was broken (the message names it and
    the line), 2 usage (no command, it cannot be started, the testing extra is
    missing).

    \b
    Examples:
      briq check -- briq step --mode ch4
      briq check --task ch5 -- briq step --mode ch5
      briq check --shim -- python examples/shim.py --
    """
    from briq.cli.check import check_command

    sys.exit(check_command(**kwargs))


@cli.command(short_help="The thesis' experiments over many seeds: Table 3.1, 4.2, 5.3 or Fig. 6.4.")
@click.argument("which")
@options.seeds
@options.count(
    "--episodes",
    "ch3, ch4, ch5: episodes per seed (default: the thesis' own, 10 for ch3, 32 for ch4, "
    "30 for ch5).",
)
@options.count(
    "--iterations",
    "ch6: actions to take (default: the thesis' experiment, 747).",
)
@options.count(
    "--block",
    "ch6: iterations per block of the distance table (default 50).",
)
@options.seed("Root seed; each seed is a SeedSequence child of it.", default=0)
@options.count(
    "--jobs",
    "Worker processes (results do not depend on it).",
    default=os.cpu_count() or 1,
    show_default="the number of CPUs",
)
@options.file(
    "--config",
    "config_file",
    "ch4, ch5: a learner config (alpha, gamma, epsilon, ...); ch6: overrides of "
    "briq/data/ch6.toml.",
)
@options.sim_config
@click.option(
    "--arena",
    default=None,
    help="Shipped arena (or track) name or file (default: open_ch3 / maze_ch4 / arena_ch5 / "
    "track_ch6).",
)
@options.rulebase
@options.file(
    "--json",
    "json_path",
    "ch3, ch4, ch5: one JSON record per mode, seed and episode (for pandas, jq, briq plot); "
    "ch6: every seed's blocks and the summary. Written atomically; an existing file is replaced.",
)
@options.quiet
def experiment(**kwargs: Any) -> None:
    """The thesis' experiments on the simulator over many paired seeds.

    \b
    ch3: the scripted operator and a random policy on open_ch3, beside Table 3.1.
    ch4: Exp. 1 (fuzzy reward) against Exp. 2 (simple reward) on maze_ch4, beside
         Table 4.2, with the learning curve and the per-insect rates.
    ch5: two robots, Exp. A (no sharing) against Exp. B (sharing knowledge) on
         arena_ch5, beside Table 5.3.
    ch6: the hierarchical learner against the same agent with learning off, the
         insect's mean distance to the trajectory per block, beside Fig. 6.4.
    """
    from briq.cli.run import experiment_command

    sys.exit(experiment_command(**kwargs))


@cli.command(short_help="A parameter sweep: the simulator's and the learner's values crossed.")
@click.argument("name", metavar="NAME")
@click.option(
    "--set",
    "sets",
    multiple=True,
    required=True,
    metavar="NAME=V1,V2,...",
    help="A parameter and its values (numbers, true/false); repeat for more. insect.*, odor.*, "
    "robot.* and the simulator's top-level keys go to the simulator, any other name to the "
    "learner (a --config key such as standoff_mm or alpha).",
)
@options.choice(
    "--design",
    ["grid", "one-at-a-time"],
    "grid: every combination of the values; one-at-a-time: the base, then each value "
    "alone with the others at the base.",
)
@click.option(
    "--mode",
    "modes",
    multiple=True,
    help="The chapter's mode(s) to run in every cell (default ch4 / ch5 / operator); repeat "
    "for more, on the same seeds.",
)
@options.seeds
@options.count(
    "--episodes",
    "Episodes per seed (default: the thesis' own, 10 for ch3, 32 for ch4, 30 for ch5).",
)
@options.seed("Root seed; seed i is its i-th SeedSequence child in every cell.", default=0)
@options.executors
@options.config
@options.sim_config
@click.option(
    "--arena",
    default=None,
    help="Shipped arena name or file (default: open_ch3 / the mode's own).",
)
@options.rulebase
@options.file(
    "--json",
    "json_path",
    "One JSON record per cell, mode, seed and episode; appended as tasks finish, then "
    "rewritten atomically in a fixed order. An existing file is refused: --resume it.",
)
@options.file(
    "--resume",
    None,
    "Go on with the records FILE of an interrupted run of the same sweep: its finished "
    "(cell, seed) pairs are kept, the rest run, and FILE is the output.",
)
@options.quiet
def sweep(name: str, **kwargs: Any) -> None:
    """A sweep of the simulator's (and the learner's) parameters on paired seeds, for an
    experiment NAME that has one: ch3 (scripted policies), ch4, ch5, or an installed
    chapter's.

    \b
    briq sweep ch4 --set insect.follow_speed_mm_s=15,30,60 --set standoff_mm=200,230,260 \\
        --seeds 20 --episodes 32 --json out.jsonl
    runs chapter 4's learner (Exp. 1) in the 9 cells of the grid, 20 seeds each (seed i
    the same in every cell), and prints success with its 95% intervals per cell.
    Work is cut per (cell, seed); see docs/scaling.md for Dask.
    """
    from briq.cli.sweep import sweep_command

    sys.exit(sweep_command(name, **kwargs))


@cli.command(short_help="Learning curves and paths from a run log or experiment records, as PNG.")
@click.argument("log", type=click.Path(exists=True, dir_okay=False))
@click.option(
    "--out",
    "-o",
    default=None,
    help="Output prefix (default: the log's name): writes PREFIX-curves.png and PREFIX-path.png "
    "(a ch6 log: PREFIX-paths.png, PREFIX-values.png; briq experiment ch6 --json: "
    "PREFIX-distance.png).",
)
@click.option(
    "--episode",
    type=int,
    default=None,
    help="Episode whose path to draw, counted from 1 as the tables count (1 to the log's "
    "number of episodes; default: the last success, else the last).",
)
def plot(log: str, out: str | None, episode: int | None) -> None:
    """Learning curves (like Fig. 4.7) and the insect's path from a briq run/sim --log.

    Given the records of briq experiment --json instead, it draws the learning curves
    over seeds (success rate over a trailing window with a 95% Wilson band, mean
    iterations per episode with a 95% band). A `briq run --mode ch6` log gives
    PREFIX-paths.png (the paths by blocks of iterations, like Fig. 6.4) and
    PREFIX-values.png (the behaviour states' summed values, like Fig. 6.5-(a));
    the file of briq experiment ch6 --json gives PREFIX-distance.png (the distance
    to the trajectory per block, learner against no learning). Episodes are counted
    from 1, as in every table.
    """
    from briq.cli import plot_track
    from briq.cli.files import first_record

    first = first_record(log)  # read once: a ch6 experiment's file is one long line
    track_log, track_experiment = (
        plot_track.is_track_log(first),
        plot_track.is_track_experiment(first),
    )
    if (track_log or track_experiment) and episode is not None:
        click.echo(f"briq plot: --episode: {log} is drawn by blocks of iterations, not by episode; "
                   "--episode is for a chapter 4 or 5 run log", err=True)  # fmt: skip
        sys.exit(2)
    if track_log:  # a run on a track: paths by block (Fig. 6.4), values (Fig. 6.5-(a))
        sys.exit(plot_track.plot_track_command(log, out))
    if track_experiment:  # briq experiment ch6 --json: distance per block, learner and baseline
        sys.exit(plot_track.plot_track_experiment_command(log, out))
    from briq.cli.plot import plot_command

    sys.exit(plot_command(log, out, episode, first))


@cli.group()
def hw() -> None:
    """The hardware shim: camera, e-puck, pump (the hw extra; docs/hardware.md)."""


_hw_camera = click.option(
    "--camera", default="sim", show_default=True, help="sim, a camera index (0) or a video file."
)
_hw_arena = click.option(
    "--arena", default="maze_ch4", show_default=True, help="Shipped arena name or .toml/.json file."
)
_hw_seed = options.whole("--seed", 0, 2**53, 1, "Seed of the emulated camera (sim only).")


@hw.command("run", context_settings={"ignore_unknown_options": True})
@_hw_camera
@click.option(
    "--robot",
    multiple=True,
    help="The e-puck's serial port (/dev/rfcomm0), or sim; twice for ch5. [default: sim]",
)
@click.option(
    "--pump",
    multiple=True,
    help="Each robot's pump: its serial port (/dev/ttyUSB0), sim, or none; one for all, or one "
    "per --robot. [default: sim]",
)
@click.option(
    "--servo",
    default=None,
    help="ch6: the camera's pan/tilt servos' serial port (/dev/ttyUSB1), or sim [default: sim "
    "with --camera sim, else none].",
)
@click.option(
    "--onboard-camera",
    default=None,
    help="ch6: the robot's wireless camera, a camera index (1) or a video file (with --servo).",
)
@click.option(
    "--calibration", default=None, help="A briq hw calibrate file (a real camera needs one)."
)
@click.option(
    "--arena",
    default="maze_ch4",
    show_default=True,
    help="Shipped arena or track name (track_ch6 for ch6), or a .toml/.json file.",
)
@options.whole("--episodes", 1, 100_000, 1, "Episodes to run.")
@options.whole(
    "--iterations",
    1,
    10_000_000,
    None,
    "The run's budget of actions (all episodes); an episode under way when it is spent "
    "ends (aborted, budget), as briq run --iterations does.",
)
@options.whole("--seed", 0, 2**53, 1, "Seed of the emulated rig (sim only).")
@options.log(
    "Write every frame, command, spray and line as JSON lines (for briq plot; a new file, see --append)."
)
@options.real(
    "--reply-timeout",
    0.001,
    86400.0,
    30.0,
    "Seconds a reply may take; a silent controller stops the robot.",
)
@options.real("--lost-s", 0.001, 86400.0, 2.5, "Seconds of lost tracking that stop the robot.")
@options.real("--spray-s", 0.001, 60.0, 0.5, "Seconds the pump runs.")
@options.real("--tick-s", 0.01, 2.0, 0.2, "The control step, seconds.")
@options.real(
    "--between-s",
    0.0,
    86400.0,
    0.0,
    "Seconds the robots stay stopped between episodes (put the insect back meanwhile).",
)
@options.real(
    "--drive-frame-s",
    0.0,
    10.0,
    None,
    "A frame every this many seconds while driving [default: 1 with sim, else every tick].",
)
@options.real(
    "--wait-frame-s",
    0.0,
    10.0,
    None,
    "A frame every this many seconds while waiting [default: 2 with sim, else every tick].",
)
@click.argument("controller", nargs=-1, type=click.UNPROCESSED)
def hw_run(**kwargs: Any) -> None:
    """Drive the robot for a controller over pipes: frames in, observations out.

    \b
    Example (no hardware: the emulated camera, e-puck and pump):
      briq hw run --camera sim --robot sim --pump sim -- briq step --mode ch4
    Real hardware:
      briq hw run --camera 0 --calibration calib.json --robot /dev/rfcomm0 \\
          --pump /dev/ttyUSB0 -- briq step --mode ch4 --state brain.json
    Chapter 6 (the robot's own camera on servos), emulated:
      briq hw run --arena track_ch6 --iterations 30 -- briq step --mode ch6
    """
    from briq.cli.hw import run_command

    sys.exit(run_command(**kwargs))


@hw.command("calibrate")
@_hw_camera
@_hw_arena
@click.option("--out", "-o", required=True, help="The calibration file to write (JSON).")
@_hw_seed
def hw_calibrate(**kwargs: Any) -> None:
    """The platform's homography from one frame showing the four corner markers."""
    from briq.cli.hw import calibrate_command

    sys.exit(calibrate_command(**kwargs))


@hw.command("check")
@_hw_camera
@_hw_arena
@click.option(
    "--calibration",
    default=None,
    help="A briq hw calibrate file (default: calibrate from the first frame).",
)
@options.whole("--frames", 1, 100_000, 100, "Frames to track.")
@click.option(
    "--out-dir",
    default=None,
    help="Write the first frames with the detections drawn, as PNG, here.",
)
@_hw_seed
def hw_check(**kwargs: Any) -> None:
    """Live detection over N frames: detection rate, pose jitter, overlay images."""
    from briq.cli.hw import check_command

    sys.exit(check_command(**kwargs))


@cli.group()
def state() -> None:
    """Saved brains (--state files)."""


@state.command("show")
@click.argument("file", type=click.Path(dir_okay=False))
@click.option("--json", "as_json", is_flag=True, help="One JSON object instead of text.")
def state_show(file: str, as_json: bool) -> None:
    """Summarise a state file: mode, arena, episodes, tallies, epsilon, alpha, best actions."""
    from briq.cli.state import show_command

    sys.exit(show_command(file, as_json))


@cli.group(
    invoke_without_command=True,
    short_help="Calibrate the simulator on the thesis' held-in data (ABC-SMC).",
)
@click.option(
    "--out",
    default="calibration",
    show_default=True,
    metavar="DIR",
    help="The run's folder: begun, or gone on with (the same options, or refused).",
)
@options.seed("Root seed: the pilot's draws, every proposal and every simulation.", default=0)
@click.option(
    "--quick",
    is_flag=True,
    help="Every step in about a minute (tiny pilot, population, episodes): a check, not a posterior.",
)
@click.option(
    "--priors",
    default="calibration_priors",
    show_default=True,
    metavar="FILE",
    help="The parameter space: the shipped priors, or a .toml/.json file of that shape.",
)
@options.count("--pilot", "Prior predictive runs for the scales (default 100).")
@options.count("--population", "Particles per generation (default 100).")
@options.count("--generations", "At most this many generations (default 8).")
@options.count(
    "--max-simulations", "No new generation expected to pass this many evaluations (default 1500)."
)
@options.executors
@options.quiet
@click.pass_context
def calibrate(ctx: click.Context, **kwargs: Any) -> None:
    """Identify the simulated beetle, robot and maze from the thesis' held-in data only
    (Table 3.1, the untrained episodes 1-8 of Tables 4.3-4.4, the failures' lengths as
    quantiles, the pace, the one-puff sentences) by ABC-SMC (pyabc, the calibrate extra).

    \b
    briq calibrate --out calibration            the run (about an hour on 2 cores)
    briq calibrate report calibration --plots plots
    briq calibrate predict calibration --draws 40

    Reproducible from --seed on any executor; interrupted, the same command goes on.
    docs/calibration.md says what is held in, what is held out, and why.
    """
    if ctx.invoked_subcommand is not None:
        return
    from briq.cli.calibrate import run_command

    sys.exit(run_command(**kwargs))


@calibrate.command("report")
@click.argument("folder", required=False, type=click.Path(exists=True))
@click.option(
    "--plots",
    default=None,
    metavar="DIR",
    help="Also draw the marginals and the predictive checks here (the plot extra).",
)
def calibrate_report(folder: str, plots: str | None) -> None:
    """The held-in statistics (posterior and prior predictive) beside the thesis', and each
    parameter's prior, posterior interval and point estimate, of FOLDER's run (or its
    posterior.json), or of the shipped run whose point estimate the defaults are."""
    from briq.cli.calibrate import report_command

    sys.exit(report_command(folder, plots))


@calibrate.command("predict")
@click.argument("folder", required=False, type=click.Path(exists=True))
@options.count(
    "--draws",
    "Posterior draws, one thesis-sized run of each experiment each.",
    default=40,
    show_default=True,
)
@options.seed("Root seed of the draws and their runs.", default=0)
@options.executors
@options.quiet
def calibrate_predict(folder: str, **kwargs: Any) -> None:
    """The held-out tables (4.2, 4.3's per-insect rates, 5.3) predicted over posterior draws,
    under both readings of Algorithm 3's threshold (25 mm, 25 cm), beside the thesis', from
    FOLDER's run or the shipped one."""
    from briq.cli.calibrate import predict_command

    sys.exit(predict_command(folder, **kwargs))


def _quiet_stdout() -> None:
    """Point stdout at /dev/null, so that the interpreter's last flush cannot fail again."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError, AttributeError):
        pass


def main() -> None:
    """Entry point: run the CLI, turning internal failures into one line (exit 1)."""
    debug = "--debug" in sys.argv[1:]
    try:
        cli.main(standalone_mode=False)
    except click.exceptions.Exit as exc:
        sys.exit(exc.exit_code)
    except click.ClickException as exc:
        exc.show()
        sys.exit(exc.exit_code)
    except click.exceptions.Abort:  # Ctrl-C (or end of input at a prompt): 128 + SIGINT
        click.echo("Aborted!", err=True)
        sys.exit(130)
    except BrokenPipeError:  # the reader went away (`briq fuzzy ... | head -1`): a normal end
        _quiet_stdout()
        sys.exit(0)
    except SystemExit:
        raise
    except SetupError as exc:  # a command's file or option (a command that does not say it itself)
        click.echo(f"briq: {exc}", err=True)
        sys.exit(exc.code)
    except OSError as exc:  # the system refused a read or a write (a full disk, /dev/full)
        if debug:
            raise
        _quiet_stdout()
        where = f"{exc.filename}: " if exc.filename else ""
        click.echo(f"briq: {where}{exc.strerror or exc}", err=True)
        sys.exit(EX_IOERR)
    except Exception as exc:
        if debug:
            raise
        from briq.cli.files import culprit

        click.echo(
            f"briq: internal error{culprit(exc)}: {type(exc).__name__}: {exc} "
            "(run with --debug for details)",
            err=True,
        )
        sys.exit(1)


if __name__ == "__main__":
    main()
