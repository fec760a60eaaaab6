"""Amplitude spectrum of a uniformly sampled response."""

import numpy as np


def amplitude_spectrum(signal: np.ndarray, dt: float, mesh_frequency: float | None = None):
    """(frequency, amplitude) of ``signal`` (Hann window, mean removed).

    Amplitudes are single-sided and window-corrected, so a sine of amplitude A shows as
    A; frequencies are in Hz, or in units of the mesh frequency if it is given (Hz).
    """
    s = np.asarray(signal, float)
    s = s - s.mean()
    window = np.hanning(len(s))
    spec = np.fft.rfft(s * window)
    amp = 2.0 * np.abs(spec) / window.sum()
    freq = np.fft.rfftfreq(len(s), dt)
    if mesh_frequency:
        freq = freq / mesh_frequency
    return freq, amp
