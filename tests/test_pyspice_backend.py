"""The band-pass stage run twice: batch ngspice and libngspice through PySpice."""

import numpy as np

from bioflight.analysis.ocellar.bandpass_checks import ac_command, measure_stage, stage_deck
from bioflight.analysis.ocellar.values import read_values
from bioflight.analysis.tools.pyspice_backend import run_shared


def test_shared_library_matches_batch(values_file):
    values = read_values(values_file)
    batch = measure_stage(values, values_file)
    f = batch.w / (2 * np.pi)
    shared = run_shared(stage_deck(values_file), [ac_command(batch.stage)], ["frequency", "out"])
    assert len(shared["out"]) == len(batch.h)
    np.testing.assert_allclose(shared["frequency"].real, f, rtol=1e-9)
    np.testing.assert_allclose(shared["out"], batch.h, rtol=1e-9, atol=1e-15)
