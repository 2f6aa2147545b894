"""Every flight-control study of the report and of ``bioflight flight``, in one place: name ->
(study, checks), in the order the report shows them."""

from bioflight.analysis.flight.fafb import (delay_checks, delay_study, fafb_checks, fafb_study, shape_checks,
                                           shape_study)
from bioflight.analysis.flight.identify import identify_checks, identify_study
from bioflight.analysis.flight.indi import indi_checks, indi_study
from bioflight.analysis.flight.lateral import lateral_checks, lateral_study
from bioflight.analysis.flight.ocellar_loop import loop_setup, ocellar_loop_checks, ocellar_loop_study
from bioflight.analysis.flight.roll import roll_checks, roll_study
from bioflight.analysis.flight.sampled_loop import sampled_checks, sampled_study
from bioflight.analysis.flight.sixdof import sixdof_checks, sixdof_study
from bioflight.analysis.flight.spice_fafb import spice_fafb_checks, spice_fafb_study
from bioflight.analysis.flight.spice_loops import spice_loop_checks, spice_loop_study

__all__ = ["flight_studies"]


def flight_studies(chain=None, say=None):
    """{name: (study, checks)}; ``chain`` is the ocellar board's (exported when None), ``say`` reports
    progress."""
    say = say or (lambda text: None)
    out = {}

    def one(name, study, checks):
        say(f"flight: {name}")
        st = study()
        out[name] = (st, checks(st))
        return st
    one("sixdof", sixdof_study, sixdof_checks)
    one("roll", roll_study, roll_checks)
    one("lateral", lateral_study, lateral_checks)

    def fafb_all():
        fb = fafb_study()
        fb.delays = delay_study(fb.model)
        fb.shapes = shape_study(fb.model)
        return fb
    fb = one("fafb", fafb_all, lambda fb: fafb_checks(fb) + delay_checks(fb.delays, fb.k)
             + shape_checks(fb.shapes, fb.k))
    one("indi", lambda: indi_study(fb.model), indi_checks)
    one("identify", identify_study, identify_checks)
    one("spice_loops", spice_loop_study, spice_loop_checks)
    one("spice_fafb", spice_fafb_study, spice_fafb_checks)
    setup = loop_setup(chain=chain)
    one("ocellar_loop", lambda: ocellar_loop_study(setup), ocellar_loop_checks)
    one("sampled", lambda: sampled_study(setup), sampled_checks)
    return out
