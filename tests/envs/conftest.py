"""Under CI the gym extra is installed: a missing gymnasium or pettingzoo fails the run
instead of skipping every env test (the modules skip on their own elsewhere)."""

import os

if os.environ.get("CI"):
    import gymnasium  # noqa: F401
    import pettingzoo  # noqa: F401
