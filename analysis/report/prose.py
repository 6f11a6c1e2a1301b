"""Tables and prose of the report: one comparison table per part of the paper (number and trend rows), the
experiments overview and closed-loop tables, the paragraphs on the speed ensemble and the push rate, the
paper figures that look physically doubtful, and how the paper was read (``READINGS``)."""
import glob
import math
import os

import numpy as np

from analysis import layout
from analysis.paper import LAYERS, PAPER, THICKNESSES_CM, TRENDS
from analysis.paper import value as paper_value
from analysis.report.derived import (MISSING, NOT_APPLICABLE, NOT_RECORDED, attenuation_percent, derived_values,
                                     difference, finite, fits_agreement, fmt, table4_drift_per_cycle_cm, trend_holds,
                                     y_max_for_correlation)
from analysis.report.measures import computed_by
from analysis.report.tree import _dig, format_provenance, read_loop

# The study's 1 mm/s push (yade_scripts/resistance.table's run).
STUDY_RESISTANCE_RUN = layout.runs("resistance")[0]


GROUPS = (
    ("specimen", "Uniaxial compression of the asphalt graded gravel (§2.1, Table 1, Fig. 4)"),
    ("resistance", "Longitudinal ballast resistance (§2.2, Eq. 1, Figs. 5-9)"),
    ("velocity", "Velocity by layer (§3.1, Table 4, Fig. 12); ours: the 16 cm run"),
    ("displacement", "Vertical dynamic displacement by layer and thickness (§3.2, Fig. 13)"),
    ("stress", "Vertical dynamic stress by layer and thickness (§3.3, Fig. 14)"),
    ("speed", "Ballast acceleration spectrum by train speed (§3.4, Fig. 16); synthesized loads"),
    ("setup", "Model set-up numbers the paper reports (§2.1, §2.2, Tables 2-3, §3.1, §3.4)"),
)


# Typical resilient modulus range of a ballast layer, for the order-of-magnitude check of Sec. 4 (MPa).
BALLAST_LAYER_MODULUS_MPA = (100.0, 300.0)


# =============================================================================
# The tables
# =============================================================================
HEADERS = ("id", "quantity", "source", "paper", "ours", "unit", "Δ (ours - paper)", "Δ %", "trend agrees?", "our run",
           "read from ← computed by")


def _ours_cell(m):
    if m.value is None:
        return m.status if m.status in (MISSING, NOT_RECORDED) else MISSING
    text = fmt(m.value)
    if m.n and m.n > 1:
        text += f" ± {fmt(m.sd)}" if m.sd is not None else ""
        text += f" (n={m.n})"
    return text


def _run_cell(tree, m):
    if m.value is None:
        return m.status if m.status == NOT_RECORDED else MISSING
    return format_provenance(tree, m.experiment, m.runs)


def number_row(tree, key, entry, m):
    """Cells of one number row (see ``HEADERS``)."""
    d, pct = difference(m.value, entry["value"])
    if m.value is None:
        d_cell = pct_cell = m.status if m.status == NOT_RECORDED else MISSING
    else:
        d_cell = f"{'+' if d >= 0 else ''}{fmt(d)}"
        pct_cell = NOT_APPLICABLE if pct is None else (f"{pct:+.1f} %" if abs(pct) < 1e4 else f"{pct:+.2e} %")
    quantity = entry["quantity"] + (f" [{entry['note']}]" if entry.get("note") else "")
    if m.value is not None and m.note:
        quantity += f" (ours: {m.note})"
    return [key, quantity, entry["source"], entry["printed"], _ours_cell(m), entry["unit"], d_cell, pct_cell,
            "", _run_cell(tree, m), NOT_RECORDED if m.status == NOT_RECORDED else computed_by(key, m)]


def _sequence_text(values, unit, holds, direction):
    if any(v is None for v in values):
        return MISSING
    sep = {"decreasing": " > ", "increasing": " < "}.get(direction, ", ")
    verdict = {"decreasing": ("falls", "does not fall"), "increasing": ("rises", "does not rise"),
               "flat": ("flat", "not flat")}[direction]
    text = sep.join(fmt(v) for v in values) if holds else ", ".join(fmt(v) for v in values)
    extra = ""
    if direction == "flat":
        a = np.asarray(values, float)
        extra = f", spread {100 * np.ptp(a) / np.mean(np.abs(a)):.1f} % of mean"
    return f"{text} {unit}{extra}: {verdict[0] if holds else verdict[1]}"


def trend_row(tree, key, trend, ours):
    """Cells of one trend row: the paper's claim and its own numbers, ours, and whether they agree."""
    unit = PAPER[trend["sequences"][0][0]]["unit"]
    paper_seqs = [[paper_value(k) for k in seq] for seq in trend["sequences"]]
    ours_seqs = [[ours[k].value for k in seq] for seq in trend["sequences"]]
    paper_holds = trend_holds(paper_seqs, trend["direction"])
    ours_holds = trend_holds(ours_seqs, trend["direction"])
    paper_cell = f"{trend['claim']}; its numbers: " + "; ".join(
        _sequence_text(s, unit, trend_holds([s], trend["direction"]), trend["direction"]) for s in paper_seqs)
    if ours_holds is None:
        ours_cell = agrees = run = MISSING
    else:
        ours_cell = "; ".join(_sequence_text(s, unit, trend_holds([s], trend["direction"]), trend["direction"])
                              for s in ours_seqs)
        agrees = "yes" if ours_holds else "no"
        experiments = {ours[k].experiment for seq in trend["sequences"] for k in seq}
        runs = []
        for seq in trend["sequences"]:
            for k in seq:
                for r in ours[k].runs:
                    if r not in runs:
                        runs.append(r)
        run = format_provenance(tree, experiments.pop(), runs) if len(experiments) == 1 else MISSING
    quantity = trend["quantity"] + (f" [{trend['note']}]" if trend.get("note") else "")
    if paper_holds is False:
        quantity += " [the paper's own numbers do not show it]"
    return [key, quantity, trend["source"], paper_cell, ours_cell, unit, NOT_APPLICABLE, NOT_APPLICABLE, agrees, run,
            computed_by(key)]


def comparison_tables(tree, ours):
    """One table per group: number rows (``PAPER``) then trend rows (``TRENDS``), and the derived table.

    Returns
    -------
    list of (title, rows, anchor)
        ``rows``: lists of cells in the order of ``HEADERS``; ``anchor``: the group's name, the section's
        link target (``report/index.html#specimen``; README's status table links to it).
    """
    tables = []
    for group, title in GROUPS:
        rows = [number_row(tree, k, e, ours[k]) for k, e in PAPER.items() if e["group"] == group]
        rows += [trend_row(tree, k, t, ours) for k, t in TRENDS.items() if t["group"] == group]
        tables.append((title, rows, group))
    derived = derived_values()
    tables.append(("Derived from the paper's published fits (not printed in the paper)",
                   [number_row(tree, k, e, ours[k]) for k, e in derived.items()], "derived"))
    return tables


def experiments_overview(tree, extras):
    """Rows: experiment, summary file, status, provenance of its runs."""
    rows = []
    specs = (("specimen", "specimen/summary.json", extras.get("specimen_runs") or []),
             ("resistance", "resistance/summary.json", extras.get("resistance_runs") or []),
             ("thickness", "thickness/summary.json", extras.get("thickness_runs") or []),
             ("speed", "speed/summary.json", extras.get("speed_runs") or []),
             ("bed", "bed/*/bed.json", extras.get("bed_runs") or []))
    for name, summary, runs in specs:
        present = bool(glob.glob(tree.path(*summary.split("/"))))
        rows.append([name, summary, "present" if present else MISSING,
                     format_provenance(tree, name, runs) if runs else MISSING])
    loop = read_loop(tree)
    rows.append(["loop", "loop/*.json", f"{len(loop)} file(s)" if loop else MISSING, NOT_APPLICABLE])
    return rows


def loop_table(tree):
    """Headers and rows of the closed-loop table, or None if ``results/loop/`` has no result."""
    rows = read_loop(tree)
    if rows is None:
        return None
    headers = ("file", "experiment", "effect", "mechanism", "model switch", "rmse before", "rmse after",
               "R² before", "R² after", "points")
    out = []
    for r in rows:
        unit = f" ({r['y_column']})" if r["y_column"] else ""
        out.append([r["file"], r["experiment"], r["effect"], r["mechanism"], r["switch"],
                    fmt(r["rmse_before"]) + (unit if r["rmse_before"] is not None else ""),
                    fmt(r["rmse_after"]) + (unit if r["rmse_after"] is not None else ""),
                    fmt(r["r2_before"]), fmt(r["r2_after"]),
                    MISSING if r["n_points"] is None else f"{r['n_points']:.0f}"])
    return headers, out


def loop_rate_sentence(tree):
    """If the resistance loop pushed at another rate than the study's resistance run: which, and what its
    before/after are then (str), else None. Reads results/loop/resistance.json's baseline and the two runs'
    summary.json."""
    record = tree.json("loop", "resistance.json")
    baseline = _dig(record, "baseline")
    if not isinstance(baseline, str):
        return None
    loop_speed = finite(_dig(tree.json(*os.path.dirname(baseline).split("/"), layout.SUMMARY_FILE), "push_speed_m_s"))
    study_speed = finite(_dig(tree.json("resistance", STUDY_RESISTANCE_RUN, layout.SUMMARY_FILE), "push_speed_m_s"))
    if loop_speed is None or study_speed is None or loop_speed == study_speed:
        return None
    return (f"The resistance loop's baseline ({os.path.dirname(baseline)}) and candidates push at "
            f"{1000 * loop_speed:g} mm/s, a screening rate; the study's resistance (resistance/seed1) at "
            f"{1000 * study_speed:g} mm/s. Its rmse before and after are at the screening rate: a mechanism it "
            f"finds is a candidate for the study's push, not a measured improvement of it (section 2: push rate).")


# =============================================================================
# Sec. 4 of the report: paper figures that look physically doubtful
# =============================================================================
def _v(m, digits=3, scale=1.0):
    return MISSING if m is None or m.value is None else fmt(m.value * scale, digits)


def speed_ensemble_paragraph(tree):
    """The speed study over several packings, if run (str): per speed the spectrum figures' spread, and
    whether each rises with speed beyond it, beside the paper's claim that peak frequency and amplitude rise."""
    ens = tree.json("speed_seeds", layout.SUMMARY_FILE)
    by = _dig(ens, "by_speed_kmh") or {}
    trend = _dig(ens, "trend_with_speed") or {}
    keys = ("peak_frequency_hz", "peak_acceleration_g", "centroid_frequency_hz")
    try:
        speeds = sorted(by, key=float)
        rows = {k: [(by[v][k]["median"], by[v][k]["mean"], by[v][k]["sd"]) for v in speeds] for k in keys}
        verdict = {k: (trend[k]["slope_per_kmh"], trend[k]["slope_stderr_per_kmh"], trend[k]["p_value"],
                       trend[k]["rises"]) for k in keys}
        n = [by[v]["n"] for v in speeds]
    except (KeyError, TypeError, ValueError):
        return (f"The speed study over several packings: {MISSING} (make speed-seeds: the three speeds on seeds 2 "
                f"and 3 besides make speed's seed 1; not part of make study).")

    def spread(k, digits):
        return " / ".join(f"{mean:.{digits}f} ± {sd:.{digits}f}" if sd is not None else f"{mean:.{digits}f}"
                          for _, mean, sd in rows[k])

    def slope(k, unit):
        b, se, pv, rises = verdict[k]
        return f"{b:+.3g} ± {se:.2g} {unit} per km/h (p = {pv:.2g}; {'rises' if rises else 'no rise'} beyond the scatter)"

    return (f"{'/'.join(str(x) for x in n)} runs at {' / '.join(speeds)} km/h (packings: seeds of the 16 cm bed; "
            f"SYNTHESIZED loads). Median spectrum peak {' / '.join(f'{m:.0f}' for m, _, _ in rows['peak_frequency_hz'])} Hz "
            f"(mean ± SD {spread('peak_frequency_hz', 0)} Hz); peak acceleration {spread('peak_acceleration_g', 2)} g; "
            f"centroid {spread('centroid_frequency_hz', 0)} Hz. Slopes over all runs: peak frequency "
            f"{slope('peak_frequency_hz', 'Hz')}; peak acceleration {slope('peak_acceleration_g', 'g')}; centroid "
            f"{slope('centroid_frequency_hz', 'Hz')}. The paper (§3.4, conclusion 3): peak frequency "
            f"{paper_value('speed.freq_80'):g} / {paper_value('speed.freq_120'):g} / {paper_value('speed.freq_160'):g} Hz "
            f"and amplitude {paper_value('speed.amp_80'):g} / {paper_value('speed.amp_120'):g} / "
            f"{paper_value('speed.amp_160'):g} g, both rising with speed (one figure per speed, no spread given).")


def rate_paragraph(tree):
    """Whether a faster push gives the paper's 1 mm/s curve within 2 % (str): over packings if run (each
    packing's level difference, the mean with its interval, the verdict), else make study's seed-1 pair."""
    study_rate = _study_rate_sentence(tree)
    rate = tree.json("resistance", "rate_seeds.json")
    try:
        diffs = [100 * float(pair["level_difference"]) for pair in rate["pairs"]]
        low, high = (100 * float(v) for v in rate["level_difference_ci"])
        mean, tol = 100 * float(rate["level_difference_mean"]), 100 * float(rate["tolerance"])
        confidence, equivalent = 100 * float(rate["confidence"]), bool(rate["equivalent_within_tolerance"])
        p_value = finite(rate.get("p_no_rate_effect"))
    except (KeyError, TypeError, ValueError):
        return f"{_rate_pair_sentence(tree)} The push-rate test over packings: {MISSING} " \
               f"(make resistance-rate-seeds: seeds 2 and 3 pushed at 0.02 m/s and at 1 mm/s, ~1 h 10 min on " \
               f"2 cores after make study; not part of it). {study_rate}"
    verdict = (f"equivalent within ±{tol:g} %" if equivalent else
               f"not shown equivalent within ±{tol:g} % (the interval must lie inside it)")
    p_text = f", p = {p_value:.2g} for no rate effect" if p_value is not None else ""
    return (f"{len(diffs)} packings, each pushed at both rates. Level of the faster push over 0.5-6 mm against the "
            f"slower: {' / '.join(f'{d:+.1f}' for d in diffs)} %; mean {mean:+.1f} %, {confidence:g} % interval "
            f"{low:+.0f} … {high:+.0f} %{p_text}: {verdict}. {study_rate}")


def _study_rate_sentence(tree):
    """At what rate the study's resistance run pushed, read from its summary.json, against the paper's (str)."""
    speed = finite(_dig(tree.json("resistance", STUDY_RESISTANCE_RUN, layout.SUMMARY_FILE), "push_speed_m_s"))
    if speed is None:
        return f"The study's push rate: {MISSING} (results/resistance/seed1/summary.json: push_speed_m_s)."
    where = "results/resistance/seed1/summary.json: push_speed_m_s"
    paper_mm_s = paper_value("setup.push_speed")
    if math.isclose(1000 * speed, paper_mm_s):
        return (f"make study pushes at the paper's {paper_mm_s:g} mm/s (§2.2; {where}); the closed loop screens its "
                f"candidates faster.")
    return f"make study's resistance pushed at {1000 * speed:g} mm/s, not the paper's {paper_mm_s:g} mm/s (§2.2; {where})."


def _rate_pair_sentence(tree):
    """make study's seed-1 pair (results/resistance/rate_check.json: the loop's 0.02 m/s push against the
    1 mm/s one), or that it is missing (str)."""
    pair = tree.json("resistance", "rate_check.json")
    try:
        level, point = 100 * float(pair["level_difference"]), 100 * float(pair["relative_difference"])
        fast, slow = float(pair["mean_fast_kN"]), float(pair["mean_slow_kN"])
    except (KeyError, TypeError, ValueError):
        return f"Seed 1 at 0.02 m/s against 1 mm/s: {MISSING} (make resistance-rate)."
    return (f"Seed 1, 0.02 m/s against 1 mm/s over 0.5-6 mm (results/resistance/rate_check.json): level "
            f"{fast:.2f} against {slow:.2f} kN ({level:+.1f} %; {point:.0f} % point by point). One packing cannot "
            f"tell a rate effect from another path of the same chaotic push (yade_scripts/resistance.py's "
            f"docstring: same-rate pushes differ up to 6 %).")


def doubtful_paragraphs(tree, ours, extras):
    """Short factual paragraphs on the paper's doubtful numbers, with ours where present (list of str)."""
    out = []
    disp = {cm: [paper_value(f"disp.{cm}.{x}") for x in ("ballast", "asphalt", "subgrade")] for cm in THICKNESSES_CM}
    sigma = paper_value("setup.contact_stress") / 1000.0       # MPa
    h = paper_value("setup.ballast_thickness")                  # m
    lo, hi = (1000.0 * sigma * h / e for e in reversed(BALLAST_LAYER_MODULUS_MPA))  # mm
    text = (f"Displacements of centimetres under a 120 kN sleeper load (§3.2, Fig. 13). The paper gives vertical "
            f"dynamic displacements of {disp['8'][0]:g}/{disp['16'][0]:g}/{disp['24'][0]:g} cm in the ballast, "
            f"{disp['8'][1]:g}/{disp['16'][1]:g}/{disp['24'][1]:g} cm in the asphalt layer and "
            f"{disp['8'][2]:g}/{disp['16'][2]:g}/{disp['24'][2]:g} cm in the subgrade (8/16/24 cm of asphalt) under "
            f"the Eq. 2 load of 2F0 = {paper_value('setup.eq2_peak'):g} kN, i.e. {paper_value('setup.contact_stress'):g} kPa "
            f"under a {paper_value('setup.contact_width'):g} m wide sleeper. A {h:g} m ballast layer with a resilient "
            f"modulus of {BALLAST_LAYER_MODULUS_MPA[0]:g}-{BALLAST_LAYER_MODULUS_MPA[1]:g} MPa shortens by σh/E = "
            f"{lo:.1f}-{hi:.1f} mm under that stress; centimetres per load cycle mean a bearing failure or a ratcheting "
            f"settlement, not a dynamic (recoverable) deflection. The asphalt-layer numbers also rise from 16 to 24 cm "
            f"({disp['16'][1]:g} → {disp['24'][1]:g} cm) although the text says they fall.")
    sl = extras.get("thickness_sleeper_disp_cm", {})
    if ours["disp.16.ballast"].value is not None:
        text += (f" Ours ({format_provenance(tree, 'thickness', ours['disp.16.ballast'].runs)}): at 16 cm the sleeper "
                 f"moves down by up to {_v(sl.get('16'))} cm, the ballast {_v(ours['disp.16.ballast'])} cm, the asphalt "
                 f"layer {_v(ours['disp.16.asphalt'])} cm and the subgrade {_v(ours['disp.16.subgrade'])} cm "
                 f"(8 cm: ballast {_v(ours['disp.8.ballast'])} cm; 24 cm: {_v(ours['disp.24.ballast'])} cm). Our plane "
                 f"bed ratchets too (README, known shortfalls), so agreement in size is not evidence of a right answer.")
    else:
        text += " Ours: the thickness results are missing."
    out.append(text)

    st = {cm: [paper_value(f"stress.{cm}.{x}") for x in ("ballast", "asphalt", "subgrade")] for cm in THICKNESSES_CM}
    width_cm = 100.0 * paper_value("setup.contact_force") / (1000.0 * max(st[cm][2] for cm in THICKNESSES_CM))
    ratios = [st[cm][2] / st[cm][0] for cm in THICKNESSES_CM]
    text = (f"Subgrade stress above the ballast stress (§3.3, Fig. 14). The subgrade peaks are "
            f"{st['8'][2]:g}/{st['16'][2]:g}/{st['24'][2]:g} MPa against {st['8'][0]:g}/{st['16'][0]:g}/{st['24'][0]:g} "
            f"MPa in the ballast ({min(ratios):.1f}-{max(ratios):.1f} times) and {sigma:.2f} MPa under the sleeper, "
            f"the contact stress the paper uses to size its load. In a plane model the vertical force through any "
            f"horizontal section is the applied load plus the weight above (about 0.01 MPa per half metre of soil), so "
            f"spreading with depth can only lower the mean stress; a local {max(st[cm][2] for cm in THICKNESSES_CM):g} MPa "
            f"in the subgrade would need the whole {paper_value('setup.contact_force'):g} kN to pass through about "
            f"{width_cm:.0f} cm of width (per metre of track) after crossing the ballast and asphalt layers.")
    if all(ours[f"stress.{cm}.{x}"].value is not None for cm in THICKNESSES_CM for x in ("ballast", "subgrade")):
        text += (f" Ours ({format_provenance(tree, 'thickness', ours['stress.16.ballast'].runs)} and the 8/24 cm runs): "
                 f"ballast {'/'.join(_v(ours[f'stress.{cm}.ballast']) for cm in THICKNESSES_CM)} MPa, asphalt "
                 f"{'/'.join(_v(ours[f'stress.{cm}.asphalt']) for cm in THICKNESSES_CM)} MPa, subgrade "
                 f"{'/'.join(_v(ours[f'stress.{cm}.subgrade']) for cm in THICKNESSES_CM)} MPa (peak compressive "
                 f"stress of the measurement circles, static part included).")
    else:
        text += " Ours: the thickness results are missing."
    out.append(text)

    two_a = {x: 2 * paper_value(f"table4.A_{x}") for x in LAYERS}
    peaks = {x: paper_value(f"velocity.peak_{x}") for x in ("ballast", "asphalt", "subgrade")}
    att_fit = (attenuation_percent(two_a["ballast"], two_a["asphalt"]),
               attenuation_percent(two_a["asphalt"], two_a["subgrade"]))
    drift = table4_drift_per_cycle_cm(paper_value("table4.A_sleeper"), paper_value("table4.f_sleeper"))
    text = (f"Table 4 against the quoted velocity peaks, and a velocity that never changes sign (§3.1). The fits "
            f"v = A(-1 - sin(2πft - π/2)) = -A(1 - cos 2πft) run from 0 to -2A: 2A = {two_a['ballast']:.2f}/"
            f"{two_a['asphalt']:.2f}/{two_a['subgrade']:.2f} m/s for ballast/asphalt/subgrade, while the text quotes "
            f"peaks of {peaks['ballast']:g}/{peaks['asphalt']:g}/{peaks['subgrade']:g} m/s "
            f"({peaks['ballast'] / two_a['ballast']:.2f}/{peaks['asphalt'] / two_a['asphalt']:.2f}/"
            f"{peaks['subgrade'] / two_a['subgrade']:.2f} times). The fitted amplitudes attenuate by {att_fit[0]:.1f} % "
            f"and {att_fit[1]:.1f} %, not {paper_value('velocity.atten_ballast_asphalt'):g} % and "
            f"{paper_value('velocity.atten_asphalt_subgrade'):g} % (the printed peaks give "
            f"{attenuation_percent(peaks['ballast'], peaks['asphalt']):.1f} % and "
            f"{attenuation_percent(peaks['asphalt'], peaks['subgrade']):.1f} %). The fitted velocity is never positive "
            f"and its mean is -A: integrated, the sleeper moves down A/f = {paper_value('table4.A_sleeper'):g}/"
            f"{paper_value('table4.f_sleeper'):g} = {drift:.2f} cm per cycle "
            f"({3 * drift:.1f} cm over the three cycles) and never comes back. The fitted f "
            f"({paper_value('table4.f_sleeper'):g} → {paper_value('table4.f_subgrade'):g} Hz) are below the load's "
            f"{paper_value('setup.eq2_f'):g} Hz; a form without a phase can absorb a lag only by a lower f.")
    vr = extras.get("sleeper_velocity_range")
    if ours["table4.A_sleeper"].value is not None or vr:
        runs = ours["table4.A_sleeper"].runs or ours["derived.sleeper_drift_per_cycle"].runs
        text += f" Ours ({format_provenance(tree, 'thickness', runs)}):"
        if vr:
            text += (f" the 16 cm sleeper velocity ranges from {fmt(vr[0], 3)} to {fmt(vr[1], 3)} m/s "
                     f"({'it changes sign' if vr[0] < 0 < vr[1] else 'it does not change sign'});")
        text += (f" our Table 4 fit gives A = {_v(ours['table4.A_sleeper'])} m/s, f = {_v(ours['table4.f_sleeper'])} Hz, "
                 f"R² = {_v(ours['table4.r2_sleeper'])}; the sleeper's net settlement is "
                 f"{_v(ours['derived.sleeper_drift_per_cycle'])} cm per cycle.")
    else:
        text += " Ours: the thickness results are missing."
    out.append(text)

    r4, r6 = fits_agreement(4.0), fits_agreement(6.0)
    y_r = y_max_for_correlation(paper_value("resistance.correlation"))
    y_r2 = y_max_for_correlation(paper_value("resistance.correlation"), squared=True)
    at = fits_agreement(math.floor(y_r * 10 + 1e-9) / 10) if y_r else None  # last 0.1 mm end with r >= target
    text = (f"The resistance correlation of {paper_value('resistance.correlation'):g} (§2.2). Computed from the two "
            f"published Eq. 1 fits sampled every 0.1 mm, Pearson r is {r4['pearson_r']:.3f} over 0-4 mm and "
            f"{r6['pearson_r']:.3f} over 0-6 mm; it equals {paper_value('resistance.correlation'):g} only if the comparison "
            f"stops near y = {fmt(y_r, 2)} mm (r² = {paper_value('resistance.correlation'):g} near y = {fmt(y_r2, 2)} mm). "
            + (f"Even there the simulated fit predicts the measured one poorly (R² = {fmt(at['r2'], 2)}, rmse "
               f"{at['rmse_kN']:.2f} kN; the two differ by {at['max_abs_difference_kN']:.2f} kN at most, "
               f"{abs(paper_value('resistance.Q0_meas') - paper_value('resistance.Q0_sim')):.2f} kN at y = 0 from Q0 alone). "
               if at else "")
            + "The 0.925 is a shape correlation over a range shorter than the 0-6 mm of our reference, not an agreement "
              "of values.")
    m = ours["resistance.correlation"]
    if m.value is not None:
        ov = extras.get("resistance_overlap")
        text += (f" Ours ({format_provenance(tree, 'resistance', m.runs)}): Pearson r = {fmt(m.value, 3)} against the "
                 f"in-situ curve over {fmt(ov[0], 2)}-{fmt(ov[1], 2)} mm, R² = {_v(extras.get('resistance_r2_vs_measured'))}, "
                 f"rmse {_v(extras.get('resistance_rmse_vs_measured'))} kN.")
    else:
        text += " Ours: the resistance results are missing."
    out.append(text)
    return out


READINGS = (
    "Table 1 gives no units: σ is read in kPa with ε a ratio (the only reading that reaches 5.37 MPa at a measurable "
    "strain, εp = 0.061), and the reduce segment y = 1/x^m as σ/σp = (ε/εp)^-m (calibration/specimen/README.md).",
    "The R² 0.994/0.957 of §2.1 are read as the agreement of the simulated with the laboratory curve before/after the "
    "peak; ours are R² of our curve against the rebuilt laboratory curve.",
    "The 0.925 of §2.2 is not said to be Pearson r or R², nor over which displacements; ours is Pearson r over the "
    "overlap of our run with the 0-6 mm in-situ curve.",
    "Table 4 and the velocity peaks of §3.1 do not name the asphalt thickness; they are compared with our 16 cm run. "
    "Table 4 writes the fits as F(t) and gives no unit; A is read in m/s.",
    "§3.2 writes \"to the thickness of 8 cm is 4.23 cm, 2.48 cm, and 0.71 cm\" for the second set: read as 16 cm.",
    "The reduction ratios (6.6 %/4.9 %, 25 %/50 %) are successive (8 → 16, 16 → 24 cm); the stress ratios name no "
    "layer, the ballast stresses reproduce them (analysis/track.py reduction_ratio).",
    "\"Vertical dynamic displacement\" is read as the largest downward displacement from the start of the run, "
    "\"vertical dynamic stress peak\" as the largest compressive stress (our dynamic_stress_MPa, peak minus start, is "
    "in the summary files).",
    "Fig. 16's amplitude normalisation is not stated; ours is the single-sided, window-corrected amplitude in g.",
    "The specimen's \"912 clump elements\" cannot be 5-20 mm stones in a 50 × 100 mm section; read as the disks making "
    "up about 30 stones. Table 3's ballast values are blank in our copy of the paper; only the printed values are listed.",
)
