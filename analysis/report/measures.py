"""Our measures: every row id of the paper's tables (``analysis.paper.PAPER`` and the derived rows) mapped
to our number, read from the results tree and converted to the paper's unit (:func:`collect_ours`), and the
reference curves of ``calibration/`` we compare with."""
import os

import numpy as np
import pandas as pd

from analysis import layout
from analysis.paper import LAYERS, PAPER, SPEEDS_KMH, THICKNESSES_CM
from analysis.paper import eq1_fit as paper_resistance_fit
from analysis.report.derived import MISSING, NOT_RECORDED, derived_values, eq1, finite, paper_specimen_curve, pearson
from analysis.report.tree import Measure, _dig, _keyed, _mean_over_runs, _measure, _runs_with


# The paper's Table 4 / Sec. 3.1 do not name the asphalt thickness; the base model is 16 cm
# (Sec. 3.4 runs the speed study on it), so the velocity rows are compared with our 16 cm run.
VELOCITY_THICKNESS_CM = "16"
REPO_ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
LAB_CURVE_CSV = os.path.join(REPO_ROOT, "calibration", "specimen", "lab_curve.csv")
INSITU_CURVE_CSV = os.path.join(REPO_ROOT, "calibration", "resistance", "insitu_curve.csv")


def _scatter_note(scatter, stage):
    """The seeds' R^2 bound of ``make specimen``'s scatter.json for one stage, as a note ("" without one)."""
    bound = finite(_dig(scatter, f"r2_{stage}_scatter_bound"))
    if bound is None:
        return ""
    mean_curve = finite(_dig(scatter, f"r2_{stage}_mean_curve"))
    text = f"the seeds' scatter alone caps one run's expected R² at {bound:.2f}"
    if mean_curve is not None:
        text += f" (the seeds' mean curve: {mean_curve:.2f})"
    return text + "; specimen/scatter.json"


def _specimen(tree):
    from analysis.summary import aggregate

    out, extras = {}, {}
    agg = tree.json("specimen", layout.SUMMARY_FILE)
    note = ""
    if agg is not None:
        runs = [str(r) for r in (agg.get("runs") or [])]
    else:
        runs = [r for r in _runs_with(tree, "specimen", layout.SUMMARY_FILE) if r.startswith("seed")]
        if runs:
            keys = ("peak_stress_MPa", "strain_at_peak", "r2_pre_peak", "r2_post_peak",
                    "secant_modulus_at_half_peak_MPa", "n_fine", "n_coarse", "n_coarse_disks", "wall_time_s")
            summaries = [tree.json("specimen", r, layout.SUMMARY_FILE) for r in runs]
            runs = [r for r, s in zip(runs, summaries) if isinstance(s, dict)]
            summaries = [s for s in summaries if isinstance(s, dict)]
            keys = [k for k in keys if all(k in s for s in summaries)]
            agg = {"runs": runs, **aggregate(summaries, keys)}
            note = "aggregated by the report from the run folders (no specimen/summary.json)"

    def aggm(key, scale=1.0, row_note=""):
        if agg is None:
            return Measure(experiment="specimen")
        return _measure(agg.get(key), "specimen", runs, agg.get(f"{key}_sd"), agg.get(f"{key}_n"),
                        "; ".join(filter(None, (note, row_note))), scale)

    out["specimen.peak_lab"] = aggm("peak_stress_MPa")
    out["specimen.peak_sim"] = aggm("peak_stress_MPa")
    scatter = tree.json("specimen", layout.SCATTER_FILE)
    out["specimen.r2_pre"] = aggm("r2_pre_peak", row_note=_scatter_note(scatter, "pre_peak"))
    out["specimen.r2_post"] = aggm("r2_post_peak", row_note=_scatter_note(scatter, "post_peak"))
    out["derived.lab_strain_at_peak"] = aggm("strain_at_peak")
    out["derived.lab_secant_modulus"] = aggm("secant_modulus_at_half_peak_MPa")
    out["setup.n_fine_balls"] = aggm("n_fine")
    fits = {r: _dig(tree.json("specimen", r, layout.SUMMARY_FILE), "fit") for r in runs}
    for key, scale, ids in (("A_MPa", 1000.0, ("pre_A_lab", "pre_A_sim")), ("B_MPa", 1000.0, ("pre_B_lab", "pre_B_sim")),
                            ("C_MPa", 1000.0, ("pre_C_lab", "pre_C_sim")), ("m", 1.0, ("post_m_lab", "post_m_sim"))):
        vals = [finite(f.get(key)) if isinstance(f, dict) else None for f in fits.values()]
        mean, sd, n = _mean_over_runs(vals)
        used = [r for r, v in zip(fits, vals) if v is not None]
        for i in ids:
            out[f"specimen.{i}"] = _measure(mean, "specimen", used, sd, n, "mean of the runs' own two-stage fits",
                                            scale)
    disks = [finite((tree.json("specimen", r, layout.SUMMARY_FILE) or {}).get("n_coarse_disks")) for r in runs]
    mean, sd, n = _mean_over_runs(disks)
    out["setup.n_clump_elements"] = _measure(mean, "specimen", [r for r, v in zip(runs, disks) if v is not None], sd, n,
                                             "disks of our in-plane stones")
    radii = [finite(_dig(tree.json("specimen", r, layout.PARAMS_FILE), "derived", "fine_radius_m")) for r in runs]
    mean, sd, n = _mean_over_runs(radii)
    out["setup.fine_ball_diameter"] = _measure(mean, "specimen", [r for r, v in zip(runs, radii) if v is not None],
                                               sd, n, "mean diameter of the mortar spheres", scale=2000.0)
    for key in ("setup.specimen_diameter", "setup.specimen_height", "setup.test_temperature"):
        out[key] = Measure(status=NOT_RECORDED, note="set in lib/specimen.py, not written to results")
    extras["specimen_runs"] = runs
    extras["specimen_series"] = {r: tree.csv("specimen", r, layout.SERIES_FILE) for r in runs}
    return out, extras


def _resistance(tree):
    out, extras = {}, {}
    agg = tree.json("resistance", layout.SUMMARY_FILE)
    runs = [str(r) for r in (agg.get("runs") or [])] if agg else []

    def aggm(key, scale=1.0):
        if agg is None:
            return Measure(experiment="resistance")
        return _measure(agg.get(key), "resistance", runs, agg.get(f"{key}_sd"), agg.get(f"{key}_n"), scale=scale)

    for which in ("meas", "sim"):
        out[f"resistance.Q0_{which}"] = aggm("Q0_kN")
        out[f"resistance.B_{which}"] = aggm("B")
        out[f"resistance.C_{which}"] = aggm("C")
    out["resistance.Z"] = aggm("Z")
    out["resistance.N"] = aggm("N")
    out["derived.meas_fit_peak"] = aggm("peak_resistance_kN")
    out["derived.sim_fit_peak"] = aggm("peak_resistance_kN")
    out["derived.meas_fit_q2mm"] = aggm("resistance_at_2mm_kN")
    out["setup.n_ballast"] = aggm("n_ballast")
    out["setup.n_asphalt"] = aggm("n_asphalt")
    out["setup.n_subgrade"] = aggm("n_subgrade")
    extras["resistance_r2_vs_measured"] = aggm("r2_vs_measured")
    extras["resistance_rmse_vs_measured"] = aggm("rmse_vs_measured_kN")

    # From the series: Pearson r against the in-situ curve, and the displacement at our peak.
    reference = reference_insitu_curve()
    rs, peaks_y, overlaps, used = [], [], [], []
    for run in runs:
        series = tree.csv("resistance", run, layout.SERIES_FILE)
        if series is None or not {"displacement_mm", "resistance_kN"} <= set(series.columns):
            continue
        y = series["displacement_mm"].to_numpy(float)
        q = series["resistance_kN"].to_numpy(float)
        ok = np.isfinite(y) & np.isfinite(q)
        y, q = y[ok], q[ok]
        if len(y) < 3:
            continue
        order = np.argsort(y, kind="stable")
        y, q = y[order], q[order]
        sel = (reference[0] >= y[0]) & (reference[0] <= y[-1])
        r = pearson(reference[1][sel], np.interp(reference[0][sel], y, q)) if sel.sum() >= 3 else None
        rs.append(r)
        overlaps.append((float(reference[0][sel].min()), float(reference[0][sel].max())) if sel.any() else None)
        peaks_y.append(float(y[int(np.argmax(q))]))
        used.append(run)
        extras.setdefault("resistance_series", {})[run] = series
    mean, sd, n = _mean_over_runs(rs)
    out["resistance.correlation"] = _measure(mean, "resistance", [u for u, r in zip(used, rs) if r is not None], sd, n,
                                             "Pearson r of our series vs the in-situ curve over their overlap")
    mean, sd, n = _mean_over_runs(peaks_y)
    out["derived.meas_fit_peak_y"] = _measure(mean, "resistance", used, sd, n, "displacement at our largest Q")
    extras["resistance_overlap"] = next((o for o in overlaps if o), None)
    # Set-up numbers recorded by the resistance run.
    first = runs[0] if runs else None
    s1 = tree.json("resistance", first, layout.SUMMARY_FILE) if first else None
    p1 = tree.json("resistance", first, layout.PARAMS_FILE) if first else None
    out["setup.n_sleepers"] = _measure(_dig(s1, "n_sleepers"), "resistance", [first] if first else [])
    out["setup.push_speed"] = _measure(_dig(s1, "push_speed_m_s"), "resistance", [first] if first else [], scale=1000.0)
    out["setup.boundary_damping"] = _measure(_dig(p1, "bed_calibration", "boundary_damping"), "resistance",
                                             [first] if first else [])
    out["setup.t3_ballast_facet_friction"] = _measure(_dig(p1, "bed_calibration", "ballast_friction"), "resistance",
                                                      [first] if first else [], note="our ballast friction coefficient")
    out["setup.t3_asphalt_friction"] = _measure(_dig(p1, "bed_calibration", "asphalt_friction"), "resistance",
                                                [first] if first else [], note="our asphalt friction coefficient")
    for key in ("setup.t3_asphalt_pb_kn", "setup.t3_asphalt_dp_nratio", "setup.t3_asphalt_dp_sratio",
                "setup.t3_asphalt_pb_ten", "setup.t3_asphalt_pb_coh"):
        out[key] = Measure(status=NOT_RECORDED, note="PFC parameter without a one-to-one YADE counterpart")
    extras["resistance_runs"] = runs
    return out, extras


def _bed(tree):
    out, extras = {}, {}
    # the 16 cm bed (the paper's Figure 9 and its resistance test) first, where there are several
    runs = sorted(_runs_with(tree, "bed", layout.BED_FILE), key=lambda run: layout.thickness_run(0.16) not in run)
    chosen = None
    for run in runs:
        if (tree.json("bed", run, layout.BED_FILE) or {}).get("resolution") == "default":
            chosen = run
            break
    chosen = chosen or (runs[0] if runs else None)
    bed = tree.json("bed", chosen, layout.BED_FILE) if chosen else None
    rr = [chosen] if chosen else []
    out["setup.sleeper_spacing"] = _measure(_dig(bed, "sleeper_spacing_m"), "bed", rr)
    out["setup.ballast_thickness"] = _measure(_dig(bed, "ballast_under_sleeper_m"), "bed", rr)
    passing = _dig(bed, "ballast_passing_sample_pct")
    sieves = _dig(bed, "ballast_sieves_mm")
    for key, size in (("setup.sieve_22_4", 22.4), ("setup.sieve_31_5", 31.5), ("setup.sieve_40", 40.0),
                      ("setup.sieve_50", 50.0), ("setup.sieve_60", 60.0)):
        value = None
        if isinstance(passing, list) and isinstance(sieves, list):
            for s, v in zip(sieves, passing):
                if finite(s) is not None and abs(finite(s) - size) < 1e-6:
                    value = v
        out[key] = _measure(value, "bed", rr, note="gradation of the built bed")
    out["setup.sleeper_buried_depth"] = Measure(status=NOT_RECORDED, note="lib/bed.py BURIED_DEPTH_M, not in results")
    out["setup.n_ballast_shapes"] = Measure(status=NOT_RECORDED, note="lib/bed.py, not in results")
    extras["bed_runs"] = runs
    return out, extras


def _thickness(tree):
    out, extras = {}, {}
    th = tree.json("thickness", layout.SUMMARY_FILE)
    by = _dig(th, "by_thickness_cm") or {}
    run_of = {cm: (_keyed(by, cm) or {}).get("run") for cm in THICKNESSES_CM}

    def layer_value(cm, layer, key, scale=1.0, note=""):
        entry = _keyed(by, cm)
        run = run_of[cm]
        return _measure(_dig(entry, layer, key), "thickness", [run] if run else [], scale=scale, note=note)

    for cm in THICKNESSES_CM:
        for layer in ("ballast", "asphalt", "subgrade"):
            out[f"disp.{cm}.{layer}"] = layer_value(cm, layer, "peak_displacement_mm", 0.1)
            out[f"stress.{cm}.{layer}"] = layer_value(cm, layer, "peak_stress_MPa",
                                                      note="peak compressive stress (static part included)")
    v = VELOCITY_THICKNESS_CM
    for layer in LAYERS:
        out[f"table4.A_{layer}"] = layer_value(v, layer, "velocity_amplitude_m_s")
        out[f"table4.f_{layer}"] = layer_value(v, layer, "velocity_frequency_hz")
        out[f"table4.r2_{layer}"] = layer_value(v, layer, "velocity_r2")
        a = out[f"table4.A_{layer}"]
        out[f"derived.fitted_peak_{layer}"] = Measure(
            value=None if a.value is None else 2.0 * abs(a.value), experiment="thickness", runs=a.runs,
            status="ok" if a.value is not None else MISSING)
    for layer in ("ballast", "asphalt", "subgrade"):
        out[f"velocity.peak_{layer}"] = layer_value(v, layer, "peak_velocity_m_s")
    att = _keyed(_dig(th, "attenuation_ratios"), v)
    runs_v = [run_of[v]] if run_of[v] else []
    out["velocity.atten_ballast_asphalt"] = _measure(_dig(att, "ballast->asphalt"), "thickness", runs_v, scale=100.0)
    out["velocity.atten_asphalt_subgrade"] = _measure(_dig(att, "asphalt->subgrade"), "thickness", runs_v, scale=100.0)
    out["derived.atten_printed_asphalt_subgrade"] = out["velocity.atten_asphalt_subgrade"]
    red = _dig(th, "reduction_ratios", "ballast") or {}
    for quantity, ids in (("peak_displacement_mm", ("disp.reduction_ballast_8_16", "disp.reduction_ballast_16_24")),
                          ("peak_stress_MPa", ("stress.reduction_8_16", "stress.reduction_16_24"))):
        for step, key, pair in (("8->16", ids[0], ("8", "16")), ("16->24", ids[1], ("16", "24"))):
            runs = [run_of[c] for c in pair if run_of[c]]
            out[key] = _measure(_dig(red, quantity, step), "thickness", runs if len(runs) == 2 else [], scale=100.0)
    # Thickness, load and series of the 16 cm run.
    for cm in THICKNESSES_CM:
        out[f"setup.thickness_{cm}"] = _measure(
            _dig(tree.json("thickness", run_of[cm], layout.SUMMARY_FILE) if run_of[cm] else None, "asphalt_thickness_cm"),
            "thickness", [run_of[cm]] if run_of[cm] else [])
    r16 = run_of[v]
    p16 = tree.json("thickness", r16, layout.PARAMS_FILE) if r16 else None
    s16 = tree.json("thickness", r16, layout.SUMMARY_FILE) if r16 else None
    rr = [r16] if r16 else []
    out["setup.eq2_F0"] = _measure(_dig(p16, "parameters", "f0_kN"), "thickness", rr)
    out["setup.eq2_f"] = _measure(_dig(p16, "parameters", "frequency_hz"), "thickness", rr)
    out["setup.eq2_cycles"] = _measure(_dig(p16, "parameters", "cycles"), "thickness", rr)
    peak_load = finite(_dig(s16, "peak_load_kN"))
    out["setup.eq2_peak"] = _measure(None if peak_load is None else abs(peak_load), "thickness", rr,
                                     note="largest downward load applied")
    out["setup.contact_force"] = out["setup.eq2_peak"]
    for key in ("setup.contact_stress", "setup.contact_width"):
        out[key] = Measure(status=NOT_RECORDED, note="the load is applied as a force (load_length_m = 1)")
    series = tree.csv("thickness", r16, layout.SERIES_FILE) if r16 else None
    extras["thickness_run_16"] = r16
    extras["thickness_series_16"] = series
    extras["thickness_cycles_16"] = finite(_dig(p16, "parameters", "cycles"))
    extras["thickness_runs"] = [r for r in run_of.values() if r]
    extras["thickness_dynamic_stress"] = {cm: {layer: finite(_dig(_keyed(by, cm), layer, "dynamic_stress_MPa"))
                                               for layer in LAYERS} for cm in THICKNESSES_CM}
    extras["thickness_sleeper_disp_cm"] = {cm: layer_value(cm, "sleeper", "peak_displacement_mm", 0.1)
                                           for cm in THICKNESSES_CM}
    # Sign and drift of our 16 cm sleeper velocity.
    drift = Measure(experiment="thickness", runs=rr)
    if series is not None and "sleeper_displacement_mm" in series and "sleeper_velocity_m_s" in series:
        d = series["sleeper_displacement_mm"].to_numpy(float)
        vel = series["sleeper_velocity_m_s"].to_numpy(float)
        d, vel = d[np.isfinite(d)], vel[np.isfinite(vel)]
        cycles = extras["thickness_cycles_16"]
        if len(d) and cycles:
            drift = _measure(-(d[-1] - d[0]) / 10.0 / cycles, "thickness", rr,
                             note="net downward sleeper displacement over the run / cycles")
        if len(vel):
            extras["sleeper_velocity_range"] = (float(vel.min()), float(vel.max()))
    out["derived.sleeper_drift_per_cycle"] = drift
    return out, extras


def _speed(tree):
    out, extras = {}, {}
    sp = tree.json("speed", layout.SUMMARY_FILE)
    by = _dig(sp, "by_speed_kmh") or {}
    kinds = {}
    for v in SPEEDS_KMH:
        entry = _keyed(by, v) or {}
        run = entry.get("run")
        rr = [run] if run else []
        # the highest peak of a broadband spectrum jumps between runs; its centroid moves far less (README)
        centroid = finite(entry.get("centroid_frequency_hz"))
        out[f"speed.freq_{v}"] = _measure(
            entry.get("peak_frequency_hz"), "speed", rr,
            note="" if centroid is None else f"the spectrum's centroid is {centroid:.0f} Hz; one run's peak is no "
                                             f"stable figure, README Shortfalls")
        out[f"speed.amp_{v}"] = _measure(entry.get("peak_acceleration_g"), "speed", rr)
        out[f"setup.speed_{v}"] = _measure(v if entry else None, "speed", rr)
        if entry:
            kinds[v] = entry.get("load_data_kind")
    extras["speed_load_kinds"] = kinds
    extras["speed_runs"] = [(_keyed(by, v) or {}).get("run") for v in SPEEDS_KMH if (_keyed(by, v) or {}).get("run")]
    extras["speed_series"] = {v: tree.csv("speed", (_keyed(by, v) or {}).get("run"), layout.SERIES_FILE)
                              for v in SPEEDS_KMH if (_keyed(by, v) or {}).get("run")}
    return out, extras


def collect_ours(tree):
    """Our value for every row id of ``PAPER`` and :func:`derived_values` (missing ones included).

    Parameters
    ----------
    tree : ResultsTree

    Returns
    -------
    ours : dict
        Row id -> :class:`Measure` in the row's unit.
    extras : dict
        Series, run lists and other numbers the figures and Sec. 4 paragraphs use.
    """
    ours, extras = {}, {}
    for part in (_specimen, _resistance, _bed, _thickness, _speed):
        o, e = part(tree)
        ours.update(o)
        extras.update(e)
    for key in list(PAPER) + list(derived_values()):
        ours.setdefault(key, Measure())
    return ours, extras


def reference_insitu_curve():
    """The in-situ reference curve (displacement mm, resistance kN): calibration/resistance/insitu_curve.csv,
    or the paper's measured fit sampled every 0.1 mm on 0-6 mm if that file is absent."""
    if os.path.isfile(INSITU_CURVE_CSV):
        frame = pd.read_csv(INSITU_CURVE_CSV)
        return frame["displacement_mm"].to_numpy(float), frame["resistance_kN"].to_numpy(float)
    y = np.round(np.arange(0.0, 6.05, 0.1), 10)
    return y, eq1(y, paper_resistance_fit("meas"))


def reference_lab_curve():
    """The laboratory reference curve (strain, stress MPa): calibration/specimen/lab_curve.csv, or the
    paper's Table 1 laboratory fit if that file is absent."""
    if os.path.isfile(LAB_CURVE_CSV):
        frame = pd.read_csv(LAB_CURVE_CSV)
        return frame["strain"].to_numpy(float), frame["stress_MPa"].to_numpy(float)
    return paper_specimen_curve("lab")


# Where each row's number of ours comes from: the file and key the report reads, and the function that computed
# it (longest matching row-id prefix wins; see computed_by). "<run>" is the run folder of the row's "our run" cell.
_AGG = "; mean ± SD over the seeds: analysis.summary.aggregate (make specimen)"
COMPUTED_BY = {
    "specimen.peak_": "specimen/summary.json peak_stress_MPa ← analysis.stress_strain.fit_two_stage "
                      "(yade_scripts/specimen.py)" + _AGG,
    "specimen.r2_": "specimen/summary.json r2_pre_peak / r2_post_peak ← analysis.stress_strain.compare_with_reference "
                    "against calibration/specimen/lab_curve.csv (yade_scripts/specimen.py)" + _AGG,
    "specimen.pre_": "specimen/<run>/summary.json fit ← analysis.stress_strain.fit_two_stage (yade_scripts/specimen.py); "
                     "mean over runs: analysis.report.measures._specimen",
    "specimen.post_m": "specimen/<run>/summary.json fit.m ← analysis.stress_strain.fit_two_stage "
                       "(yade_scripts/specimen.py); mean over runs: analysis.report.measures._specimen",
    "derived.lab_strain_at_peak": "specimen/summary.json strain_at_peak ← analysis.stress_strain.fit_two_stage" + _AGG,
    "derived.lab_secant_modulus": "specimen/summary.json secant_modulus_at_half_peak_MPa ← "
                                  "analysis.stress_strain.secant_modulus_at_half_peak" + _AGG,
    "setup.n_fine_balls": "specimen/summary.json n_fine ← lib/specimen.py (yade_scripts/specimen.py)" + _AGG,
    "setup.n_clump_elements": "specimen/<run>/summary.json n_coarse_disks ← lib/specimen.py (yade_scripts/specimen.py)",
    "setup.fine_ball_diameter": "specimen/<run>/params.json derived.fine_radius_m ← yade_scripts/specimen.py",
    "resistance.": "resistance/summary.json Q0_kN, B, Z, C, N ← analysis.resistance.fit_resistance "
                   "(yade_scripts/resistance.py); analysis.summary.aggregate (make resistance)",
    "resistance.correlation": "resistance/<run>/series.csv against calibration/resistance/insitu_curve.csv ← "
                              "analysis.report.derived.pearson (analysis.report.measures._resistance)",
    "derived.meas_fit_peak": "resistance/summary.json peak_resistance_kN ← yade_scripts/resistance.py (largest Q "
                             "of the series); analysis.summary.aggregate",
    "derived.meas_fit_peak_y": "resistance/<run>/series.csv ← analysis.report.measures._resistance (y at the largest Q)",
    "derived.meas_fit_q2mm": "resistance/summary.json resistance_at_2mm_kN ← yade_scripts/resistance.py (the series "
                             "at 2 mm); analysis.summary.aggregate",
    "derived.sim_fit_peak": "resistance/summary.json peak_resistance_kN ← yade_scripts/resistance.py (largest Q of "
                            "the series); analysis.summary.aggregate",
    "setup.n_ballast": "resistance/summary.json n_ballast ← yade_scripts/resistance.py (the built bed)",
    "setup.n_asphalt": "resistance/summary.json n_asphalt ← yade_scripts/resistance.py (the built bed)",
    "setup.n_subgrade": "resistance/summary.json n_subgrade ← yade_scripts/resistance.py (the built bed)",
    "setup.n_sleepers": "resistance/<run>/summary.json n_sleepers ← yade_scripts/resistance.py",
    "setup.push_speed": "resistance/<run>/summary.json push_speed_m_s ← yade_scripts/resistance.py (its parameter)",
    "setup.boundary_damping": "resistance/<run>/params.json bed_calibration.boundary_damping ← yade_scripts/resistance.py",
    "setup.t3_": "resistance/<run>/params.json bed_calibration ← yade_scripts/resistance.py",
    "setup.sleeper_spacing": "bed/<run>/bed.json sleeper_spacing_m ← yade_scripts/bed.py (lib/bed.py)",
    "setup.ballast_thickness": "bed/<run>/bed.json ballast_under_sleeper_m ← yade_scripts/bed.py (lib/bed.py)",
    "setup.sieve_": "bed/<run>/bed.json ballast_passing_sample_pct ← yade_scripts/bed.py (lib/bed.py)",
    "disp.": "thickness/summary.json by_thickness_cm peak_displacement_mm ← analysis.track.layer_summary "
             "(yade_scripts/track.py); analysis.sweeps.thickness_summary",
    "disp.reduction_": "thickness/summary.json reduction_ratios ← analysis.track.successive_reduction_ratios "
                       "(analysis.sweeps.thickness_summary)",
    "stress.": "thickness/summary.json by_thickness_cm peak_stress_MPa ← analysis.track.layer_summary "
               "(yade_scripts/track.py); analysis.sweeps.thickness_summary",
    "stress.reduction_": "thickness/summary.json reduction_ratios ← analysis.track.successive_reduction_ratios "
                         "(analysis.sweeps.thickness_summary)",
    "table4.": "thickness/summary.json by_thickness_cm.16 velocity_* ← analysis.track.fit_velocity "
               "(analysis.track.layer_summary, yade_scripts/track.py)",
    "velocity.peak_": "thickness/summary.json by_thickness_cm.16 peak_velocity_m_s ← analysis.track.layer_summary "
                      "(yade_scripts/track.py)",
    "velocity.atten_": "thickness/summary.json attenuation_ratios.16 ← analysis.track.attenuation_ratios "
                       "(analysis.sweeps.thickness_summary)",
    "derived.atten_printed": "thickness/summary.json attenuation_ratios.16 ← analysis.track.attenuation_ratios "
                             "(analysis.sweeps.thickness_summary)",
    "derived.fitted_peak_": "thickness/summary.json velocity_amplitude_m_s ← analysis.track.fit_velocity; 2|A|: "
                            "analysis.report.measures._thickness",
    "derived.sleeper_drift": "thickness/<run>/series.csv and params.json cycles ← analysis.report.measures._thickness",
    "setup.thickness_": "thickness/<run>/summary.json asphalt_thickness_cm ← yade_scripts/track.py (its parameter)",
    "setup.eq2_": "thickness/<run>/params.json parameters (f0_kN, frequency_hz, cycles) ← yade_scripts/track.py",
    "setup.eq2_peak": "thickness/<run>/summary.json peak_load_kN ← yade_scripts/track.py (the load applied)",
    "setup.contact_force": "thickness/<run>/summary.json peak_load_kN ← yade_scripts/track.py (the load applied)",
    "speed.": "speed/summary.json by_speed_kmh ← analysis.track.ballast_spectrum_peak of each run's series.csv "
              "(analysis.sweeps.speed_summary)",
    "setup.speed_": "speed/summary.json by_speed_kmh ← analysis.sweeps.speed_summary",
    "trend.": "the rows it names ← analysis.report.derived.trend_holds",
}


def computed_by(key, m=None):
    """Where our number of row ``key`` comes from and what computed it (str), the run folder filled in from
    ``m`` (a Measure) where it has one run; with its runs' params.json."""
    prefix = max((p for p in COMPUTED_BY if key.startswith(p)), key=len, default=None)
    if prefix is None:
        return "analysis.report.measures.collect_ours"
    text = COMPUTED_BY[prefix]
    if m is not None and len(m.runs) == 1:
        text = text.replace("<run>", m.runs[0])
    if m is not None and m.runs and m.experiment and layout.PARAMS_FILE not in text:
        run = m.runs[0] if len(m.runs) == 1 else "{" + ",".join(m.runs) + "}"
        text += f"; parameters: {m.experiment}/{run}/params.json"
    return text
