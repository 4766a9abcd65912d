"""`briq plot EXPERIMENT.jsonl`: learning curves over seeds, like Fig. 4.7, from `briq experiment --json`.

Each mode (or policy) gets the mean over seeds of the success rate and of the
iterations per episode, episode by episode, with a 95 % band (mean ± 1.96
standard errors over seeds).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from briq import codec
from briq.cli.files import LogError, json_lines, save_png

KEYS = ("mode", "seed", "episode", "outcome", "iterations")


def is_experiment(first: Any) -> bool:
    """Whether a JSON line is a record of ``briq experiment --json`` (not a run log line)."""
    return isinstance(first, dict) and "type" not in first and all(k in first for k in KEYS)


def _checked(where: str, rec: Any) -> dict[str, Any]:
    if not is_experiment(rec):
        raise LogError(f"{where} is not a briq experiment record (keys {', '.join(KEYS)})")
    ints = [k for k in ("seed", "episode") if type(rec[k]) is not int]
    if ints or not isinstance(rec["mode"], str) or not isinstance(rec["outcome"], str):
        raise LogError(f"{where}: mode and outcome must be strings, seed and episode integers")
    if not codec.is_finite_number(rec["iterations"]):
        raise LogError(
            f"{where}: iterations: expected a number, got {codec.show(rec['iterations'])}"
        )
    return dict(rec)


def read_records(path: str) -> list[dict[str, Any]]:
    """The records of an experiment file; a line that is not one is an error naming it."""
    return [_checked(where, rec) for where, rec in json_lines(path)]


def curves(records: list[dict[str, Any]]) -> dict[str, dict[str, np.ndarray]]:
    """Per mode: episode numbers and, over seeds, the mean and band of success and iterations."""
    out: dict[str, dict[str, np.ndarray]] = {}
    for mode in dict.fromkeys(r["mode"] for r in records):
        mine = [r for r in records if r["mode"] == mode]
        seeds = sorted({r["seed"] for r in mine})
        episodes = sorted({r["episode"] for r in mine})
        si, ei = {s: i for i, s in enumerate(seeds)}, {e: i for i, e in enumerate(episodes)}
        ok = np.full((len(seeds), len(episodes)), np.nan)
        its = np.full_like(ok, np.nan)
        for r in mine:
            ok[si[r["seed"]], ei[r["episode"]]] = r["outcome"] == "success"
            its[si[r["seed"]], ei[r["episode"]]] = r["iterations"]
        entry: dict[str, np.ndarray] = {"episode": np.asarray(episodes) + 1}
        for name, m in (("success", ok), ("iterations", its)):
            n = np.sum(~np.isnan(m), axis=0)
            mean = np.nanmean(m, axis=0)
            se = np.nanstd(m, axis=0, ddof=1) / np.sqrt(n) if len(seeds) > 1 else 0 * mean
            entry[name] = mean
            entry[f"{name}_band"] = 1.96 * np.nan_to_num(se)
        out[mode] = entry
    return out


def plot_experiment(records: list[dict[str, Any]], prefix: str, plt: Any) -> str:
    """Draw the curves to ``PREFIX-curves.png``; returns the file's name."""
    data = curves(records)
    n_seeds = len({r["seed"] for r in records})
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for mode, c in data.items():
        for ax, key in ((a1, "success"), (a2, "iterations")):
            (line,) = ax.plot(c["episode"], c[key], "-", label=mode)
            top = 1.0 if key == "success" else np.inf
            lo = np.clip(c[key] - c[f"{key}_band"], 0.0, top)
            hi = np.clip(c[key] + c[f"{key}_band"], 0.0, top)
            ax.fill_between(c["episode"], lo, hi, color=line.get_color(), alpha=0.2, lw=0)
    a1.set_ylabel("success rate")
    a2.set_ylabel("iterations")
    a2.set_xlabel("episode")
    for ax in (a1, a2):
        ax.grid(alpha=0.3)
    a1.legend()
    a1.set_title(f"mean over {n_seeds} seeds, 95% band")
    name = save_png(fig, f"{prefix}-curves.png")
    return name
