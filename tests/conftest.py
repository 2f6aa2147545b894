"""Shared fixtures: one run of every stage check per test session."""

import pytest

from bioflight.analysis.verification import run


@pytest.fixture(scope="session")
def verification():
    """The verification of the stage netlists, run once (a few seconds; a 300-run
    tolerance Monte Carlo, whose statistical tolerances scale with the run count)."""
    return run(progress=False, mc_runs=300)


def by_prefix(verification, prefix):
    found = [c for c in verification.checks if c.name.startswith(prefix)]
    assert found, f"no checks named {prefix}*"
    return found
