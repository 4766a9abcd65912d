"""Do the numbers the docs print still come out of the commands printed beside them?

A claim is a fenced block in README.md or docs/*.md right after a marker line

    <!-- docs-numbers: COMMAND -->              (cheap: run by the test suite too)
    <!-- docs-numbers: expensive COMMAND -->    (minutes: run with --expensive)

and every line of the block must be a line COMMAND prints on stdout, in order (the
block may leave lines out where it has a line ``...``). briq/data/measured.toml, which
`briq run`'s summary quotes, is one more claim per entry (expensive). Timings
(benchmarks) are no claims: the docs give them with the commit they were measured on.

    python benchmarks/docs_numbers.py                 # the cheap claims (seconds)
    python benchmarks/docs_numbers.py --expensive     # every claim (about 5 minutes on 2 cores)
    python benchmarks/docs_numbers.py --expensive --update   # rewrite what no longer matches
    python benchmarks/docs_numbers.py --readme        # run the README's commands in order

Exit 0 when every claim checked holds, 1 when one does not (a diff says which lines).
``--update`` writes each failing block anew from the command's output (a block that
leaves lines out is rewritten whole) and each measured.toml entry's lines with the
commit at HEAD; read the diff before committing it.
"""

from __future__ import annotations

import argparse
import difflib
import os
import re
import shlex
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DOCS = ("README.md", "docs")
MEASURED = ROOT / "briq" / "data" / "measured.toml"
MARKER = re.compile(r"^<!-- docs-numbers: (expensive )?(.+?) -->\s*$")
SKIP = {"...", "…"}


@dataclass(frozen=True)
class Claim:
    """A block of lines that ``command`` must print (in order), and where it is."""

    path: Path
    line: int  # 1-based line of the marker (or the measured entry's name)
    command: str
    lines: tuple[str, ...]
    expensive: bool
    span: tuple[int, int] | None = None  # the block's lines (0-based, end exclusive)
    entry: str | None = None  # a measured.toml entry: its lines in order, not together

    def pattern(self) -> tuple[str, ...]:
        """The lines :func:`holds` looks for (a measured entry's with ``...`` between)."""
        if self.entry is None:
            return self.lines
        return tuple(x for line in self.lines for x in ("...", line))[1:]


def doc_files(root: Path = ROOT) -> list[Path]:
    files = [root / "README.md"]
    files += sorted((root / "docs").glob("*.md"))
    return [f for f in files if f.is_file()]


def doc_claims(path: Path) -> Iterator[Claim]:
    """The claims of one Markdown file; a marker not followed by a fenced block is an error."""
    text = path.read_text(encoding="utf-8").splitlines()
    for i, raw in enumerate(text):
        m = MARKER.match(raw)
        if not m:
            continue
        if i + 1 >= len(text) or not text[i + 1].startswith("```"):
            raise SystemExit(f"{path}:{i + 1}: a docs-numbers marker must precede a ``` block")
        end = next((j for j in range(i + 2, len(text)) if text[j].startswith("```")), None)
        if end is None:
            raise SystemExit(f"{path}:{i + 2}: the block after the marker never closes")
        body = tuple(line.rstrip() for line in text[i + 2 : end])
        yield Claim(path, i + 1, m.group(2), body, m.group(1) is not None, (i + 2, end))


def measured_claims(path: Path = MEASURED) -> Iterator[Claim]:
    from briq.experiments import measured  # the one reader of the file, checks and all

    for name, entry in measured(str(path)).items():
        lines = tuple(str(x).rstrip() for x in entry["lines"])
        yield Claim(path, 0, entry["command"], lines, True, entry=name)


def all_claims(root: Path = ROOT) -> list[Claim]:
    claims = [c for f in doc_files(root) for c in doc_claims(f)]
    return claims + list(measured_claims(root / "briq" / "data" / "measured.toml"))


def argv(command: str) -> list[str]:
    """A doc's command as this interpreter runs it: ``briq`` and ``python`` are this Python's."""
    words = shlex.split(command)
    if words[0] == "briq":
        return [sys.executable, "-m", "briq.cli", *words[1:]]
    if words[0] == "python":
        return [sys.executable, *words[1:]]
    return words


def run(command: str, cwd: Path = ROOT, timeout: float = 1800) -> tuple[int, str, str]:
    env = {**os.environ, "PYTHONHASHSEED": "0"}
    p = subprocess.run(
        argv(command), cwd=cwd, capture_output=True, text=True, timeout=timeout, env=env
    )
    return p.returncode, p.stdout, p.stderr


def holds(claim: Sequence[str], printed: Sequence[str]) -> bool:
    """Every line of ``claim`` is a line of ``printed``, in order; ``...`` skips lines, and
    without one the lines must follow each other."""
    if not any(line.strip() and line.strip() not in SKIP for line in claim):
        return False  # an empty block claims nothing: it must not pass for a check
    out = [line.rstrip() for line in printed]
    parts: list[list[str]] = [[]]
    for line in claim:
        if line.strip() in SKIP:
            parts.append([])
        else:
            parts[-1].append(line.rstrip())
    at = 0
    for part in parts:
        if not part:
            continue
        found = next(
            (i for i in range(at, len(out) - len(part) + 1) if out[i : i + len(part)] == part),
            None,
        )
        if found is None:
            return False
        at = found + len(part)
    return True


def check(claims: Sequence[Claim], root: Path = ROOT) -> list[tuple[Claim, list[str], str]]:
    """Run each claim's command once; the failures: (claim, printed lines, why)."""
    outputs: dict[str, tuple[int, str, str]] = {}
    failed = []
    for c in claims:
        t0 = time.perf_counter()
        if c.command not in outputs:
            outputs[c.command] = run(c.command)  # in the repository, whichever docs
        code, out, err = outputs[c.command]
        printed = out.splitlines()
        where = f"{c.path.relative_to(root)}:{c.line}" if c.entry is None else (
            f"{c.path.relative_to(root)} [{c.entry}]"
        )  # fmt: skip
        if code != 0:
            why = f"exit {code}: {err.strip().splitlines()[-1] if err.strip() else ''}"
        elif not holds(c.pattern(), printed):
            why = "lines differ"
        else:
            why = ""
        print(f"{'ok  ' if not why else 'FAIL'}  {where:<28} {time.perf_counter() - t0:6.1f} s  "
              f"{c.command}{'  (' + why + ')' if why else ''}")  # fmt: skip
        if why:
            failed.append((c, printed, why))
            if why == "lines differ":
                kept = [line for line in c.lines if line.strip() not in SKIP]
                sys.stdout.writelines(
                    "      " + d + "\n"
                    for d in difflib.unified_diff(
                        kept, printed, "docs", "printed", lineterm="", n=1
                    )
                )
    return failed


def _replacement(c: Claim, printed: list[str]) -> list[str]:
    """The block's new lines: the measured entry's lines matched by their label (the
    text before the first run of two spaces), else the whole output."""
    if c.entry is None:
        return printed
    by_label = {re.split(r"\s{2,}", p.strip(), maxsplit=1)[0]: p for p in printed}
    new = []
    for line in c.lines:
        label = re.split(r"\s{2,}", line.strip(), maxsplit=1)[0]
        new.append(by_label.get(label, line))
    return new


def update(failed: Sequence[tuple[Claim, list[str], str]], root: Path = ROOT) -> None:
    head = subprocess.run(
        ["git", "rev-parse", "--short", "HEAD"], cwd=root, capture_output=True, text=True
    ).stdout.strip()
    by_file: dict[Path, list[tuple[Claim, list[str]]]] = {}
    for c, printed, why in failed:
        if why == "lines differ":
            by_file.setdefault(c.path, []).append((c, printed))
    for path, items in by_file.items():
        if path == root / "briq" / "data" / "measured.toml":
            text = path.read_text(encoding="utf-8")
            for c, printed in items:
                for old, new in zip(c.lines, _replacement(c, printed), strict=True):
                    text = text.replace(f'    "{old}",', f'    "{new}",', 1)
                text = re.sub(
                    rf'(\[{re.escape(c.entry or "")}\]\ncommand = "[^"]*"\ncommit = ")[^"]*"',
                    rf'\g<1>{head}"', text,
                )  # fmt: skip
            path.write_text(text, encoding="utf-8")
        else:
            lines = path.read_text(encoding="utf-8").splitlines()
            for c, printed in sorted(items, key=lambda x: -x[0].line):
                assert c.span is not None
                lines[c.span[0] : c.span[1]] = _replacement(c, printed)
            path.write_text("\n".join(lines) + "\n", encoding="utf-8")
        print(f"updated {path.relative_to(root)}")


# ------------------------------------------------------------------ the README, in order


def readme_commands(path: Path = ROOT / "README.md") -> list[str]:
    """Every command of the README's ```sh blocks, in order (comments dropped, ``\\``
    continuations joined; ``pip install`` left out: the caller installed briq, with
    the extras the README's commands need)."""
    text = path.read_text(encoding="utf-8").splitlines()
    commands, inside, pending = [], False, ""
    for line in text:
        if line.startswith("```"):
            inside = line.strip() == "```sh" and not inside
            continue
        if not inside:
            continue
        body = re.sub(r"\s+#\s.*$", "", line).rstrip()
        if not body.strip() or body.lstrip().startswith("#"):
            continue
        if body.endswith("\\"):
            pending += body[:-1] + " "
            continue
        commands.append((pending + body).strip())
        pending = ""
    return [_without_pip(c) for c in commands if _without_pip(c)]


def _without_pip(command: str) -> str:
    """``pip install X && Y`` is ``Y`` (the walk runs on what the caller installed), and
    the test suite is no step of the walk (it runs this walk's own test)."""
    parts = [p.strip() for p in command.split("&&")]
    return " && ".join(p for p in parts if not p.startswith(("pip install", "python -m pytest")))


def run_readme(commands: Sequence[str], workdir: Path, timeout: float) -> list[tuple[str, str]]:
    """Run ``commands`` in order in ``workdir`` (where the repository's examples/ and
    benchmarks/ are); the failures: (command, why)."""
    for name in ("examples", "benchmarks"):
        if not (workdir / name).exists():
            shutil.copytree(ROOT / name, workdir / name)
    failed = []
    bin_dir = workdir / ".bin"
    bin_dir.mkdir(exist_ok=True)
    briq = bin_dir / "briq"
    briq.write_text(f'#!/bin/sh\nexec "{sys.executable}" -m briq.cli "$@"\n')
    briq.chmod(0o755)
    env = {**os.environ, "PATH": f"{bin_dir}{os.pathsep}{os.environ.get('PATH', '')}"}
    for command in commands:
        t0 = time.perf_counter()
        try:
            p = subprocess.run(
                command, shell=True, cwd=workdir, capture_output=True, text=True,
                timeout=timeout, env=env, stdin=subprocess.DEVNULL,
            )  # fmt: skip
            why = "" if p.returncode == 0 else f"exit {p.returncode}: {p.stderr.strip()[-300:]}"
        except subprocess.TimeoutExpired:
            why = f"still running after {timeout:.0f} s"
        print(f"{'ok  ' if not why else 'FAIL'}  {time.perf_counter() - t0:7.1f} s  {command}")
        if why:
            print(f"      {why}")
            failed.append((command, why))
    return failed


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--expensive", action="store_true", help="also the claims marked expensive")
    ap.add_argument("--update", action="store_true", help="rewrite the blocks that differ")
    ap.add_argument("--only", default=None, help="only the claims whose command contains this")
    ap.add_argument("--list", action="store_true", help="list the claims, run nothing")
    ap.add_argument("--readme", action="store_true",
                    help="run every command of the README's sh blocks in order, in a temporary folder")  # fmt: skip
    ap.add_argument("--timeout", type=float, default=1800, help="--readme: seconds per command")
    a = ap.parse_args()
    if a.readme:
        with tempfile.TemporaryDirectory(prefix="briq-readme-") as tmp:
            failed_readme = run_readme(readme_commands(), Path(tmp), a.timeout)
        print(f"{len(failed_readme)} of the README's commands failed")
        return 1 if failed_readme else 0
    claims = [c for c in all_claims() if (a.expensive or not c.expensive)]
    if a.only:
        claims = [c for c in claims if a.only in c.command]
    if not claims:  # a check of nothing is no check
        print(f"no claim matches{' --only ' + repr(a.only) if a.only else ''}", file=sys.stderr)
        return 2
    if a.list:
        for c in claims:
            print(
                f"{'expensive' if c.expensive else 'cheap    '}  {c.path.relative_to(ROOT)}:{c.line}  {c.command}"
            )
        return 0
    failed = check(claims)
    print(f"{len(claims) - len(failed)} of {len(claims)} claims hold")
    if failed and a.update:
        update(failed)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
