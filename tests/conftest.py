import os
import sys
from pathlib import Path

import pytest
from hypothesis import HealthCheck, settings

_QUIET = [HealthCheck.too_slow, HealthCheck.filter_too_much, HealthCheck.data_too_large]
settings.register_profile("dev", max_examples=40, deadline=None, suppress_health_check=_QUIET)
# CI: more examples, and derandomized so that a run is reproducible (dev runs explore).
settings.register_profile(
    "ci",
    max_examples=150,
    deadline=None,
    suppress_health_check=_QUIET,
    derandomize=True,
    print_blob=True,
)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci" if os.environ.get("CI") else "dev"))


PLUGINS = Path(__file__).resolve().parent / "plugins"


@pytest.fixture
def toy_plugin(monkeypatch):
    """The toy chapter's folder (tests/plugins) on the path, where the registry finds its
    entry point; the registry's caches cleared before and after."""
    from briq.chapters import installed

    monkeypatch.syspath_prepend(str(PLUGINS))
    installed.registry.cache_clear()
    installed.plugins.cache_clear()
    yield
    installed.registry.cache_clear()
    installed.plugins.cache_clear()
    sys.modules.pop("toy_chapter", None)
