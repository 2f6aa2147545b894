"""Tiny studies for tests/test_pipeline.py: importable by a spawned worker (tests/ is on the path)."""

import os


def power(x, n=2):
    return x ** n


def where(x):
    """The process a study ran in, beside its argument."""
    return x, os.getpid()


def broken(name):
    from bioflight.analysis.tools.errors import BioflightError
    raise BioflightError(f"{name}: a study that fails")


def add(x, base=0):
    return base + x
