"""Analysis of arms and trajectories on NumPy/SciPy: spectra, resonance tables,
mode-count convergence, payload sweeps, linear state-space models and summary
tables. Every number about the arm itself (frequencies, kinematics, energies,
linearisation) comes from the C++ core through :class:`flexarm.Arm`; this
module only samples, transforms and tabulates.

Tables are :class:`pandas.DataFrame` objects; :func:`format_table` prints them
as text, Markdown, LaTeX, CSV or HTML for a paper or a report.

One module per concept: :mod:`.signals` (trajectories, named signals, summary
statistics), :mod:`.spectra` (power spectral densities), :mod:`.peaks`
(resonance peaks and tables), :mod:`.frequencies` (natural-frequency tables,
mode convergence, payload sweeps), :mod:`.state_space` (linear models),
:mod:`.sensors` (output matrices), :mod:`.tables` (formatting). Every name is
importable from ``flexarm.analysis`` itself.
"""


from __future__ import annotations

from .frequencies import mode_convergence, mode_table, natural_frequency_table, payload_sweep
from .peaks import (MATCH_TOLERANCE_BINS, PEAK_FLOOR_DECADES, PEAK_PROMINENCE_DECADES, PEAK_RELATIVE_HEIGHT,
                    PEAK_WINDOW_BINS, find_resonance_peaks, match_peaks, resonance_table)
from .sensors import SENSORS, sensor_matrix
from .signals import (TrajectoryData, accuracy_line, as_trajectory, end_effector_path, energies, get_signal,
                      signal_names, summary_statistics, tip_deflections)
from .spectra import MIN_SPECTRUM_SAMPLES, _sample_rate, power_spectral_density, spectral_resolution, welch_segment
from .state_space import state_space, to_control
from .tables import format_table

__all__ = [
    "TrajectoryData",
    "as_trajectory",
    "signal_names",
    "get_signal",
    "tip_deflections",
    "end_effector_path",
    "energies",
    "welch_segment",
    "MIN_SPECTRUM_SAMPLES",
    "power_spectral_density",
    "spectral_resolution",
    "find_resonance_peaks",
    "match_peaks",
    "resonance_table",
    "natural_frequency_table",
    "mode_table",
    "mode_convergence",
    "payload_sweep",
    "state_space",
    "sensor_matrix",
    "to_control",
    "summary_statistics",
    "accuracy_line",
    "format_table",
]

