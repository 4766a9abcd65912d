"""The README's Python examples run as written (they are the first code a newcomer tries)."""

import os
import re
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[2] / "README.md"
BLOCKS = re.findall(r"```python\n(.*?)```", README.read_text(encoding="utf-8"), re.DOTALL)


def test_the_readme_has_python_examples():
    assert len(BLOCKS) >= 3


@pytest.mark.parametrize("code", BLOCKS, ids=[f"block{i}" for i in range(len(BLOCKS))])
def test_a_readme_example_runs(code):
    if "import gymnasium" in code and not os.environ.get("CI"):  # CI installs the gym extra
        pytest.importorskip("gymnasium")
    exec(compile(code, "README.md", "exec"), {})
