"""The status table that opens the report: per experiment of the paper, whether our runs reproduce it
(reproduced / partly / not / missing), computed from our measures and the paper's numbers by one rule
(:data:`STATUS_RULE`, :func:`check_met`, :func:`experiment_status`), with its headline figure."""
from analysis.paper import PAPER, TRENDS
from analysis.paper import value as paper_value
from analysis.report.derived import MISSING, difference, fmt, trend_holds
from analysis.report.tree import format_provenance

# The rule, in one place: a number row is met within this tolerance of the paper's value.
TOLERANCE_PERCENT = 10.0
REPRODUCED, PARTLY, NOT, STATUS_MISSING = "reproduced", "partly", "not", MISSING
STATUS_RULE = (f"Status rule (analysis/report/status.py): a number check is met when ours is within ±"
               f"{TOLERANCE_PERCENT:g} % of the paper's value (|Δ %| ≤ {TOLERANCE_PERCENT:g}); a trend check is met "
               f"when our runs show the trend the paper states. An experiment is \"{REPRODUCED}\" when all its checks "
               f"are met, \"{PARTLY}\" when at least one of its number checks is met (a trend alone, with numbers "
               f"far from the paper's, does not count), \"{NOT}\" otherwise, and \"{STATUS_MISSING}\" when any check "
               f"has no value of ours. The first check is the headline figure.")

# Experiment, its title, the details page, and its checks (row ids of PAPER or TRENDS; the first is the headline).
EXPERIMENTS = (
    ("specimen", "Specimen: uniaxial compression (§2.1, Fig. 4, Table 1)", "docs/specimen.md",
     ("specimen.peak_sim", "specimen.r2_pre", "specimen.r2_post")),
    ("resistance", "In-situ longitudinal resistance (§2.2, Fig. 9, Eq. 1)", "docs/resistance.md",
     ("resistance.Q0_sim", "resistance.B_sim", "resistance.C_sim", "resistance.correlation")),
    ("velocity", "Thickness: velocities, 16 cm (§3.1, Table 4, Fig. 12)", "docs/track.md",
     ("table4.A_ballast", "table4.f_ballast", "table4.A_asphalt", "table4.f_asphalt", "table4.A_subgrade",
      "table4.f_subgrade", "trend.table4_A_depth", "trend.table4_f_depth")),
    ("displacement", "Thickness: deformation (§3.2, Fig. 13)", "docs/track.md",
     ("disp.16.ballast", "disp.8.ballast", "disp.24.ballast", "trend.disp_ballast_thickness", "trend.disp_depth")),
    ("stress", "Thickness: dynamic stress (§3.3, Fig. 14)", "docs/track.md",
     ("stress.reduction_8_16", "stress.reduction_16_24", "trend.stress_ballast_thickness")),
    ("speed", "Speed 80/120/160 km/h: ballast spectra (§3.4, Fig. 16; SYNTHESIZED loads)", "docs/speed.md",
     ("speed.freq_80", "speed.freq_120", "speed.freq_160", "speed.amp_80", "speed.amp_120", "speed.amp_160",
      "trend.speed_frequency", "trend.speed_amplitude")),
)
STATUS_HEADERS = ("experiment", "status", "headline: paper", "headline: ours", "checks met",
                  "our runs (folders in the results folder)", "details")


def check_met(key, ours, tolerance_percent=TOLERANCE_PERCENT):
    """Whether one check (a ``PAPER`` or ``TRENDS`` row id) is met by ``ours`` (row id -> Measure).

    Returns
    -------
    (bool or None, str)
        True / False, or None where ours is missing; and a short text (Δ % or the trend's verdict).
    """
    if key in TRENDS:
        trend = TRENDS[key]
        holds = trend_holds([[ours[k].value for k in seq] for seq in trend["sequences"]], trend["direction"])
        return holds, {None: MISSING, True: "trend shown", False: "trend not shown"}[holds]
    _, pct = difference(ours[key].value, paper_value(key))
    if pct is None:
        return None, MISSING
    return abs(pct) <= tolerance_percent, f"{pct:+.1f} %"


def experiment_status(numbers, trends=()):
    """The status of an experiment from its number checks' and trend checks' results (lists of True / False /
    None, from :func:`check_met`): see STATUS_RULE."""
    results = list(numbers) + list(trends)
    if not results or any(r is None for r in results):
        return STATUS_MISSING
    if all(results):
        return REPRODUCED
    return PARTLY if any(numbers) else NOT


def _headline(key, ours):
    """(paper, ours) cells of a headline check."""
    if key in TRENDS:
        trend = TRENDS[key]
        return trend["claim"], MISSING
    entry, m = PAPER[key], ours[key]
    paper = f"{entry['quantity']}: {entry['printed']} {entry['unit']}"
    if m.value is None:
        return paper, MISSING
    text = f"{fmt(m.value, 3)} {entry['unit']}"
    if m.n and m.n > 1 and m.sd is not None:
        text = f"{fmt(m.value, 3)} ± {fmt(m.sd, 2)} {entry['unit']} (n={m.n})"
    return paper, text


def status_rows(tree, ours):
    """Rows of the status table (see ``STATUS_HEADERS``) and the statuses by experiment (dict)."""
    rows, statuses = [], {}
    for name, title, details, checks in EXPERIMENTS:
        results = [check_met(k, ours) for k in checks]
        status = experiment_status([met for k, (met, _) in zip(checks, results) if k not in TRENDS],
                                   [met for k, (met, _) in zip(checks, results) if k in TRENDS])
        statuses[name] = status
        n_met = sum(1 for met, _ in results if met)
        listed = "; ".join(f"{k} {text} ({'met' if met else MISSING if met is None else 'not met'})"
                           if text != MISSING else f"{k} {MISSING}" for k, (met, text) in zip(checks, results))
        paper, our = _headline(checks[0], ours)
        runs, experiment = [], ""
        for k in checks:
            for seq in TRENDS[k]["sequences"] if k in TRENDS else [[k]]:
                for row in seq:
                    experiment = experiment or ours[row].experiment
                    runs += [r for r in ours[row].runs if r not in runs]
        rows.append([title, status, paper, our, f"{n_met} of {len(checks)}: {listed}",
                     format_provenance(tree, experiment, runs) if runs else MISSING, details])
    return rows, statuses
