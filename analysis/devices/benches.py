"""Small helpers shared by the test benches: deck headers and slope/crossing finders."""

import numpy as np

from bioflight.analysis.tools.paths import MODELS_LIB_DIR, STAGES_DIR

__all__ = ["ISL_LIB", "TSL_LIB", "ADXL_LIB", "STAGES_LIB", "header", "slope", "crossing"]

ISL_LIB = MODELS_LIB_DIR / "isl28208.lib"
TSL_LIB = MODELS_LIB_DIR / "tsl14s.lib"
ADXL_LIB = MODELS_LIB_DIR / "adxl335.lib"
STAGES_LIB = STAGES_DIR / "stages.lib"


def header(title, *includes):
    """Title line and absolute ``.include`` lines for a bench deck."""
    lines = [f"* {title}"] + [f".include {path.resolve()}" for path in includes]
    return "\n".join(lines) + "\n"


def slope(x, y):
    """Least-squares slope of y against x (a DC-sweep gain)."""
    return float(np.polyfit(np.asarray(x, float), np.asarray(y, float), 1)[0])


def crossing(x, y, level):
    """First x where y falls through ``level`` (linear interpolation), or NaN."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    below = np.nonzero(y < level)[0]
    if len(below) == 0 or below[0] == 0:
        return float("nan")
    k = below[0]
    return float(np.interp(level, [y[k], y[k - 1]], [x[k], x[k - 1]]))
