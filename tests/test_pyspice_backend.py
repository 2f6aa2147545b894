"""The band-pass stage run twice: batch ngspice and libngspice through PySpice."""

import numpy as np

from bioflight.analysis.bandpass_checks import ac_command, measure_stage, stage_deck
from bioflight.analysis.paths import VALUES_FILE
from bioflight.analysis.pyspice_backend import run_shared
from bioflight.analysis.values import read_values


def test_shared_library_matches_batch():
    values = read_values()
    batch = measure_stage(values, VALUES_FILE)
    f = batch.w / (2 * np.pi)
    shared = run_shared(stage_deck(VALUES_FILE), [ac_command()], ["frequency", "out"])
    assert len(shared["out"]) == len(batch.h)
    np.testing.assert_allclose(shared["frequency"].real, f, rtol=1e-9)
    np.testing.assert_allclose(shared["out"], batch.h, rtol=1e-9, atol=1e-15)
