"""The Monte Carlo identification as the report runs it: the project's settings for the
3- and 4-ocellus configurations, the settings under which the dissertation's printed angle
columns come out (``dissertation_reading``) for the 3-ocellus one, and for each the
independent expectation of the rate columns (static renders times the filter's factor)."""

from dataclasses import dataclass

from bioflight.models.ocellar.identification import (
    IdentificationSettings,
    dissertation_reading,
    expected_rate_gains_of,
    run_identification,
)
from bioflight.models.ocellar.ocellus import THREE_OCELLI
from bioflight.models.scene import make_scene

__all__ = ["IdentificationStudy", "run_study"]


@dataclass
class IdentificationStudy:
    """Results and expectations, each keyed by configuration name."""
    settings: IdentificationSettings
    results: dict
    expectations: dict
    reading_settings: IdentificationSettings
    reading: dict
    reading_expectations: dict


def _expect(results, settings):
    """Expectations of every configuration of one run (the same poses), shared ocelli rendered once."""
    scene = make_scene(settings.scene_seed, settings.n_boxes)
    first = next(iter(results.values()))
    return expected_rate_gains_of([res.configuration for res in results.values()], scene, settings,
                                  first.positions, first.headings)


def run_study(n_workers=1, progress=False):
    """Run everything; about 20 s of CPU (the report caches it)."""
    settings = IdentificationSettings(n_workers=n_workers)
    results = run_identification(settings=settings, progress=progress)
    reading_settings = dissertation_reading(n_workers=n_workers)
    reading = run_identification((THREE_OCELLI,), settings=reading_settings, progress=progress)
    return IdentificationStudy(settings, results, _expect(results, settings), reading_settings, reading,
                               _expect(reading, reading_settings))
