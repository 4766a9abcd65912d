"""briq's re-exports (#22): every name of ``briq.__all__`` imports, each from the module the
type-checking view names, and ``import briq`` alone loads none of the rooms."""

from __future__ import annotations

import ast
import importlib
import subprocess
import sys
from pathlib import Path

import pytest

import briq

INIT = Path(briq.__file__)


def _type_checking_view() -> dict[str, tuple[str, str]]:
    """``name -> (module, name in that module)`` of ``briq/__init__.py``'s TYPE_CHECKING imports."""
    tree = ast.parse(INIT.read_text(encoding="utf-8"))
    (block,) = [
        n for n in tree.body if isinstance(n, ast.If) and ast.unparse(n.test) == "TYPE_CHECKING"
    ]
    return {
        a.asname or a.name: (node.module, a.name)
        for node in block.body
        if isinstance(node, ast.ImportFrom) and node.module is not None
        for a in node.names
    }


@pytest.mark.parametrize("name", briq.__all__)
def test_every_public_name_imports_from_briq(name):
    namespace: dict[str, object] = {}
    exec(f"from briq import {name}", namespace)
    assert namespace[name] is getattr(briq, name)


def test_every_public_name_is_the_object_its_module_defines():
    view = _type_checking_view()
    assert sorted(view) == sorted(set(briq.__all__) - {"__version__"})
    assert len(set(briq.__all__)) == len(briq.__all__)
    for name, (module, own) in view.items():
        assert getattr(briq, name) is getattr(importlib.import_module(module), own), name


def test_dir_lists_every_public_name_before_it_is_used():
    code = "import briq; print(sorted(set(briq.__all__) - set(dir(briq))))"
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert (r.returncode, r.stdout.strip()) == (0, "[]"), r.stderr


def test_import_briq_loads_no_room_until_a_name_is_used():
    code = (
        "import sys, briq\n"
        "print(sorted(m for m in sys.modules if m.startswith('briq')), 'numpy' in sys.modules)\n"
        "briq.Arena\n"
        "print('briq.geometry.arena' in sys.modules, 'briq.agents' in sys.modules)\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert r.stdout.splitlines() == ["['briq', 'briq._version'] False", "True False"], r.stderr


def test_an_unknown_name_is_an_attribute_error():
    with pytest.raises(AttributeError, match="module 'briq' has no attribute 'nope'"):
        briq.nope  # noqa: B018
    with pytest.raises(ImportError, match="cannot import name 'nope' from 'briq'"):
        exec("from briq import nope", {})


def test_the_cli_parses_its_commands_without_the_protocol_or_the_plugins():
    """`briq --version` and every command's option parsing import neither the protocol
    nor importlib.metadata (#22's start-up); the registry reads entry points only when
    a plugin is asked for."""
    code = (
        "import sys, briq.cli.main\n"
        "print('briq.protocol' in sys.modules, 'importlib.metadata' in sys.modules)\n"
        "import briq.chapters.installed\n"
        "briq.chapters.installed.chapter_of('ch4')\n"
        "print('importlib.metadata' in sys.modules)\n"
        "briq.chapters.installed.registry()\n"
        "print('importlib.metadata' in sys.modules)\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    assert r.stdout.split() == ["False", "False", "False", "True"]


def test_neither_import_briq_nor_the_cli_loads_the_hardware_shim():
    """briq.hw (#26) is outside the pure core: `import briq`, the simulator and the CLI's
    module load neither it nor OpenCV nor pyserial (`briq hw` imports them in its commands)."""
    code = (
        "import sys, briq, briq.cli.main\n"
        "briq.load_arena('maze_ch4'); import briq.sim\n"
        "print(sorted(m for m in sys.modules if m.split('.')[0] in ('cv2', 'serial')"
        " or m.startswith('briq.hw') or m == 'briq.cli.hw'))\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert (r.returncode, r.stdout) == (0, "[]\n"), r.stderr


def test_neither_import_briq_nor_the_cli_loads_the_calibration_run():
    """briq.abcsmc (#24) is outside the pure core: `import briq`, briq.calibration and the
    CLI's module load neither it nor pyabc (`briq calibrate` imports them in its commands)."""
    code = (
        "import sys, briq, briq.cli.main, briq.calibration\n"
        "print(sorted(m for m in sys.modules if m.split('.')[0] in ('pyabc', 'cloudpickle')"
        " or m == 'briq.abcsmc' or m == 'briq.cli.calibrate'))\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert (r.returncode, r.stdout) == (0, "[]\n"), r.stderr
