"""The smoothing cutoff from the data: the band the readings carry.

The readings of a moving array hold the motion's specific force and its products of rates
(up to twice the motion's highest frequency, and the harmonics gravity's rotation adds) above
a white floor of reading noise. Their mean power spectrum over the axes (Welch, Hann windows
of ``SEGMENT_S``, half overlap, linear detrend) is compared with that floor (the median of the
spectrum over the upper half of the band, above rate/4, where no motion reaches): the band is
the highest frequency whose power is ``SNR`` times the floor. Above it the readings hold
noise only, so a cutoff there keeps all the signal and rejects what the differentiated
motion-capture noise adds beyond it. The choice is deterministic (no random numbers, no
iteration) and is rounded up to ``STEP_HZ``.
"""

import numpy as np
from scipy.signal import welch

__all__ = ["readings_band", "choose_cutoff", "cutoff_for", "SNR", "STEP_HZ", "MIN_CUTOFF_HZ", "SEGMENT_S"]

#: Power over the noise floor that still counts as signal (10 dB).
SNR = 10.0
#: The cutoff is rounded up to a multiple of this (Hz).
STEP_HZ = 0.5
#: Never below this (Hz): a slower motion still gets the lowest useful band.
MIN_CUTOFF_HZ = 2.0
#: Welch segment length (s); 1/8 Hz resolution.
SEGMENT_S = 8.0
#: Samples (columns times rows) handed to one Welch call.
BLOCK_SAMPLES = 1 << 18


def readings_band(readings, rate_hz):
    """(band edge in Hz, frequencies, mean spectrum, floor) of the readings (K, n)."""
    z = np.asarray(readings)
    k = len(z)
    nper = int(min(SEGMENT_S * rate_hz, max(16, k // 2)))
    total = None
    block = max(1, BLOCK_SAMPLES // max(k, 1))   # columns at a time: the segments of a long recording stay small
    for j in range(0, z.shape[1], block):
        f, p = welch(z[:, j:j + block].astype(float), fs=rate_hz, nperseg=nper, detrend="linear", axis=0)
        total = p.sum(axis=-1) if total is None else total + p.sum(axis=-1)
    mean = total / z.shape[1]
    floor = float(np.median(mean[f > rate_hz / 4]))
    above = np.flatnonzero((mean > SNR * floor) & (f < rate_hz / 4))
    band = float(f[above].max()) if len(above) else 0.0
    return band, f, mean, floor


def cutoff_for(band, ceiling_hz):
    """The cutoff for a band edge (Hz): rounded up to STEP_HZ, within [MIN_CUTOFF_HZ, ceiling_hz]."""
    cutoff = STEP_HZ * np.ceil(band / STEP_HZ - 1e-9)
    return float(min(max(cutoff, MIN_CUTOFF_HZ), ceiling_hz))


def choose_cutoff(readings, rate_hz, ceiling_hz):
    """(cutoff Hz, band Hz): the band rounded up to STEP_HZ, within [MIN_CUTOFF_HZ, ceiling_hz]."""
    band = readings_band(readings, rate_hz)[0]
    return cutoff_for(band, ceiling_hz), band
