"""The optional C step kernel, briq._speedups; everything else is in pyproject.toml.

``optional=True``: without a C compiler the install still succeeds and briq runs
its pure-Python reference everywhere (``briq --version`` says which one runs).
Floating-point contraction is off so that the kernel's arithmetic is the
reference's, bit for bit (an FMA would round once where Python rounds twice).
"""

import sys

from setuptools import Extension, setup

flags = [] if sys.platform == "win32" else ["-O2", "-ffp-contract=off", "-fno-fast-math"]

setup(
    ext_modules=[
        Extension("briq._speedups", ["briq/_speedups.c"], extra_compile_args=flags, optional=True)
    ]
)
