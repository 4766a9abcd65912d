import os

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
