"""briq.testing: hypothesis strategies and protocol checkers for your own controllers and shims.

- :mod:`briq.testing.strategies`: valid rule bases, membership terms, arenas,
  observation streams, protocol lines (valid and every kind of bad), learner states;
- :func:`check_controller`: does a command keep ``briq step``'s protocol promises?
  (``briq check -- COMMAND`` on the command line);
- :func:`check_shim`: does a shim talk to a controller as the protocol asks?

Needs the ``testing`` extra (``pip install "briq[testing]"``: hypothesis and
jsonschema); ``import briq`` never imports this package. Unlike the pure core,
the checkers run processes: they are tools for tests, like ``briq.cli``.
docs/testing.md has an example of each.
"""

try:
    import hypothesis  # noqa: F401
    import jsonschema  # noqa: F401
except ImportError as exc:  # pragma: no cover - depends on the environment
    raise ImportError(
        f'briq.testing needs the testing extra ({exc.name} is missing): pip install "briq[testing]"'
    ) from exc

from briq.testing.controller import PROMISES, CheckError, ControllerReport, check_controller
from briq.testing.shim import SHIM_PROMISES, ShimReport, check_shim

__all__ = [
    "PROMISES",
    "SHIM_PROMISES",
    "CheckError",
    "ControllerReport",
    "ShimReport",
    "check_controller",
    "check_shim",
]
