"""Component values of the ocellar chain, read from the file the netlists include.

The KiCad schematic is where a value is written. :func:`ensure_values_file` turns it
into ``build/values.inc`` (``.param NAME=VALUE`` lines, and TOL_NAME for the BOM
tolerances); ngspice includes that file in the stage netlists and this module reads
it for the analytic expectations. A hand-written file in the same format can be
given instead for a what-if study. Every value is checked by :func:`parse_spice_number`.
"""

import re
from pathlib import Path

from .errors import ValueFormatError
from .paths import VALUES_FILE
from .spice_numbers import parse_spice_number

__all__ = ["ensure_values_file", "read_values", "require"]

_ASSIGN = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)\s*=\s*(\S+)")


def ensure_values_file(path=None):
    """``path`` if given; otherwise write build/values.inc from the schematic and return it."""
    if path is not None:
        return Path(path)
    from .board import write_values_file
    return write_values_file(VALUES_FILE)


def read_values(path=None):
    """Return {NAME: value} from the ``.param`` lines of a SPICE include file.

    Names are upper-cased (SPICE is case-insensitive). A malformed, negative or
    repeated value raises ValueFormatError naming the file, line and parameter.
    """
    path = ensure_values_file(path)
    try:
        lines = path.read_text().splitlines()
    except OSError as exc:
        raise ValueFormatError(f"{path}: cannot read component values ({exc.strerror})") from None
    values = {}
    for number, line in enumerate(lines, start=1):
        stripped = line.strip()
        if not stripped.lower().startswith(".param"):
            continue
        body = stripped[len(".param"):].split(";")[0]
        pairs = _ASSIGN.findall(body)
        leftover = _ASSIGN.sub("", body).strip()
        if leftover or not pairs:
            raise ValueFormatError(f"{path}:{number}: cannot read {stripped!r} "
                                   "(expected .param NAME=VALUE ...)")
        for name, text in pairs:
            key = name.upper()
            if key in values:
                raise ValueFormatError(f"{path}:{number}: {key} is given twice")
            values[key] = parse_spice_number(text, f"{path.name}:{number}: {key}")
    return values


def require(values, names, source="component values"):
    """Return the values of ``names``, or raise naming the ones that are missing."""
    missing = [n for n in names if n not in values]
    if missing:
        raise ValueFormatError(f"{source}: missing {', '.join(missing)}")
    return [values[n] for n in names]
