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


@pytest.hookimpl(tryfirst=True)  # before xdist's own hook reads the groups
def pytest_collection_modifyitems(config, items):
    """Keep the tests that share one of this suite's module- or class-scoped fixtures on one
    xdist worker (``-n 2 --dist loadgroup``, the README's command), so that the fixture (a
    calibration run, a reference sweep) is computed once, as in a serial run; every other
    test is handed to whichever worker is free."""
    for item in items:
        info = getattr(item, "_fixtureinfo", None)
        if info is None:
            continue
        shared = sorted(
            {
                defs[-1].baseid
                for defs in info.name2fixturedefs.values()
                if defs and defs[-1].scope in ("module", "class") and defs[-1].baseid
            }
        )
        if shared:
            item.add_marker(pytest.mark.xdist_group(shared[0]))
