"""Peers are required under CI (the bench extra is installed there): a skip must not hide a gap."""

import importlib
import os

import pytest

HOW = "pip install -e '.[bench]'"


def require(module: str):
    """Import a peer library at a test module's top.

    Without it, the module's tests are skipped with the reason; with the environment
    variable ``CI`` set, the missing peer is an error that fails the run instead.
    """
    if not os.environ.get("CI"):
        return pytest.importorskip(module, reason=f"peer {module} is not installed ({HOW})")
    try:
        return importlib.import_module(module)
    except ImportError as exc:
        raise ImportError(
            f"peer {module} is required when CI is set (the bench extra): {HOW}"
        ) from exc
