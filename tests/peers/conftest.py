"""Peers are required under CI (the bench extra is installed there): a skip must not hide a gap."""

import importlib
import os

import pytest


def require(module: str):
    try:
        return importlib.import_module(module)
    except ImportError:
        if os.environ.get("CI"):
            raise
        pytest.skip(f"{module} is not installed (pip install -e '.[bench]')")
