"""Strict parsing of SPICE numbers such as ``1.1k``, ``470n`` or ``2.2meg``.

ngspice itself ignores letters after a scale factor, so ``1.1kk`` silently reads as
1.1 kOhm and ``abc`` as 0. Component values are therefore checked here, before any
simulation, and rejected unless they are plain positive numbers with an optional
scale factor and an optional unit from a short list.
"""

import re

from .errors import ValueFormatError

__all__ = ["SCALE", "parse_spice_number"]

SCALE = {"t": 1e12, "g": 1e9, "meg": 1e6, "k": 1e3, "mil": 25.4e-6, "m": 1e-3,
         "u": 1e-6, "n": 1e-9, "p": 1e-12, "f": 1e-15}
_UNITS = ("", "ohm", "ohms", "f", "h", "v", "a", "hz", "s")
_NUMBER = re.compile(r"^([+-]?(?:\d+\.?\d*|\.\d+)(?:e[+-]?\d+)?)(meg|mil|[tgkmunpf])?([a-z]*)$",
                     re.IGNORECASE)


def parse_spice_number(text, where, allow_zero=False):
    """Return the value of a SPICE number, or raise ValueFormatError.

    Parameters
    ----------
    text : str
        The number as written, e.g. ``"1.1k"``.
    where : str
        What the number is, for the message (``"values.inc:7: RS"``).
    allow_zero : bool
        Accept 0 (a supply or offset may be zero; a component value may not).
    """
    raw = str(text).strip()
    match = _NUMBER.match(raw)
    expected = "a positive number with an optional scale factor, e.g. 1.1k, 470n, 2.2meg"
    if not match:
        raise ValueFormatError(f"{where} = {raw!r} is not a SPICE number (expected {expected})")
    mantissa, scale, unit = match.groups()
    if unit.lower() not in _UNITS:
        hint = f"'{scale}{unit}' has letters after the scale factor" if scale else f"unknown unit '{unit}'"
        raise ValueFormatError(f"{where} = {raw!r}: {hint} (expected {expected})")
    value = float(mantissa) * (SCALE[scale.lower()] if scale else 1.0)
    if value < 0 or (value == 0 and not allow_zero):
        raise ValueFormatError(f"{where} = {raw!r} must be positive (expected {expected})")
    return value
