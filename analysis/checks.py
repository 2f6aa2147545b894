"""One verdict: a measured value, what it should be, the tolerance, and where the
expectation comes from (the dissertation equation, figure or table it tests).
"""

import math
from dataclasses import asdict, dataclass

__all__ = ["Check", "relative_check", "absolute_check", "bound_check"]


@dataclass
class Check:
    """A single pass/fail comparison.

    ``expected`` is computed from component values or model parameters by an
    independent route (an equation, a datasheet figure); ``dissertation`` is the
    number the text quotes, shown beside it and never used as the verdict.
    """
    name: str
    ref: str
    measured: float
    expected: float
    tolerance: float
    unit: str
    passed: bool
    kind: str = "relative"
    dissertation: object = None
    stage: str = ""
    note: str = ""

    @property
    def difference(self):
        """measured - expected, and for relative checks also as a fraction."""
        return self.measured - self.expected

    def as_record(self):
        """A JSON-ready dict (NaN becomes None)."""
        record = asdict(self)
        for key, value in record.items():
            if isinstance(value, float) and not math.isfinite(value):
                record[key] = None
        record["difference"] = None if record["measured"] is None or record["expected"] is None \
            else self.difference
        return record


def relative_check(name, ref, measured, expected, tolerance, unit, **extra):
    """Pass when |measured - expected| <= tolerance * |expected|."""
    measured, expected = float(measured), float(expected)
    ok = math.isfinite(measured) and abs(measured - expected) <= tolerance * abs(expected)
    return Check(name, ref, measured, expected, tolerance, unit, ok, "relative", **extra)


def absolute_check(name, ref, measured, expected, tolerance, unit, **extra):
    """Pass when |measured - expected| <= tolerance (same unit)."""
    measured, expected = float(measured), float(expected)
    ok = math.isfinite(measured) and abs(measured - expected) <= tolerance
    return Check(name, ref, measured, expected, tolerance, unit, ok, "absolute", **extra)


def bound_check(name, ref, measured, limit, unit, **extra):
    """Pass when measured <= limit (an error bound; expected is 0)."""
    measured = float(measured)
    ok = math.isfinite(measured) and measured <= limit
    return Check(name, ref, measured, 0.0, float(limit), unit, ok, "bound", **extra)
