"""Two-stage stress-strain fit of the uniaxial compression test (the paper's Table 1).

Up to the peak: sigma = A*eps + B*eps**2 + C*eps**3 (linear least squares).
After the peak: the normalised power law sigma/sigma_p = (eps/eps_p)**(-m),
the paper's "y = 1/x**m" read in peak-normalised coordinates.
Strains are plain ratios (m/m), stresses in MPa unless a column says otherwise.
"""
import numpy as np
from scipy import linalg, optimize

from analysis.io import AnalysisInputError, checked_pair, read_columns

MIN_POINTS_PER_STAGE = 4
# The curve must fall at least this far below its peak afterwards to count as "having a peak".
MIN_POST_PEAK_DROP = 0.05


def r_squared(observed, predicted):
    """Coefficient of determination 1 - SS_res / SS_tot of ``predicted`` for ``observed``."""
    observed, predicted = np.asarray(observed, float), np.asarray(predicted, float)
    ss_tot = np.sum((observed - observed.mean()) ** 2)
    if ss_tot == 0:
        return float("nan")
    return float(1.0 - np.sum((observed - predicted) ** 2) / ss_tot)


def _checked(strain, stress):
    strain, stress = checked_pair(strain, stress, "strain", "stress", 2 * MIN_POINTS_PER_STAGE)
    back = np.flatnonzero(np.diff(strain) < 0)
    if back.size:  # a compression record in the order it was loaded; a shuffled one has no "before the peak"
        i = int(back[0]) + 1
        raise AnalysisInputError(f"strain must not decrease along the record: row {i} has {strain[i]:g} after "
                                 f"{strain[i - 1]:g} (sort the file by strain or by time)")
    return strain, stress


def find_peak(strain, stress):
    """Index of the peak stress; raises if the curve has no peak followed by softening.

    Returns
    -------
    int
    """
    strain, stress = _checked(strain, stress)
    i = int(np.argmax(stress))
    if stress[i] <= 0:
        raise AnalysisInputError("no peak: stress is never positive")
    after = stress[i:]
    if i < MIN_POINTS_PER_STAGE - 1 or len(after) < MIN_POINTS_PER_STAGE or after.min() > (1 - MIN_POST_PEAK_DROP) * stress[i]:
        raise AnalysisInputError(
            f"no peak: the curve must rise over >= {MIN_POINTS_PER_STAGE} points and then fall by "
            f">= {100 * MIN_POST_PEAK_DROP:.0f}% over >= {MIN_POINTS_PER_STAGE} points "
            f"(maximum {stress[i]:.4g} at point {i} of {len(stress)})")
    return i


def secant_modulus_at_half_peak(strain, stress):
    """Secant modulus at half the peak stress, on the rising branch (units of ``stress`` per unit strain).

    The strain at half the peak is interpolated on the branch up to the peak (its running maximum, so that a
    dip does not fold it), not read at the nearest sample.

    Parameters
    ----------
    strain : array_like
        Axial strain (-), increasing.
    stress : array_like
        Axial stress, e.g. MPa (the modulus is then in MPa).

    Returns
    -------
    float
    """
    strain, stress = _checked(strain, stress)
    i = int(np.argmax(stress))
    half = 0.5 * stress[i]
    return float(half / np.interp(half, np.maximum.accumulate(stress[:i + 1]), strain[:i + 1]))


def pre_peak_model(strain, a, b, c):
    """sigma = A*eps + B*eps**2 + C*eps**3."""
    strain = np.asarray(strain, float)
    return a * strain + b * strain ** 2 + c * strain ** 3


def post_peak_model(strain, peak_strain, peak_stress, m):
    """sigma = sigma_p * (eps / eps_p)**(-m), for eps >= eps_p."""
    return peak_stress * (np.asarray(strain, float) / peak_strain) ** (-m)


def fit_pre_peak(strain, stress):
    """Least-squares A, B, C of the growth segment (no constant term: sigma(0) = 0)."""
    design = np.column_stack([strain, strain ** 2, strain ** 3])
    coef, *_ = linalg.lstsq(design, stress)
    return coef


def fit_post_peak(strain, stress, peak_strain, peak_stress):
    """Exponent m of the normalised power law, by nonlinear least squares."""
    popt, _ = optimize.curve_fit(lambda e, m: post_peak_model(e, peak_strain, peak_stress, m),
                                 strain, stress, p0=[1.0], bounds=(0.0, 50.0))
    return float(popt[0])


def fit_two_stage(strain, stress):
    """Fit both stages of a stress-strain curve with a peak.

    Parameters
    ----------
    strain : array_like
        Axial strain (-), compression positive.
    stress : array_like
        Axial stress (MPa), compression positive.

    Returns
    -------
    dict
        peak_stress_MPa, strain_at_peak, A_MPa, B_MPa, C_MPa, m, r2_fit_pre_peak,
        r2_fit_post_peak (each fit against the curve itself), n_pre, n_post.
    """
    strain, stress = _checked(strain, stress)
    i = find_peak(strain, stress)
    eps_p, sig_p = float(strain[i]), float(stress[i])
    pre_e, pre_s = strain[: i + 1], stress[: i + 1]
    post_e, post_s = strain[i:], stress[i:]
    a, b, c = fit_pre_peak(pre_e, pre_s)
    m = fit_post_peak(post_e, post_s, eps_p, sig_p)
    return {
        "peak_stress_MPa": sig_p,
        "strain_at_peak": eps_p,
        "A_MPa": float(a), "B_MPa": float(b), "C_MPa": float(c),
        "m": m,
        "r2_fit_pre_peak": r_squared(pre_s, pre_peak_model(pre_e, a, b, c)),
        "r2_fit_post_peak": r_squared(post_s, post_peak_model(post_e, eps_p, sig_p, m)),
        "n_pre": int(i + 1), "n_post": int(len(strain) - i),
    }


def _on_reference_strains(ref_strain, strain, stress):
    """``stress`` interpolated onto ``ref_strain`` within the curve's own strain range, NaN outside it."""
    order = np.argsort(strain)
    strain, stress = strain[order], stress[order]
    out = np.full(len(ref_strain), np.nan)
    inside = (ref_strain >= strain[0]) & (ref_strain <= strain[-1])
    out[inside] = np.interp(ref_strain[inside], strain, stress)
    return out


def compare_with_reference(ref_strain, ref_stress, strain, stress):
    """R^2 of a curve against a reference curve, per stage of the reference.

    The curve is interpolated onto the reference strains (within its own strain
    range); each stage is split at the reference's peak.

    Returns
    -------
    dict
        r2_pre_peak, r2_post_peak, rmse_pre_peak_MPa, rmse_post_peak_MPa,
        n_reference_pre, n_reference_post (reference points compared; the fit's
        own ``n_pre``/``n_post`` count the fitted curve's points).
    """
    ref_strain, ref_stress = _checked(ref_strain, ref_stress)
    strain, stress = _checked(strain, stress)
    on_ref = _on_reference_strains(ref_strain, strain, stress)
    i = int(np.argmax(ref_stress))
    inside = np.isfinite(on_ref)
    result = {}
    for stage, mask in (("pre_peak", np.arange(len(ref_strain)) <= i), ("post_peak", np.arange(len(ref_strain)) >= i)):
        sel = mask & inside
        if sel.sum() < MIN_POINTS_PER_STAGE:
            result[f"r2_{stage}"] = float("nan")
            result[f"rmse_{stage}_MPa"] = float("nan")
        else:
            predicted = on_ref[sel]
            result[f"r2_{stage}"] = r_squared(ref_stress[sel], predicted)
            result[f"rmse_{stage}_MPa"] = float(np.sqrt(np.mean((ref_stress[sel] - predicted) ** 2)))
        result[f"n_reference_{stage.split('_')[0]}"] = int(sel.sum())  # not n_pre/n_post: those count the fitted curve
    return result


# the seeds' mean curve against the reference, per stage: the headline figures of a specimen study
MEAN_CURVE_KEYS = ("r2_pre_peak_mean_curve", "r2_post_peak_mean_curve")


def seed_scatter(ref_strain, ref_stress, curves, names=None):
    """How far the packings' scatter alone keeps one run's R^2 from the reference, per stage.

    Runs that differ only in their seed scatter about the model's mean curve. Were that mean
    the reference exactly, one run would still miss it by the scatter, so its expected R^2
    against the reference is ``1 - sum_j var_j / SS_tot``, where ``var_j`` is the runs' sample
    variance at reference strain ``j`` and ``SS_tot`` the reference's sum of squares about its
    mean over the same points. No calibration of the mean curve gives a run a higher expected
    R^2 while the scatter stays: it is the bound a calibration target such as R^2 >= 0.99 must
    be read against. The runs' mean curve is compared with the reference too.

    Each curve is interpolated onto the reference strains within its own strain range (as in
    :func:`compare_with_reference`); a reference point counts where at least two curves cover it.

    Parameters
    ----------
    ref_strain, ref_stress : array_like
        Reference curve: strain (-) and stress (MPa); the stages split at its peak.
    curves : sequence of (strain, stress) pairs
        The runs' curves, strain (-) and stress (MPa); at least two.
    names : sequence of str, optional
        The runs' names, for error messages (default: run 1, run 2, ...).

    Returns
    -------
    dict
        Per stage (``pre_peak``, ``post_peak``): ``r2_{stage}_scatter_bound`` (the expected R^2 of
        one run if the mean curve were the reference), ``r2_{stage}_mean_curve`` (the runs' mean
        curve against the reference), ``scatter_sd_{stage}_MPa`` (the runs' RMS standard deviation
        about their mean over the points) and ``n_reference_{stage}_shared`` (points compared); and
        ``n_runs``. NaN where fewer than ``MIN_POINTS_PER_STAGE`` points are shared.
    """
    ref_strain, ref_stress = _checked(ref_strain, ref_stress)
    if len(curves) < 2:
        raise AnalysisInputError(f"seed scatter needs at least 2 runs, got {len(curves)}")
    grid = np.full((len(curves), len(ref_strain)), np.nan)
    for k, (strain, stress) in enumerate(curves):
        try:
            strain, stress = _checked(strain, stress)
        except AnalysisInputError as exc:
            raise AnalysisInputError(f"{names[k] if names else f'run {k + 1}'}: {exc}") from None
        grid[k] = _on_reference_strains(ref_strain, strain, stress)
    covered = np.sum(np.isfinite(grid), axis=0) >= 2
    i = int(np.argmax(ref_stress))
    index = np.arange(len(ref_strain))
    result = {"n_runs": len(curves)}
    for stage, mask in (("pre_peak", index <= i), ("post_peak", index >= i)):
        sel = mask & covered
        result[f"n_reference_{stage}_shared"] = int(sel.sum())
        keys = (f"r2_{stage}_scatter_bound", f"r2_{stage}_mean_curve", f"scatter_sd_{stage}_MPa")
        if sel.sum() < MIN_POINTS_PER_STAGE:
            result.update({key: float("nan") for key in keys})
            continue
        observed = ref_stress[sel]
        ss_tot = float(np.sum((observed - observed.mean()) ** 2))
        variance = np.nanvar(grid[:, sel], axis=0, ddof=1)
        mean_curve = np.nanmean(grid[:, sel], axis=0)
        bound = 1.0 - float(variance.sum()) / ss_tot if ss_tot > 0 else float("nan")
        result.update(dict(zip(keys, (bound, r_squared(observed, mean_curve), float(np.sqrt(variance.mean()))))))
    return result


def register_cli(subparsers):
    cmd = subparsers.add_parser("fit-stress-strain", help="two-stage fit of a uniaxial stress-strain curve (Table 1)")
    cmd.add_argument("file", help="CSV with a header row")
    cmd.add_argument("--strain-column", default="strain")
    cmd.add_argument("--stress-column", default="stress_MPa")
    cmd.add_argument("--reference", help="reference CSV (e.g. the laboratory curve) to compare against")
    cmd.add_argument("--json", action="store_true", help="print JSON")
    cmd.set_defaults(func=_cli)

    cmd = subparsers.add_parser(
        "specimen-scatter",
        help="how far the seeds' scatter keeps one run's R^2 from the laboratory curve, per stage")
    cmd.add_argument("files", nargs="+", help="the runs' series.csv (at least two seeds)")
    cmd.add_argument("--reference", required=True, help="reference CSV (calibration/specimen/lab_curve.csv)")
    cmd.add_argument("--strain-column", default="strain")
    cmd.add_argument("--stress-column", default="stress_MPa")
    cmd.add_argument("--out", help="also write the result to this JSON file (whole or not at all)")
    cmd.add_argument("--summary", help="an existing summary.json (make specimen's aggregate) that gains the seeds' "
                                       f"mean-curve R^2 ({', '.join(MEAN_CURVE_KEYS)})")
    cmd.add_argument("--json", action="store_true", help="print JSON")
    cmd.set_defaults(func=_cli_scatter)


def _cli_scatter(args):
    from analysis.cli import print_result
    from analysis.io import read_json, write_json

    columns = [args.strain_column, args.stress_column]
    summary = None
    if args.summary:  # read before any work: a missing or malformed summary stops here
        try:
            summary = read_json(args.summary)
        except (OSError, ValueError) as exc:
            raise AnalysisInputError(f"--summary {args.summary}: {exc}") from None
        if not isinstance(summary, dict):
            raise AnalysisInputError(f"--summary {args.summary}: not a JSON object")
    ref = read_columns(args.reference, columns, min_rows=2)
    curves = [read_columns(path, columns, min_rows=2) for path in args.files]
    result = {"runs": list(args.files), "reference": args.reference, **seed_scatter(ref[0], ref[1], curves, names=args.files)}
    if args.out:
        write_json(args.out, result)
    if summary is not None:
        write_json(args.summary, {**summary, **{key: result[key] for key in MEAN_CURVE_KEYS}})
    print_result(result, args.json)
    return 0


def _cli(args):
    from analysis.cli import fit_file, print_result

    result = fit_file(args.file, [args.strain_column, args.stress_column], fit_two_stage, compare_with_reference,
                      args.reference, min_rows=2)
    print_result(result, args.json)
    return 0
