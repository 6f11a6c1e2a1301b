"""Angles of the plane biaxial test (numpy only; never imports yade).

Conventions: compression positive. The axial strain eps_1 is the platens'
closing over the height at the start of shearing; the volumetric strain eps_v
is the relative loss of the sample's area (plane model: area stands for
volume), so a dilating sample has a falling eps_v. Stresses in kPa.

- Mobilised friction angle: sin phi = (sigma1 - sigma3) / (sigma1 + sigma3)
  (Mohr-Coulomb without cohesion; sigma1 / sigma3 = 3 gives 30 deg).
- Dilatancy angle (plane strain, the 2D model's case): with principal strain
  increments d eps_1, d eps_3, d eps_v = d eps_1 + d eps_3 and d gamma =
  d eps_1 - d eps_3, sin psi = -d eps_v / d gamma = -r / (2 - r), r = d eps_v / d eps_1.
  The test's dilatancy angle is that of the largest dilation rate (most negative r).
- Inertial number of the shearing: I = strain_rate * d50 * sqrt(rho / sigma3);
  I <= 1e-3 is quasi-static.
"""
import math

import numpy as np

from analysis.io import AnalysisInputError, checked_pair, write_json

# the series.csv columns this module reads
STRAIN = "axial_strain"
VOLUMETRIC = "volumetric_strain"
ANGLE = "friction_angle_deg"
# windows (axial strain) of the summary's figures: smoke samples are noisy, one sample's maximum is not a peak
PEAK_WINDOW = 0.005  # the peak: of a running mean over 0.5 % of axial strain
AT_STRAIN_WINDOW = 0.02  # the angle at 10 %: the mean over 9-11 %
DILATANCY_WINDOW = 0.02  # the dilation rate: slopes fitted over 2 % of axial strain
SUMMARY_ANGLES = ("peak_friction_angle_deg", "friction_angle_at_10pct_deg", "dilatancy_angle_deg")


def friction_angle_deg(sigma1, sigma3):
    """Mobilised friction angle (deg) from the principal stresses.

    Parameters
    ----------
    sigma1, sigma3 : float or array_like
        Major and minor principal stresses, any one unit (compression positive, sigma3 > 0).

    Returns
    -------
    float or numpy.ndarray
        asin((sigma1 - sigma3) / (sigma1 + sigma3)) in degrees (negative where sigma1 < sigma3).
    """
    s1, s3 = np.asarray(sigma1, float), np.asarray(sigma3, float)
    if np.any(s3 <= 0) or np.any(s1 + s3 <= 0):
        raise AnalysisInputError("friction angle: sigma3 and sigma1 + sigma3 must be positive (compression)")
    out = np.degrees(np.arcsin(np.clip((s1 - s3) / (s1 + s3), -1.0, 1.0)))
    return float(out) if out.ndim == 0 else out


def dilatancy_angle_deg(rate):
    """Plane-strain dilatancy angle (deg) from r = d eps_v / d eps_1 (compression positive).

    Parameters
    ----------
    rate : float or array_like
        Slope of the volumetric strain against the axial strain (-); negative when dilating.

    Returns
    -------
    float or numpy.ndarray
        asin(-r / (2 - r)) in degrees: 0 at constant volume, positive when dilating.
    """
    r = np.asarray(rate, float)
    out = np.degrees(np.arcsin(np.clip(-r / (2.0 - r), -1.0, 1.0)))
    return float(out) if out.ndim == 0 else out


def inertial_number(strain_rate, d50_m, density_kg_m3, pressure_pa):
    """Inertial number I = strain_rate * d50 * sqrt(density / pressure) (-).

    Parameters
    ----------
    strain_rate : float
        Axial strain rate (1/s).
    d50_m : float
        Median particle size (m).
    density_kg_m3 : float
        Particle density (kg/m^3), as the dynamics sees it.
    pressure_pa : float
        Confining stress (Pa).
    """
    if d50_m <= 0 or density_kg_m3 <= 0 or pressure_pa <= 0:
        raise AnalysisInputError("inertial number: d50, density and pressure must be positive")
    return float(abs(strain_rate) * d50_m * math.sqrt(density_kg_m3 / pressure_pa))


def strain_rate_for(inertial, d50_m, density_kg_m3, pressure_pa):
    """The strain rate (1/s) at which the shearing has inertial number ``inertial``: I / (d50 sqrt(rho / p))."""
    return float(inertial / inertial_number(1.0, d50_m, density_kg_m3, pressure_pa))


def _checked(strain, values, name, min_points=3):
    x, y = checked_pair(strain, values, STRAIN, name, min_points, what="biaxial", unit="samples")
    if np.any(np.diff(x) <= 0):
        raise AnalysisInputError(f"biaxial: {STRAIN} must increase from sample to sample")
    return x, y


def running_mean(strain, values, window):
    """Mean of ``values`` over the samples within +/- window/2 of each sample's strain (same units as strain)."""
    x, y = _checked(strain, values, "values", min_points=1)
    lo = np.searchsorted(x, x - 0.5 * window, side="left")
    hi = np.searchsorted(x, x + 0.5 * window, side="right")
    csum = np.concatenate([[0.0], np.cumsum(y)])
    return (csum[hi] - csum[lo]) / (hi - lo)


def peak_angle(strain, angle_deg, window=PEAK_WINDOW):
    """The peak of the mobilised friction angle, after a running mean over ``window`` of axial strain.

    Parameters
    ----------
    strain : array_like
        Axial strain (-), increasing.
    angle_deg : array_like
        Mobilised friction angle (deg) at each sample.
    window : float
        Width (axial strain, -) of the running mean; 0 takes the largest sample.

    Returns
    -------
    dict
        ``peak_friction_angle_deg`` (deg) and ``axial_strain_at_peak`` (-).
    """
    x, y = _checked(strain, angle_deg, ANGLE)
    smooth = running_mean(x, y, window) if window > 0 else y
    i = int(np.argmax(smooth))
    return {"peak_friction_angle_deg": float(smooth[i]), "axial_strain_at_peak": float(x[i])}


def angle_at(strain, angle_deg, at=0.10, window=AT_STRAIN_WINDOW):
    """Mean mobilised friction angle (deg) over axial strains at +/- window/2 (-) of ``at`` (-).

    With no sample in the window (sparse sampling) the angle is interpolated at ``at``;
    a record that ends before ``at`` is an error.
    """
    x, y = _checked(strain, angle_deg, ANGLE)
    if x[-1] < at - 0.5 * window or x[0] > at:
        raise AnalysisInputError(f"biaxial: the record spans axial strain {x[0]:.4f}-{x[-1]:.4f}, not {at}")
    inside = np.abs(x - at) <= 0.5 * window
    return float(np.mean(y[inside])) if inside.any() else float(np.interp(at, x, y))


def max_dilatancy(strain, volumetric, window=DILATANCY_WINDOW):
    """Largest dilation rate and its dilatancy angle, from least-squares slopes of eps_v over eps_1.

    Parameters
    ----------
    strain : array_like
        Axial strain eps_1 (-), increasing.
    volumetric : array_like
        Volumetric strain eps_v (-, compression positive).
    window : float
        Axial strain span (-) of each local fit (centred on every sample that has a full window).

    Returns
    -------
    dict
        ``dilation_rate`` (-min d eps_v / d eps_1, -; positive when the sample dilates),
        ``dilatancy_angle_deg`` (deg) and ``axial_strain_at_max_dilation`` (-).
    """
    x, v = _checked(strain, volumetric, VOLUMETRIC)
    if x[-1] - x[0] < window:
        raise AnalysisInputError(f"biaxial: the record spans {x[-1] - x[0]:.4f} of axial strain, less than "
                                 f"the dilatancy window {window}")
    best = None
    for i, centre in enumerate(x):
        sel = np.abs(x - centre) <= 0.5 * window
        if centre - 0.5 * window < x[0] or centre + 0.5 * window > x[-1] or sel.sum() < 3:
            continue
        slope = float(np.polyfit(x[sel], v[sel], 1)[0])
        if best is None or slope < best[0]:
            best = (slope, float(centre))
    if best is None:
        raise AnalysisInputError(f"biaxial: fewer than 3 samples in every {window} window of axial strain")
    return {"dilation_rate": -best[0], "dilatancy_angle_deg": dilatancy_angle_deg(best[0]),
            "axial_strain_at_max_dilation": best[1]}


def angles(strain, angle_deg, volumetric, at=0.10):
    """The summary's angles of one test: peak, at ``at`` axial strain, dilatancy (see the functions)."""
    out = peak_angle(strain, angle_deg)
    out["friction_angle_at_10pct_deg" if at == 0.10 else f"friction_angle_at_{at:g}_deg"] = angle_at(
        strain, angle_deg, at)
    out.update(max_dilatancy(strain, volumetric))
    return out


def series_angles(path):
    """:func:`angles` of a run's series.csv (columns axial_strain, friction_angle_deg, volumetric_strain)."""
    from analysis.io import read_columns

    strain, angle, volumetric = read_columns(path, (STRAIN, ANGLE, VOLUMETRIC), min_rows=3)
    return angles(strain, angle, volumetric)


def confinement_summary(summaries):
    """Study summary of a biaxial sweep from its run summaries ({run: summary}).

    Returns
    -------
    dict
        ``by_confinement_kPa``: {"10": {peak_friction_angle_deg, friction_angle_at_10pct_deg,
        dilatancy_angle_deg, inertial_number, rolling_resistance, run}, ...}, lowest first.
    """
    by = {}
    for run, s in sorted(summaries.items(), key=lambda kv: kv[1]["confining_kPa"]):
        key = f"{s['confining_kPa']:g}"
        if key in by:
            raise AnalysisInputError(f"biaxial: runs {by[key]['run']!r} and {run!r} have the same confinement {key} kPa")
        by[key] = {k: s[k] for k in SUMMARY_ANGLES}
        by[key].update(inertial_number=s["inertial_number"], rolling_resistance=s["rolling_resistance"], run=run)
    resolutions = sorted({s["resolution"] for s in summaries.values()})
    return {"by_confinement_kPa": by, "resolution": resolutions[0] if len(resolutions) == 1 else resolutions}


def register_cli(subparsers):
    from analysis.cli import add_runs_command

    add_runs_command(subparsers, "summarize-biaxial",
                     "results/biaxial/summary.json: the angles of the biaxial runs by confinement", _cli_summary,
                     folder_help="results/biaxial")
    cmd = subparsers.add_parser("biaxial-angles",
                                help="peak, 10 %% and dilatancy angles of one biaxial series.csv")
    cmd.add_argument("series", help="results/biaxial/<run>/series.csv")
    cmd.add_argument("--json", action="store_true")
    cmd.set_defaults(func=_cli_angles)


def _cli_summary(args):
    from analysis.cli import print_result
    from analysis.summary import read_run_summaries

    result = confinement_summary(read_run_summaries(args.folder, args.runs))
    write_json(args.out, result)
    print_result(result, args.json)
    return 0


def _cli_angles(args):
    from analysis.cli import print_result

    print_result(series_angles(args.series), args.json)
    return 0
