"""Identification from recorded data: free oscillations, two peaks, spectra, sine sweeps."""

from flexlab.identify.free_oscillation import (
    FreeOscillationResult,
    damping_ratio_from_log_decrement,
    identify_free_oscillation,
    identify_two_peaks,
)
from flexlab.identify.repeated import (
    RepeatedFreeOscillation,
    average_free_oscillations,
    identify_repeated,
)
from flexlab.identify.spectrum import amplitude_spectrum, power_spectrum, spectrum_peaks
from flexlab.identify.sweep import SweepIdentification, identify_sweep

__all__ = ["FreeOscillationResult", "RepeatedFreeOscillation", "SweepIdentification",
           "amplitude_spectrum", "average_free_oscillations", "damping_ratio_from_log_decrement",
           "identify_free_oscillation", "identify_repeated", "identify_sweep",
           "identify_two_peaks", "power_spectrum", "spectrum_peaks"]
