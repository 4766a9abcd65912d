"""The optional dependencies of :mod:`briq.envs`: a clear ImportError when one is missing."""

from __future__ import annotations

import importlib
from types import ModuleType

EXTRA_HINT = 'pip install "briq[gym]"'


def require(module: str, what: str) -> ModuleType:
    """Import ``module``, or raise an ImportError naming ``what`` needs it and the extra.

    >>> require("math", "briq.envs").__name__
    'math'
    """
    try:
        return importlib.import_module(module)
    except ImportError as exc:
        raise ImportError(
            f"{what} needs {module}, which is not installed: {EXTRA_HINT} "
            f"(the optional extra 'gym': gymnasium and pettingzoo)"
        ) from exc
