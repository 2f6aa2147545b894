"""One verdict: a measured value, what it should be, the tolerance, and where the
expectation comes from (the dissertation equation, figure or table it tests) -- and,
as a second and separate verdict, whether the result agrees with the number the
dissertation prints.

``passed`` says whether the simulation does what this project's independent
expectation (an equation evaluated from the component values, a datasheet figure, a
second method) says it should. ``agreement`` says whether the result agrees with the
text: ``agrees``, ``differs`` (then ``explained_by`` names the paragraph of
docs/inconsistencies.md that explains why) or ``n/a`` (the text gives no number).
A check can pass and differ from the dissertation: the band-pass peak gain is 1.9,
as (3.3) says, where (3.4) and the text say 18.2.
"""

import json
import math
from dataclasses import dataclass
from numbers import Real

import numpy as np

__all__ = ["Check", "relative_check", "absolute_check", "bound_check", "floor_check", "versus_text", "AGREEMENTS",
           "records_json", "INCONSISTENCIES"]

AGREEMENTS = ("agrees", "differs", "n/a")
INCONSISTENCIES = "docs/inconsistencies.md"


@dataclass
class Check:
    """A single pass/fail comparison, with the dissertation's value beside it.

    ``expected`` is computed from component values or model parameters by an
    independent route; ``dissertation`` is the number (or, where the text gives none,
    the words) the text states, never used for ``passed``.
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
    agreement: str = "n/a"
    explained_by: object = None
    stage: str = ""
    note: str = ""
    strict: bool = False

    def __post_init__(self):
        # numpy booleans and numbers never reach the record: a JSON reader must see true/false
        self.passed = bool(self.passed)
        self.measured, self.expected, self.tolerance = (float(self.measured), float(self.expected),
                                                        float(self.tolerance))
        if isinstance(self.dissertation, (np.floating, np.integer)):
            self.dissertation = float(self.dissertation)
        if self.agreement not in AGREEMENTS:
            raise ValueError(f"check {self.name}: agreement must be one of {AGREEMENTS}, got {self.agreement!r}")
        if (self.dissertation is None) != (self.agreement == "n/a"):
            raise ValueError(f"check {self.name}: agreement {self.agreement!r} with dissertation value "
                             f"{self.dissertation!r}; give both (versus_text) or neither")

    @property
    def difference(self):
        """measured - expected."""
        return self.measured - self.expected

    def as_record(self):
        """A JSON-ready dict with native types (NaN becomes None)."""
        record = {"name": self.name, "ref": self.ref, "measured": self.measured, "expected": self.expected,
                  "tolerance": self.tolerance, "unit": self.unit, "passed": self.passed,
                  "dissertation": self.dissertation, "agreement": self.agreement,
                  "explained_by": self.explained_by, "kind": self.kind, "strict": self.strict, "stage": self.stage,
                  "note": self.note, "difference": self.difference}
        for key, value in record.items():
            if isinstance(value, float) and not math.isfinite(value):
                record[key] = None
        return record


def versus_text(dissertation, measured=None, rel=0.05, absolute=None, explained_by=None, agreement=None):
    """The dissertation fields of a check: {'dissertation', 'agreement', 'explained_by'}.

    For a number, agreement is decided from ``measured``: within ``rel`` (relative; the
    text prints two or three figures) or ``absolute``. For words, or to overrule the
    number, pass ``agreement``. ``explained_by`` is the anchor in docs/inconsistencies.md
    (``"amax-peak"``) that explains a difference.
    """
    if dissertation is None:
        return {"dissertation": None, "agreement": "n/a", "explained_by": None}
    if agreement is None:
        if not isinstance(dissertation, Real) or measured is None:
            raise ValueError("a dissertation value given as words needs an explicit agreement")
        d, m = float(dissertation), float(measured)
        close = abs(m - d) <= absolute if absolute is not None else abs(m - d) <= rel * abs(d)
        agreement = "agrees" if math.isfinite(m) and close else "differs"
    link = f"{INCONSISTENCIES}#{explained_by}" if explained_by and agreement == "differs" else None
    return {"dissertation": dissertation, "agreement": agreement, "explained_by": link}


def _finite(x):
    return math.isfinite(x)


def relative_check(name, ref, measured, expected, tolerance, unit, **extra):
    """Pass when |measured - expected| <= tolerance * |expected|."""
    measured, expected = float(measured), float(expected)
    ok = _finite(measured) and _finite(expected) and abs(measured - expected) <= tolerance * abs(expected)
    return Check(name, ref, measured, expected, tolerance, unit, ok, "relative", **extra)


def absolute_check(name, ref, measured, expected, tolerance, unit, **extra):
    """Pass when |measured - expected| <= tolerance (same unit)."""
    measured, expected = float(measured), float(expected)
    ok = _finite(measured) and _finite(expected) and abs(measured - expected) <= tolerance
    return Check(name, ref, measured, expected, tolerance, unit, ok, "absolute", **extra)


def bound_check(name, ref, measured, limit, unit, strict=False, **extra):
    """Pass when measured <= limit (or < limit with ``strict``); expected is 0."""
    measured = float(measured)
    ok = _finite(measured) and (measured < limit if strict else measured <= limit)
    return Check(name, ref, measured, 0.0, float(limit), unit, ok, "bound", strict=strict, **extra)


def floor_check(name, ref, measured, floor, unit, **extra):
    """Pass when measured >= floor; expected is 0 and ``tolerance`` holds the floor."""
    measured = float(measured)
    ok = not math.isnan(measured) and measured >= floor     # +inf (nothing in reach) passes
    return Check(name, ref, measured, 0.0, float(floor), unit, ok, "floor", **extra)


def _native(obj):
    if isinstance(obj, np.bool_):
        return bool(obj)
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.floating):
        return None if not np.isfinite(obj) else float(obj)
    raise TypeError(f"{type(obj).__name__} is not JSON data")


def records_json(record):
    """JSON text of a report record; numpy scalars become native, anything else is an error."""
    return json.dumps(record, indent=1, default=_native, allow_nan=False) + "\n"
