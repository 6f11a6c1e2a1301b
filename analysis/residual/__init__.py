"""Residual diagnosis: what does the measured curve say the simulation lacks?

``analysis residual`` closes the loop between a DEM run and a measurement. Both
records are cleaned (rows with NaN/inf dropped and counted, sorted, repeated x
averaged), the simulated curve ``s`` is interpolated onto the measured abscissae
``x`` over the overlap of the two grids (monotone PCHIP,
:class:`scipy.interpolate.PchipInterpolator`; the overlap must hold
``MIN_OVERLAP_POINTS`` points and ``MIN_OVERLAP_FRACTION`` of the measured range),
gross outliers are set aside (:func:`find_outliers`), and the residual
``r = m - s`` is explained by effects of a catalogue, chosen in stages.

The package, one module a job (each imports only those above it in this list):

- :mod:`~analysis.residual.mechanisms`: the physical reading of each effect per experiment (data);
- :mod:`~analysis.residual.records`: the records as the diagnosis uses them (cleaning, the simulated
  curve's interpolant, the overlap, the data's precision);
- :mod:`~analysis.residual.diagnostics`: summary numbers and the periodogram of a residual;
- :mod:`~analysis.residual.noise`: the AR(1) noise model, the BIC, outliers and the noise profile;
- :mod:`~analysis.residual.effects`: the effect catalogue ``EFFECTS``, its fits and how effects compose;
- :mod:`~analysis.residual.selection`: the staged choice of effects by BIC;
- :mod:`~analysis.residual.structure`: the verdict, whether what the chosen effects leave is noise;
- :mod:`~analysis.residual.diagnosis`: :func:`diagnose`, the whole diagnosis and its JSON result;
- :mod:`~analysis.residual.cli`: the ``analysis residual`` subcommand and its readable summary.

Every name the importers use is here (``from analysis import residual``; ``residual.diagnose``, ...).

Library use::

    result = diagnose(x_m, y_m, x_s, y_s, experiment="track")
    s_fn = simulated_interpolant(x_s, y_s)
    corrected = apply_effects(result["effects"], x, s_fn, x0=result["x_range"][0])

How often it answers right on records of known content: ``python3 -m analysis
residual-survey`` (:mod:`analysis.residual_survey`).
"""
from analysis.io import AnalysisInputError
from analysis.residual.cli import register_cli, run, summary
from analysis.residual.diagnosis import diagnose
from analysis.residual.diagnostics import (SPECTRUM_OVERSAMPLING, frequency_grid, periodogram, residual_diagnostics,
                                           serial_correlation, spectral_peak)
from analysis.residual.effects import (DELAY_BOUND_FRACTION, DELAY_GRID_POINTS, EFFECTS, HARMONIC_MIN_CYCLES,
                                       HARMONIC_STARTS, Effect, FitData, apply_effect, apply_effects, compose, fit_data,
                                       fit_effect)
from analysis.residual.mechanisms import MECHANISMS, mechanism
from analysis.residual.noise import (NOISE_PROFILE_CONFIDENCE, NOISE_PROFILE_MIN_RATIO, OUTLIER_SCALE_WINDOW,
                                     OUTLIER_WINDOW, OUTLIER_Z, PHI_MAX, ar1_fit, bic, bic_ar1, find_outliers,
                                     ljung_box, noise_profile, whiten)
from analysis.residual.records import (MIN_OVERLAP_FRACTION, MIN_OVERLAP_POINTS, PRECISION_FLOOR, SimulatedCurve,
                                       at_precision, average_repeats, clean_record, overlap, simulated_interpolant)
from analysis.residual.selection import AR_ITERATIONS, BIC_MARGIN, MAX_STAGES, PHI_TOLERANCE, rivals, select
from analysis.residual.structure import (BREAKS_ON_LEVEL, CHANGE_POINT_STARTS, LACK_OF_FIT_S_DEGREE,
                                         LACK_OF_FIT_X_DEGREE, LJUNG_BOX_ALPHA, LJUNG_BOX_LAGS, change_point,
                                         change_point_scan, lack_of_fit_basis, verdict)

__all__ = [
    "AnalysisInputError", "register_cli", "run", "summary", "diagnose",
    "SPECTRUM_OVERSAMPLING", "frequency_grid", "periodogram", "residual_diagnostics", "serial_correlation",
    "spectral_peak",
    "DELAY_BOUND_FRACTION", "DELAY_GRID_POINTS", "EFFECTS", "HARMONIC_MIN_CYCLES", "HARMONIC_STARTS", "Effect",
    "FitData", "apply_effect", "apply_effects", "compose", "fit_data", "fit_effect",
    "MECHANISMS", "mechanism",
    "NOISE_PROFILE_CONFIDENCE", "NOISE_PROFILE_MIN_RATIO", "OUTLIER_SCALE_WINDOW", "OUTLIER_WINDOW", "OUTLIER_Z",
    "PHI_MAX", "ar1_fit", "bic", "bic_ar1", "find_outliers", "ljung_box", "noise_profile", "whiten",
    "MIN_OVERLAP_FRACTION", "MIN_OVERLAP_POINTS", "PRECISION_FLOOR", "SimulatedCurve", "at_precision",
    "average_repeats", "clean_record", "overlap", "simulated_interpolant",
    "AR_ITERATIONS", "BIC_MARGIN", "MAX_STAGES", "PHI_TOLERANCE", "rivals", "select",
    "BREAKS_ON_LEVEL", "CHANGE_POINT_STARTS", "LACK_OF_FIT_S_DEGREE", "LACK_OF_FIT_X_DEGREE", "LJUNG_BOX_ALPHA",
    "LJUNG_BOX_LAGS", "change_point", "change_point_scan", "lack_of_fit_basis", "verdict",
]
