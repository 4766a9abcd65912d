"""#22: cli/ had an import cycle step → step_ch6 → run_ch6 → run → step (and step ⇄ step_ch6)
that only a function-level import in cli/step.py kept alive. The session they share
lives in cli/session.py now; every import, at any depth, is counted here."""

from __future__ import annotations

import ast
from pathlib import Path

CLI = Path(__file__).resolve().parents[2] / "cli"


def _imports(path: Path) -> set[str]:
    """The cli/ modules a file imports anywhere (module level, functions, TYPE_CHECKING)."""
    out: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom) and node.module is not None:
            if node.module == "briq.cli":
                out.update(a.name for a in node.names)
            elif node.module.startswith("briq.cli."):
                out.add(node.module.split(".")[2])
        elif isinstance(node, ast.Import):
            out.update(a.name.split(".")[2] for a in node.names if a.name.startswith("briq.cli."))
    return out


def test_cli_imports_form_no_cycle():
    graph = {p.stem: _imports(p) for p in CLI.glob("*.py")}
    assert {"step", "run", "session", "chapters"} <= graph.keys()
    cycles: list[list[str]] = []

    def visit(node: str, path: list[str]) -> None:
        for nxt in sorted(graph.get(node, ())):
            if nxt in path:
                cycles.append([*path[path.index(nxt) :], nxt])
            elif nxt not in done:
                visit(nxt, [*path, nxt])
        done.add(node)

    done: set[str] = set()
    for start in sorted(graph):
        if start not in done:
            visit(start, [start])
    assert cycles == []


def test_run_shares_the_session_not_cli_step():
    assert "step" not in _imports(CLI / "run.py")
    assert "session" in _imports(CLI / "run.py")


def test_no_cli_module_is_a_chapters_own():
    """#22: the ch6 session (cli/step_ch6.py) went into the one session of every mode."""
    assert not (CLI / "step_ch6.py").exists()
