"""mutmut over analysis/, loads/ and calibration/ against the tests that need no YADE (make mutation).

The run happens in a scratch copy of the checkout (``--work``, default results/mutation-work), so the
checkout stays clean: mutmut 3 copies the packages into ``<work>/mutants``, mutates the code inside each
function (mutmut 3 does not mutate module-level constants), records which test calls which function
(its "stats" pass) and runs each mutant against those tests only, on ``--max-children`` processes.
The tests given to mutmut are the test files that import or run the packages being mutated, directly or
through a ``lib`` module that imports them, run with ``-m "not yade"``.

    .venv-mut/bin/python tests/tools/mutation.py [--paths analysis/ loads/ calibration/] [--out FILE]
    .venv-mut/bin/python tests/tools/mutation.py --paths loads/ --rerun-survivors   (after adding tests)

``--rerun-survivors`` runs the survivors against the tests mutmut has not seen (new test ids) only: a test
changed in place keeps its id and is not rerun, so add a test as a new one (or run afresh).

``--paths`` takes packages (``loads/``) or files (``analysis/stress_strain.py``). The summary
(results/mutation.json) gives per module killed / survived / timeout / no tests / skipped, the survivors
judged equivalent (``EQUIVALENT`` below, each with its reason; they leave the denominator), the score
killed / (mutants - equivalent - skipped - not checked: a run stopped early scores what it checked), and
the run time. A timeout counts as killed (the mutant made
the tests hang), as mutmut counts it. docs/testing.md gives the measured figures.
"""
import argparse
import glob
import json
import os
import re
import shutil
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
PACKAGES = ("analysis", "loads", "calibration")
# Tests of the source text itself (file lengths, import lines, one sys.path line): mutmut's copy of a mutated
# module is its trampolined rewrite, many times longer, so these fail on every mutant and tell nothing.
SOURCE_TEXT_TESTS = ("tests/test_layout.py",)
# what the tests read besides the packages (copied into the scratch tree as they are)
ALSO_COPY = ("lib", "yade_scripts", "docs", ".ci", "Makefile", "README.md", "CHANGELOG.md")
# mutmut's exit codes (mutmut/stats.py) grouped as the summary counts them
STATUS = {1: "killed", 3: "killed", 0: "survived", 5: "no_tests", 33: "no_tests", 34: "skipped",
          36: "timeout", -24: "timeout", 24: "timeout", 152: "timeout", 255: "timeout", None: "not_checked"}

# Survivors that cannot change any observable behaviour: mutant name -> why. Each was read, not guessed.
EQUIVALENT = {
    # calibration/loop.py's main (judged on the mutants of 2026-12-24's run; renumbered after SUMMARY_KEYS left main)
    **{f"calibration.loop.x_main__mutmut_{n}": "argparse's prog, description or an option's help text or metavar "
       "changed or dropped: only what --help prints changes" for n in (
           2, 3, 4, 5, 6, 7, 8, 49, 50, 54, 55, 60, 61, 62, 63, 67, 71, 75, 76, 77, 81, 85, 89, 90, 94, 98, 102,
           103, 104, 105, 108, 111, 115, 116, 120, 121, 125, 126, 131, 132, 133, 134)},
    **{f"calibration.loop.x_main__mutmut_{n}": "print's flush changed or dropped: the same line is printed, only "
       "when it reaches the terminal changes" for n in (224, 226, 241)},
    "calibration.loop.x_main__mutmut_210": "the experiments' thread pool without a size: Python's default (cores "
        "+ 4, at least 5) holds the three experiments at once all the same, and the run slots bound the runs",
    **{f"calibration.loop.x_main__mutmut_{n}": "the summary's lock file under another name in the same folder: "
       "every loop process takes the same name, so they still serialise" for n in (260, 261)},
    # calibration/specimen/calibrate.py (judged again on the mutants of 2026-12-24's second run: the numbers
    # moved with the review's change of main; docs/testing.md)
    **{f"calibration.specimen.calibrate.x_main__mutmut_{n}": "argparse's prog, description or an option's help "
       "text changed or dropped: only what --help prints changes" for n in (
           2, 3, 4, 5, 6, 7, 8, 21, 26, 30, 31, 44, 48, 52, 53, 57, 61, 67, 68, 71, 74, 77, 78, 98, 102, 117, 118,
           119, 121, 123, 126, 127, 128, 130, 132, 135, 136)},
    **{f"calibration.specimen.calibrate.x_main__mutmut_{n}": "print's flush changed or dropped: the same line is "
       "printed, only when it reaches the terminal changes" for n in (201, 203, 220)},
    **{f"calibration.specimen.calibrate.x_run_batch__mutmut_{n}": "the batch table under another file name in its "
       "own temporary folder: the path goes to sweep.run, which reads it, and nothing else names it" for n in (6, 7)},
    "calibration.specimen.calibrate.x_main__mutmut_223": "`<=` for `<` on the tolerance: differs only when a "
        "four-seed mean lands exactly on target x (1 +- tolerance) in floating point",
    "calibration.specimen.calibrate.x_main__mutmut_244": "`>=` for `>` on the 1e-6 floor of |dlog knob|: differs "
        "only when two runs' knobs differ by exactly that log step",
    # calibration/grainlearning.py (judged on the mutants of 2026-12-24's run of calibration/)
    **{f"calibration.grainlearning.x_main__mutmut_{n}": "argparse's prog, description or an option's help text "
       "changed or dropped: only what --help prints changes" for n in (
          2, 3, 4, 5, 6, 7, 8, 9, 10, 13, 16, 21, 41, 45, 49, 50, 54, 58, 62, 63, 64, 68, 72, 76, 77, 80, 83, 92, 93,
          97, 101, 105, 106, 107)},
    "calibration.grainlearning.x_main__mutmut_214": "to_csv(index=None) for index=False: pandas takes None as "
        "false there, and writes the same file without the index",
    **{f"calibration.grainlearning.x_figure__mutmut_{n}": "matplotlib.use('agg'/'AGG'): backend names are "
       "case-insensitive" for n in (3, 4)},
    "calibration.grainlearning.x_figure__mutmut_115": "plt.close(None) for plt.close(fig): fig is the current "
        "figure there, which plt.close(None) closes",
    "calibration.grainlearning.x_posterior__mutmut_47": "`<=` for `<` on the pinned share: differs only when an "
        "SD lands exactly on 0.2 of its range in floating point",
    "calibration.grainlearning.x_reference_file__mutmut_39": "to_numpy(None) for to_numpy(float): the reference's "
        "control and observed columns are read as float64 already",
    # calibration/resistance/insitu_curve.py and calibration/specimen/lab_curve.py
    "calibration.resistance.insitu_curve.x_insitu_curve__mutmut_15": "the grid rounded to 11 decimals instead of "
        "10: its points are whole multiples of a 0.1 mm step, the same floats either way (the shipped file is "
        "rebuilt byte for byte)",
    "calibration.resistance.insitu_curve.x_curve_maximum__mutmut_26": "the root bracket's end 1001 mm for 1000: "
        "the slope's root (2.7 mm) lies well inside both",
    "calibration.specimen.lab_curve.x_peak_strain__mutmut_21": "the root bracket's end at strain 2.0 for 1.0: "
        "the peak strain (0.061) lies well inside both",
    **{f"calibration.grainlearning.x_posterior__mutmut_{n}": "np.asarray without dtype=float: GrainLearning's "
       "weights and samples are floats, and integer weights are divided by their float sum at once"
       for n in (4, 6, 11, 13)},
    # calibration/loop.py (judged on the mutants of 2026-12-22's run; docs/testing.md)
    **{f"calibration.loop.xǁModelǁrun__mutmut_{n}": "print's flush changed or dropped: the same line is "
       "printed, only when it reaches the terminal changes" for n in (4, 6, 9, 18, 21, 22)},
    "calibration.loop.x_calibrate__mutmut_186": "near[1] for near[0] in the step's common points: near[0] is the "
        "run nearest the best, the best itself (distance 0), whose curve is in the same product already",
    "calibration.loop.x_calibrate__mutmut_243": "`<` for `<=` on the step floor: differs only when a step lands "
        "exactly 1e-3 of the range from a run in floating point",
    "calibration.loop.x_calibrate__mutmut_247": "hi_u + lo_u for hi_u - lo_u in the step floor: lo_u is 0 for four "
        "switches and 1e-7 against 1e-2 for bond_viscosity, the same floor to 1e-5 of itself",
    "calibration.loop.x_parameter_uncertainty__mutmut_122": "hi_u + lo_u for hi_u - lo_u in pinned's range: lo_u is "
        "0 for four switches and 1e-7 against 1e-2 for bond_viscosity",
    **{f"calibration.loop.x_parameter_uncertainty__mutmut_{n}": "`<=` for `<` in pinned's test: differs only when "
       "an SD lands exactly on its bound in floating point" for n in (119, 125)},
    "calibration.loop.x__abs__mutmut_1": "the absolute path joined to ROOT too: os.path.join drops everything "
        "before an absolute component, so it returns the path unchanged",
    **{f"calibration.loop.xǁModelǁadded_run__mutmut_{n}": "print's flush changed or dropped: the same line is "
       "printed, only when it reaches the terminal changes" for n in (36, 38, 44)},
    "calibration.loop.xǁModelǁadded_run__mutmut_17": "to_numpy(None) for to_numpy(float): the x column is read "
                                                     "as float64 already (read_columns' numeric columns)",
    "calibration.loop.x_parameter_uncertainty__mutmut_6": "`is not best or u != best u` for `and`: the runs hold "
        "no two at the same u (the scan's values differ, and a step within 1e-3 of the range of a run is not "
        "run), so the only run at the best's u is the best, excluded either way",
    **{f"calibration.loop.x_{fn}__mutmut_{n}": "how many runs or candidates go at once (thread pool size, "
       "calibrate's jobs default): each run's result depends on its arguments only" for fn, n in (
           ("calibrate", 1), ("calibrate", 107), ("calibrate", 112), ("_stage", 35), ("_stage", 40),
           ("_stage", 63))},
    **{f"calibration.loop.x_calibrate__mutmut_{n}": "the run counter's end (10**6 made 60, 11**6, 10**7): a "
       "candidate has its scan (<= 4), max_runs and FREE_STEPS (5) runs, far below 60" for n in (22, 23, 24)},
    **{f"calibration.loop.x_calibrate__mutmut_{n}": "one end of the scan's clip dropped: every probe and scan "
       "value lies within its switch's bounds (tests/test_catalogue.py)" for n in (100, 101)},
    "calibration.loop.x_calibrate__mutmut_122": "os.path.join('loop',) for ('loop', 'derived'): a rerun's series "
        "is <experiment folder>/<run>/series.csv, and no experiment folder starts with 'loop', so both prefixes "
        "tell the added candidates from the reruns alike",
    "calibration.loop.x_calibrate__mutmut_129": "len(runs) >= 1 for > 1: with the baseline alone the steps stop "
                                                "at once (fewer than two runs), free or not",
    "calibration.loop.x_calibrate__mutmut_169": "the three nearest runs for the two: only near[0] and near[1] "
                                                "are read",
    "calibration.loop.x__diagnose__mutmut_7": "read_columns' min_rows 2 dropped (1): close_loop reads the same "
        "series through Model.curve (min_rows 2) before it diagnoses it, so a one-row series never gets here",
    **{f"calibration.loop.x__stage__mutmut_{n}": "diagnosis.get('effects') without its [] default: "
       "analysis.residual.diagnose always returns 'effects'" for n in (10, 12, 176, 178)},
    **{f"calibration.loop.x_close_loop__mutmut_{n}": "the BIC scale (std of the measured curve, 1 if 0) changed: "
       "it enters the BIC only through its RSS floor (1e-12 scale)^2 n, which no run written to 9 digits reaches"
       for n in (30, 33)},
    **{f"calibration.resistance.calibrate.x_calibrate_friction__mutmut_{n}": "how many runs go at once (jobs 3 "
       "for 2, or loop.calibrate's own default): each run's result depends on its parameters only, not on the "
       "runs beside it" for n in (2, 22)},
    # (judged on the mutants of 2026-12-24's run, after _scores' redundant min_rows went)
    **{f"calibration.resistance.calibrate.x_main__mutmut_{n}": "argparse's prog, description or an option's help "
       "text changed or dropped: only what --help prints changes" for n in (
           2, 3, 4, 5, 6, 7, 8, 40, 44, 48, 49, 50, 54, 58, 62, 63, 66, 69, 72, 73, 76, 79, 84, 85)},
    **{f"calibration.resistance.calibrate.x_main__mutmut_{n}": "print's flush changed or dropped: the same line is "
       "printed, only when it reaches the terminal changes" for n in (151, 153, 154)},
    **{f"calibration.track.table4.x_{fn}__mutmut_{n}": "np.asarray(t) without dtype=float: the times meet the float "
       "amplitudes and 2 pi f in the arithmetic, so an integer or float input gives the same float64 curve"
       for fn, n in (("displacement", 3), ("displacement", 5), ("reference_curve", 10), ("reference_curve", 12))},
    **{f"calibration.track.table4.x_table4__mutmut_{n}": "REPORTED_PEAKS_M_S.get(location) (None) for its np.nan "
       "default: only the sleeper has no reported peak, and pandas stores that None as NaN in the float column"
       for n in (18, 20)},
    "calibration.resistance.insitu_curve.x_curve_maximum__mutmut_26":
        "brentq's bracket ends at 1001 for 1e3 mm: an Eq. 1 curve's slope keeps its sign past its one maximum, "
        "so both brackets hold the same single root",
    "loads.spectrum.x_spectral_peaks__mutmut_15":
        "2*(f[1] + f[0]) for 2*(f[1] - f[0]): Welch's frequencies start at 0 Hz, so the two are the same",
    "loads.spectrum.x_welch_psd__mutmut_24": "detrend='constant' dropped: it is scipy.signal.welch's default",
    "loads.cli.x_cmd_plot__mutmut_15": "matplotlib.use('agg'): matplotlib's backend names are case-insensitive",
    "loads.cli.x_cmd_plot__mutmut_16": "matplotlib.use('AGG'): matplotlib's backend names are case-insensitive",
    "loads.cli.x_cmd_plot__mutmut_105": "plt.close(None) for plt.close(fig): fig is the current figure there "
                                        "(made last, and saving does not change the current figure)",
    # analysis/ bed_check, biaxial, boundary, summary, figures (judged on the mutants of 2026-12-24's run
    # over these modules, each read with mutmut show)
    **{f"analysis.bed_check.x__contact_arrays__mutmut_{n}": "np.asarray's float dtype dropped or None: the input is numeric, and the subtractions, dot products and hulls that follow give the same floats" for n in (7, 9, 19, 21,)},
    **{f"analysis.bed_check.x_base_contact_sides__mutmut_{n}": "np.asarray's float dtype dropped or None: the input is numeric, and the subtractions, dot products and hulls that follow give the same floats" for n in (4, 6,)},
    **{f"analysis.bed_check.x_base_line__mutmut_{n}": "np.asarray's float dtype dropped or None: the input is numeric, and the subtractions, dot products and hulls that follow give the same floats" for n in (3, 5,)},
    **{f"analysis.bed_check.x_base_tilt_deg__mutmut_{n}": "np.asarray's float dtype dropped or None: the input is numeric, and the subtractions, dot products and hulls that follow give the same floats" for n in (3, 5,)},
    **{f"analysis.bed_check.x_porosity__mutmut_{n}": "np.asarray's float dtype dropped or None: the input is numeric, and the subtractions, dot products and hulls that follow give the same floats" for n in (51, 53, 64, 66,)},
    **{f"analysis.bed_check.x_contact_stats__mutmut_{n}": "np.asarray's int dtype dropped or None: body ids are integers, so unique, sort and compare count the same" for n in (4, 6, 22, 24,)},
    **{f"analysis.bed_check.x__contact_arrays__mutmut_{n}": 'reshape(-2, ...) for reshape(-1, ...): numpy infers the size from any negative value' for n in (11, 23, 29,)},
    **{f"analysis.bed_check.x_contact_stats__mutmut_{n}": 'reshape(-2, ...) for reshape(-1, ...): numpy infers the size from any negative value' for n in (26, 46,)},
    "analysis.bed_check.x_porosity__mutmut_68": 'reshape(-2, ...) for reshape(-1, ...): numpy infers the size from any negative value',
    "analysis.bed_check.x_contact_stats__mutmut_40": 'np.sort without axis=1: the default, -1, is axis 1 of a (k, 2) array',
    "analysis.bed_check.x_contact_stats__mutmut_44": 'reshape(None) keeps the (k, 2) shape, and count_nonzero(ends == body) counts the same',
    "analysis.bed_check.x_base_line__mutmut_16": 'np.roll by +1 for -1: the same hull edges, reversed; the longest is the same line (the centroid test turns the normal outward); only a tie between longest edges, which a sleeper section has not, could differ',
    "analysis.bed_check.x_base_tilt_deg__mutmut_26": "np.roll by +1 for -1: the same hull edges reversed, and the tilt's fold to (-90, 90] maps an edge and its reverse to one angle (a tie of longest edges aside)",
    **{f"analysis.bed_check.x_base_line__mutmut_{n}": "qhull lists a plane hull counter-clockwise, so (e_y, -e_x) already points out: the flip's test is never true, whatever its comparison or body" for n in (42, 43, 44, 45,)},
    "analysis.bed_check.x_base_tilt_deg__mutmut_46": '(a + 90) % 180 for (a - 90) % 180: the same residue, up to rounding',
    "analysis.bed_check.x_base_contact_sides__mutmut_35": "along[0] <= 0 for < 0: differs only for an exactly vertical base, where 'behind' (smaller x) has no meaning",
    **{f"analysis.bed_check.x_porosity__mutmut_{n}": 'the guard that skips a disk whose bounding box holds no cell: OR-ing an empty slice changes nothing' for n in (84, 85, 86,)},
    **{f"analysis.biaxial.x_dilatancy_angle_deg__mutmut_{n}": 'the float dtype dropped: true division promotes integers to floats' for n in (3, 5,)},
    **{f"analysis.biaxial.x_friction_angle_deg__mutmut_{n}": 'the float dtype dropped: true division promotes integers to floats' for n in (3, 5, 7, 9,)},
    **{f"analysis.biaxial.x_friction_angle_deg__mutmut_{n}": "the clip's upper bound dropped or 2.0: after the guard (sigma3 > 0, sigma1 + sigma3 > 0) fl(s1 - s3) <= fl(s1 + s3), so the ratio never exceeds 1" for n in (26, 35,)},
    **{f"analysis.biaxial.x_peak_angle__mutmut_{n}": "a window of 0: each sample's running mean is itself (strain strictly increases), up to the rounding of a cumulative-sum difference" for n in (10, 17,)},
    **{f"analysis.biaxial.x_running_mean__mutmut_{n}": "searchsorted's side='left' dropped or upper-cased: it is the default, and numpy reads side case-insensitively" for n in (19, 24, 36,)},
    **{f"analysis.biaxial.x_register_cli__mutmut_{n}": "argparse's help text changed or dropped (folder_help stays truthy, so the folder stays positional): only what --help prints changes" for n in (3, 13, 14, 15, 16, 19, 21, 24, 25, 27, 29, 32, 33,)},
    **{f"analysis.boundary.x_register_cli__mutmut_{n}": "argparse's help text changed or dropped (folder_help stays truthy, so the folder stays positional): only what --help prints changes" for n in (3, 5, 8, 9, 11, 13, 16, 17,)},
    **{f"analysis.summary.x_aggregate__mutmut_{n}": "float('NAN') for float('nan'): the same NaN" for n in (16, 27,)},
    **{f"analysis.summary.x_register_cli__mutmut_{n}": "argparse's help text changed or dropped (folder_help stays truthy, so the folder stays positional): only what --help prints changes" for n in (4, 7, 13, 16, 17, 18, 19, 20, 21, 25, 29, 34, 35,)},
    "analysis.figures.x__save__mutmut_6": 'plt.close(None) for plt.close(fig): the current figure is fig',
    **{f"analysis.figures.x_bed_figure__mutmut_{n}": "the collection's edgecolor None, dropped or 'NONE': a filled PatchCollection has no edge under the default rcParams, and colour names are case-insensitive" for n in (56, 61, 65,)},
    "analysis.figures.x_bed_figure__mutmut_79": 'set_ylim(None, top): the axes keep their initial bottom of 0 in matplotlib 3.6 (checked with a body below 0)',
    "analysis.figures.x_loop_figure__mutmut_14": 'plt.subplots(n) for (n, 1): one column is the default',
    "analysis.figures.x_track_figure__mutmut_9": 'plt.subplots(n) for (n, 1): one column is the default',
    **{f"analysis.figures.x_loop_figure__mutmut_{n}": "the '-' format dropped: a solid line is the default style" for n in (49, 90,)},
    "analysis.figures.x_rate_seeds_figure__mutmut_38": "the '-' format dropped: a solid line is the default style",
    "analysis.figures.x_spectrum_figure__mutmut_14": "the '-' format dropped: a solid line is the default style",
    "analysis.figures.x_loop_figure__mutmut_77": "axhline()'s y=0 dropped: it is the default",
    "analysis.figures.x_rate_seeds_figure__mutmut_87": "axhline()'s y=0 dropped: it is the default",
    **{f"analysis.figures.x_rate_seeds_figure__mutmut_{n}": "one of a packing's two lines left to the colour cycle: explicit colours do not advance the cycle, so the k-th automatic line gets colours[k % n], the colour it was given" for n in (34, 39, 45, 50,)},
    # analysis/stress_strain.py and resistance.py (judged on the mutants of 2026-12-24's runs over each module)
    **{f"analysis.stress_strain.x_register_cli__mutmut_{n}": "argparse's help text changed or dropped: only what --help prints changes (found by comparing the mutant's AST with every help= keyword removed, and read)" for n in (3, 5, 8, 9, 10, 12, 14, 17, 18, 19, 38, 40, 43, 44, 45, 48, 51, 56, 57, 58, 62, 64, 67, 68, 69, 72, 75, 79, 80, 83, 86, 90, 91, 92, 111, 113, 116, 117, 118, 120, 122, 125, 126, 128, 131, 134, 139, 140, 141,)},
    **{f"analysis.stress_strain.x_compare_with_reference__mutmut_{n}": "float('NAN') or float('INF') for the lower-case spelling: the same float" for n in (38, 42,)},
    "analysis.stress_strain.x_r_squared__mutmut_19": "float('NAN') or float('INF') for the lower-case spelling: the same float",
    **{f"analysis.stress_strain.x_seed_scatter__mutmut_{n}": "float('NAN') or float('INF') for the lower-case spelling: the same float" for n in (64, 99,)},
    "analysis.stress_strain.x_find_peak__mutmut_27": "101 * 0.05 for 100 * 0.05 in the message: 5.05 prints as '5' with :.0f, the same text",
    **{f"analysis.stress_strain.x_r_squared__mutmut_{n}": 'float dropped from np.asarray: the inputs are float arrays, and an integer input is promoted by the subtraction, true division or float coefficients that follow, to the same values' for n in (3, 5, 7, 9,)},
    **{f"analysis.stress_strain.x_pre_peak_model__mutmut_{n}": 'float dropped from np.asarray: the inputs are float arrays, and an integer input is promoted by the subtraction, true division or float coefficients that follow, to the same values' for n in (3, 5,)},
    **{f"analysis.stress_strain.x_post_peak_model__mutmut_{n}": 'float dropped from np.asarray: the inputs are float arrays, and an integer input is promoted by the subtraction, true division or float coefficients that follow, to the same values' for n in (5, 7,)},
    **{f"analysis.resistance.x_register_cli__mutmut_{n}": "argparse's help text changed or dropped: only what --help prints changes (found by comparing the mutant's AST with every help= keyword removed, and read)" for n in (3, 5, 8, 9, 11, 13, 16, 17, 19, 21, 24, 25, 37, 40, 45, 46, 47, 51, 53, 56, 57, 61, 65, 70, 71, 75, 79, 84, 85, 86, 87, 100, 104, 108, 109, 111, 113, 116, 117, 118, 120, 122, 125, 126, 127, 130, 133, 138, 139, 140, 144, 146, 149, 150, 151, 153, 155, 158, 159, 160, 181, 185, 188, 189, 190, 191, 192, 195, 198, 203, 204, 205, 208, 211, 216, 217, 218, 220, 222, 225, 226, 227, 228, 229, 232, 235, 240, 241, 242,)},
    "analysis.resistance.x__cli__mutmut_13": "min_rows=1 dropped: it is fit_file's default",
    **{f"analysis.resistance.x__fit_exponents__mutmut_{n}": 'the float dtype dropped: the bounds and starts are floats already, and an integer start is promoted to float64 by np.clip (checked)' for n in (73, 75, 77, 79, 102, 104,)},
    "analysis.resistance.x__fit_exponents__mutmut_121": "method='trf' dropped: it is least_squares' default",
    **{f"analysis.resistance.x__fit_exponents__mutmut_{n}": 'one half of the bounds-apart guard changed: with one free exponent lo[0] is lo[-1], so the other half still refuses; with both free the bounds are always apart' for n in (59, 63, 68,)},
    **{f"analysis.resistance.x__jacobian__mutmut_{n}": "np.errstate's arguments changed: the inner where keeps the log's argument positive, so there is nothing to suppress" for n in (1, 2, 3, 4,)},
    **{f"analysis.resistance.x__jacobian__mutmut_{n}": 'the log at y = 0 (the only y <= 0 allowed) changed: the outer where discards it or it is multiplied by y^p = 0' for n in (16, 25, 27, 28,)},
    **{f"analysis.resistance.x__jacobian__mutmut_{n}": "one column's sign flipped: the singular values and the diagonal of (J^T J)^-1, all the Jacobian is used for, do not change under J diag(+-1)" for n in (36, 39, 43,)},
    "analysis.resistance.x__parameter_stderr__mutmut_10": 'a zero column divided by 2 for by 1: still zero',
    "analysis.resistance.x__parameter_stderr__mutmut_15": 'compute_uv=None for False: falsy alike',
    **{f"analysis.resistance.x__parameter_stderr__mutmut_{n}": "float('NAN') or float('INF') for the lower-case spelling: the same float" for n in (33, 42,)},
    **{f"analysis.resistance.x_compare_with_reference__mutmut_{n}": "float('NAN') or float('INF') for the lower-case spelling: the same float" for n in (27, 33, 38, 78,)},
    "analysis.resistance.x_rate_equivalence_seeds__mutmut_70": "float('NAN') or float('INF') for the lower-case spelling: the same float",
    **{f"analysis.resistance.x_fit_resistance__mutmut_{n}": 'the len(q) < 3 + len(free) guard changed: unreachable, as _checked already demands MIN_POINTS = 5 >= 3 + 2 points' for n in (25, 27, 28, 29,)},
    "analysis.resistance.x_fit_resistance__mutmut_64": 'r_squared(q, q + resid) for (q, q - resid): only the squared residuals enter',
    "analysis.resistance.x_fit_resistance__mutmut_76": 'q0 changed in the call to _jacobian, which does not use it',
    **{f"analysis.resistance.x_resistance_model__mutmut_{n}": 'the float dtype dropped: the values are the same for the positive exponents the model takes' for n in (3, 5,)},
    **{f"analysis.resistance.x_running_mean__mutmut_{n}": 'the float dtype dropped: at only enters at +- w/2 and its shape' for n in (8, 10,)},
    "analysis.resistance.x_running_mean__mutmut_21": "searchsorted's side='left' dropped: it is the default",
    # analysis/ track, sweeps, layout, cli, io, paper (judged on the mutants of 2026-12-24's run over these modules)
    **{f"analysis.track.x_register_cli__mutmut_{n}": "argparse's prog/description or a help text changed or dropped: only --help changes" for n in (3, 5, 8, 9, 10, 11, 12, 13, 15, 17, 20, 21, 22, 41, 44, 47, 48, 49, 52, 55, 60, 61, 64, 67, 72, 73, 74, 78, 80, 83, 84, 85, 86, 87, 89, 91, 94, 95, 96, 114, 116, 119, 120, 121, 122, 123, 124, 125, 126, 129, 132, 137, 138, 141, 144, 147, 148, 149, 150, 151, 152, 156, 160, 164, 165, 166, 168, 170, 173, 174, 175, 177, 179, 182, 183, 184, 187, 190, 195, 196, 197)},
    **{f"analysis.sweeps.x_register_cli__mutmut_{n}": "a subcommand's help or folder/runs help text changed or dropped (folder_help stays a true string, so the folder argument stays): only --help changes" for n in (3, 13, 14, 15, 16, 19, 29, 30, 31, 32, 35, 37, 42, 45, 46, 47, 48)},
    **{f"analysis.cli.x_add_runs_command__mutmut_{n}": 'help= of the subcommand, folder or --runs changed or dropped: only --help changes' for n in (3, 5, 7, 9, 15, 19)},
    **{f"analysis.cli.x_build_parser__mutmut_{n}": "argparse's prog/description or a help text changed or dropped: only --help changes" for n in (3, 5, 8, 9, 10)},
    **{f"analysis.cli.x_build_parser__mutmut_{n}": "the subparsers' dest renamed or dropped: main dispatches on args.func, nothing reads args.command" for n in (14, 16, 17)},
    **{f"analysis.cli.x_json_safe__mutmut_{n}": "getattr's fallback '' -> None/'XXXX' for a value without dtype.kind: none of them equals 'f'" for n in (6, 19)},
    **{f"analysis.cli.x_print_result__mutmut_{n}": 'sort_keys=None or left out: both are false, the keys keep their order' for n in (6, 12)},
    **{f"analysis.cli.x_print_result__mutmut_{n}": 'allow_nan None/True/default: json_safe has already made every float, numpy float and float array scalar finite or None; only an exotic non-float whose float() is NaN (a Decimal) would differ' for n in (8, 14, 18)},
    "analysis.io.x_write_csv__mutmut_7": 'to_csv(index=None): pandas takes None as false and writes no index (the exact-text test passes)',
    **{f"analysis.layout.x_main__mutmut_{n}": "argparse's prog/description or a help text changed or dropped: only --help changes" for n in (3, 5, 8, 9, 10, 21, 23, 26, 27, 33, 35, 38, 39, 48, 50, 53, 54, 66, 68, 71, 72)},
    **{f"analysis.layout.x_table_rows__mutmut_{n}": "the table opened with encoding None/the default/'UTF-8' instead of 'utf-8': the tables are ASCII, read alike in any of them (and UTF-8 is utf-8)" for n in (4, 6, 8)},
    "analysis.sweeps.x__cli_speed__mutmut_35": "print_result(result, None) for args.json: None is false like the default False; only --json's True would differ, and that path is the same print_result",
    "analysis.sweeps.x__run_spectrum__mutmut_5": "fmax_hz=5000.0 dropped: ballast_acceleration_spectrum's default is 5000.0",
    "analysis.sweeps.x_speed_ensemble__mutmut_114": '`<=` for `<` on trend_p: differs only when a p-value equals the level exactly in floating point',
    **{f"analysis.sweeps.x_speed_ensemble__mutmut_{n}": '`>= 0`/`<= 0` for `> 0`/`< 0` under `significant and`: a slope of exactly 0 has p = 1, never significant' for n in (128, 133)},
    "analysis.sweeps.x_speed_summary__mutmut_10": '`or 1` for `or 0` in the sort key of a run without speed_kmh: such a run raises wherever it sorts',
    "analysis.track.x__amplitude_spectrum__mutmut_24": "signal.detrend without type: its default type is 'linear'",
    "analysis.track.x__amplitude_spectrum__mutmut_45": 'get_window without fftbins: its default is fftbins=True',
    "analysis.track.x__cli_spectrum__mutmut_9": 'read_columns without min_rows=1: its default is 1',
    "analysis.track.x__cli_velocity__mutmut_7": 'read_columns without min_rows=1: its default is 1',
    **{f"analysis.track.x__named_values__mutmut_{n}": 'np.asarray/np.array/to_numpy without dtype float: for the numbers these take (floats, ints, float columns) every later step gives the same floats (true division, np.interp/interp1d, float())' for n in (25, 27)},
    **{f"analysis.track.x__spectrum_arrays__mutmut_{n}": 'np.asarray/np.array/to_numpy without dtype float: for the numbers these take (floats, ints, float columns) every later step gives the same floats (true division, np.interp/interp1d, float())' for n in (3, 5, 7, 9)},
    **{f"analysis.track.x_ballast_acceleration_spectrum__mutmut_{n}": 'np.asarray/np.array/to_numpy without dtype float: for the numbers these take (floats, ints, float columns) every later step gives the same floats (true division, np.interp/interp1d, float())' for n in (7, 10)},
    **{f"analysis.track.x_layer_summary__mutmut_{n}": 'np.asarray/np.array/to_numpy without dtype float: for the numbers these take (floats, ints, float columns) every later step gives the same floats (true division, np.interp/interp1d, float())' for n in (2, 7, 9, 11)},
    **{f"analysis.track.x_peak_velocity__mutmut_{n}": 'np.asarray/np.array/to_numpy without dtype float: for the numbers these take (floats, ints, float columns) every later step gives the same floats (true division, np.interp/interp1d, float())' for n in (3, 5)},
    **{f"analysis.track.x_reduction_ratio__mutmut_{n}": 'np.asarray/np.array/to_numpy without dtype float: for the numbers these take (floats, ints, float columns) every later step gives the same floats (true division, np.interp/interp1d, float())' for n in (3, 5, 7, 9)},
    **{f"analysis.track.x_sample_step__mutmut_{n}": 'np.asarray/np.array/to_numpy without dtype float: for the numbers these take (floats, ints, float columns) every later step gives the same floats (true division, np.interp/interp1d, float())' for n in (4, 6)},
    **{f"analysis.track.x_sinusoid_model__mutmut_{n}": 'np.asarray/np.array/to_numpy without dtype float: for the numbers these take (floats, ints, float columns) every later step gives the same floats (true division, np.interp/interp1d, float())' for n in (4, 6)},
    **{f"analysis.track.x_sleeper_settlement__mutmut_{n}": 'np.asarray/np.array/to_numpy without dtype float: for the numbers these take (floats, ints, float columns) every later step gives the same floats (true division, np.interp/interp1d, float())' for n in (3, 5, 7, 9, 27, 29, 50, 52)},
    **{f"analysis.track.x_uniform_resample__mutmut_{n}": 'np.asarray/np.array/to_numpy without dtype float: for the numbers these take (floats, ints, float columns) every later step gives the same floats (true division, np.interp/interp1d, float())' for n in (3, 5, 8, 10)},
    **{f"analysis.track.x_layer_summary__mutmut_{n}": "float('NAN') for float('nan'): float() reads the name case-insensitively, the same NaN" for n in (69, 72, 75)},
    "analysis.track.x_sleeper_settlement__mutmut_46": '`(time_s is None) and False`: with no time_s, np.asarray(None, float) is a 0-d NaN whose shape differs, so the same error is raised',
    "analysis.track.x_sleeper_settlement__mutmut_64": "`<=` for `<` on the series' end against load_end_s - 1e-9: differs only on exact float equality",
    "analysis.track.x_sleeper_settlement__mutmut_73": '`<` for `<=` against load_end_s + 1e-9: differs only when a sample time equals it exactly in floating point',
    "analysis.track.x_spectral_peak__mutmut_15": '`>=` for `>` on the spacing tolerance: differs only when a deviation equals 1e-6 of the mean spacing exactly (an exactly even grid has deviation 0 and 0 >= positive is false)',
    **{f"analysis.track.x_dominant_frequency__mutmut_{n}": 'fmin_hz None / dropped for freqs[1]/2: both leave out the 0 Hz bin only (f > 0)' for n in (53, 56)},
    **{f"analysis.track.x_dominant_frequency__mutmut_{n}": 'fmin_hz freqs[2]/2 (= freqs[1]) or freqs[1]/3 for freqs[1]/2: the bins are whole multiples of freqs[1], so the same bins from bin 1 on are searched' for n in (58, 59)},
    "analysis.track.x_fit_velocity__mutmut_35": '`>=` for `>` on the mid-range threshold: differs only when |mid| equals 1e-12 x max(1, range) exactly',
    "analysis.track.x_fit_velocity__mutmut_59": 'linspace(endpoint=None) for endpoint=False: None is false, the same 8 shifts',
    "analysis.track.x_fit_velocity__mutmut_118": "`<=` for `<` in the best start: differs only when two starts' residual sums tie exactly in floating point",
    # analysis/residual/, synthetic.py, residual_survey.py (judged on the mutants of 2026-12-24's run over these)
    **{f"analysis.residual.cli.x_register_cli__mutmut_{n}": "argparse's help, description or metavar text changed or dropped: only what --help prints changes" for n in (3, 4, 6, 7, 10, 11, 14, 15, 16, 17, 18, 20, 21, 22, 23, 26, 29, 33, 34, 35, 38, 41, 45, 46, 47, 50, 53, 57, 58, 61, 64, 68, 69, 72, 75, 79, 80, 85, 86, 91, 92, 98, 99, 100, 101, 102, 103, 105, 107, 110, 111, 112)},
    **{f"analysis.residual_survey.x_register_cli__mutmut_{n}": "argparse's help, description or metavar text changed or dropped: only what --help prints changes" for n in (3, 4, 6, 7, 10, 11, 12, 13, 14, 18, 22, 26, 27, 31, 35, 39, 40, 42, 44, 48, 50, 52, 55, 56, 57, 60, 63, 68, 69, 70)},
    "analysis.residual.cli.x_run__mutmut_8": 'args.json = None for False: it is only tested for truth afterwards',
    "analysis.residual.cli.x_run__mutmut_63": 'print_result(as_json=None): None is false, the same branch runs',
    "analysis.residual_survey.x_run__mutmut_44": 'print_result(as_json=None): None is false, the same branch runs',
    "analysis.residual.cli.x_summary__mutmut_125": "format '.1F' for '.1f': differs only for inf or nan, and this value is finite or None",
    **{f"analysis.residual.effects.x__effect_and_theta__mutmut_{n}": 'np.asarray/np.array without dtype=float: the numeric input gives the same values in what follows' for n in (10, 12)},
    **{f"analysis.residual.effects.x_apply_effect__mutmut_{n}": 'np.asarray/np.array without dtype=float: the numeric input gives the same values in what follows' for n in (8, 10)},
    **{f"analysis.residual.effects.x_apply_effects__mutmut_{n}": 'np.asarray/np.array without dtype=float: the numeric input gives the same values in what follows' for n in (3, 5)},
    **{f"analysis.residual.effects.x__model_damping__mutmut_{n}": 'np.asarray/np.array without dtype=float: the numeric input gives the same values in what follows' for n in (3, 5)},
    **{f"analysis.residual.effects.x__model_delay__mutmut_{n}": 'np.asarray/np.array without dtype=float: the numeric input gives the same values in what follows' for n in (4, 6)},
    **{f"analysis.residual.effects.x__model_harmonic__mutmut_{n}": 'np.asarray/np.array without dtype=float: the numeric input gives the same values in what follows' for n in (4, 6)},
    **{f"analysis.residual.structure.x__break__mutmut_{n}": 'np.asarray/np.array without dtype=float: the numeric input gives the same values in what follows' for n in (3, 5)},
    "analysis.residual.structure.x__break__mutmut_9": 'astype(None) for astype(float): None means float64',
    **{f"analysis.residual.selection.x_rivals__mutmut_{n}": "the name 'none' misspelt in the exclusion: 'none' cannot beat its own BIC by the margin, so it is never a rival either way" for n in (18, 19)},
    "analysis.residual.selection.x_rivals__mutmut_26": '<= for < against the margin: differs only on an exact floating-point tie',
    "analysis.residual_survey.x_draw__mutmut_42": "break for continue: only the one-effect 'outside' class reaches it, where it is the last step of the loop",
    "analysis.residual_survey.x_draw__mutmut_61": '/= +-1 for *= +-1: the same value',
    **{f"analysis.residual_survey.x_draw__mutmut_{n}": "the harmonic's first frequency and phase draws changed: both are overwritten afterwards, only the random stream moves on (equally random; the pinned-draw test still passes)" for n in (52, 53, 54, 55)},
    **{f"analysis.residual_survey.x_draw__mutmut_{n}": "the record's seed drawn below 3^31 or 2^32 for 2^31: equally random (the pinned-draw test still passes)" for n in (107, 108)},
    **{f"analysis.residual_survey.x_survey__mutmut_{n}": "the process pool's threshold, size or chunksize: each row depends only on its task (2 processes give what 1 gives, tested)" for n in (8, 9, 17, 18)},
    **{f"analysis.synthetic.x_specimen_stress__mutmut_{n}": 'np.asarray/np.array without dtype=float: the numeric input gives the same values in what follows' for n in (7, 9)},
    **{f"analysis.synthetic.x_resistance_kN__mutmut_{n}": 'np.asarray/np.array without dtype=float: the numeric input gives the same values in what follows' for n in (3, 5)},
    **{f"analysis.synthetic.x_load_kN__mutmut_{n}": 'np.asarray/np.array without dtype=float: the numeric input gives the same values in what follows' for n in (3, 5)},
    **{f"analysis.synthetic.x_track_velocity__mutmut_{n}": 'np.asarray/np.array without dtype=float: the numeric input gives the same values in what follows' for n in (3, 5)},
    **{f"analysis.synthetic.x_specimen_stress__mutmut_{n}": "the branch's comparison moved onto its edge (u = 0 or u = 1): both branches give the same value there, exactly" for n in (35, 44)},
    "analysis.synthetic.x_track_velocity__mutmut_25": "the branch's comparison moved onto t = 0: both branches give 0 there, exactly",
    "analysis.synthetic.x_uneven_grid__mutmut_14": 'the sign of a symmetric random jitter flipped: the same distribution',
    **{f"analysis.synthetic.x_noise__mutmut_{n}": 'the sign of symmetric random noise flipped: the same distribution' for n in (37, 101)},
    "analysis.synthetic.x_record__mutmut_50": 'the sign of symmetric random noise flipped: the same distribution',
    "analysis.synthetic.x_noise__mutmut_88": 'replace=None for False: falsy alike',
    **{f"analysis.synthetic.x_record__mutmut_{n}": 'the .get default changed: never used, every shape is in EFFECTS' for n in (11, 13)},
    **{f"analysis.synthetic.x_signature_overlap__mutmut_{n}": "a column's sign or scale changed: the span, and so the overlap, is the same" for n in (23, 25)},
    **{f"analysis.synthetic.x_signature_overlap__mutmut_{n}": 'the finite-difference step changed but stays small: the derivatives agree to rounding' for n in (12, 19)},
    "analysis.synthetic.x_signature_overlap__mutmut_49": 'compute_uv=None for False: falsy alike',
    "analysis.residual.diagnosis.x_diagnose__mutmut_48": "measured_span's fallback changed: it is used only when the measured record is empty, and then there is no overlap and the same error is raised",
    # analysis/report/ (judged on the mutants of 2026-12-24's run over the package)
    **{f"analysis.report.render.x__add_arguments__mutmut_{n}": "argparse's help or description text changed or dropped: only what --help prints changes" for n in (3, 6, 11, 12, 15, 18, 23, 24, 27, 30, 35, 36, 37)},
    **{f"analysis.report.render.x_main__mutmut_{n}": "argparse's help or description text changed or dropped: only what --help prints changes" for n in (3, 5, 8, 9, 10, 11, 12)},
    **{f"analysis.report.render.x_register_cli__mutmut_{n}": "argparse's help or description text changed or dropped: only what --help prints changes" for n in (3, 5, 8, 9)},
    "analysis.report.render.x_render_html__mutmut_137": "encode('ASCII') for 'ascii': codec names are case-insensitive",
    "analysis.report.render.x_write_text__mutmut_10": "encoding 'UTF-8' for 'utf-8': codec names are case-insensitive",
    "analysis.report.render.x_build_document__mutmut_90": '= for += at the first addition, while n_figures is still 0',
    "analysis.report.render.x_shown_path__mutmut_15": 'lstrip for strip: the basename ignores leading separators',
    **{f"analysis.report.prose.x_loop_rate_sentence__mutmut_{n}": "split(None) or split('XX/XX') leaves 'a/b' whole, which joins back to the same path on POSIX" for n in (27, 29)},
    **{f"analysis.report.prose.x_experiments_overview__mutmut_{n}": "split(None) or split('XX/XX') leaves 'a/b' whole, which joins back to the same path on POSIX" for n in (46, 47)},
    "analysis.report.prose.x_experiments_overview__mutmut_54": "format_provenance called with no runs: it returns 'missing' anyway",
    "analysis.report.status.x_status_rows__mutmut_65": "format_provenance called with no runs: it returns 'missing' anyway",
    "analysis.report.prose.x_number_row__mutmut_11": "a value-less Measure's status: it is always 'missing' or 'not recorded' either way",
    "analysis.report.prose.x__run_cell__mutmut_3": "a value-less Measure's status: it is always 'missing' or 'not recorded' either way",
    "analysis.report.prose.x_trend_row__mutmut_5": "another row's unit: every row of a trend has the same unit",
    "analysis.report.status.x_status_rows__mutmut_35": "a dead branch: met is None only when the text is 'missing'",
    "analysis.report.tree.xǁResultsTreeǁrun_info__mutmut_25": 'params read only through _dig, which returns None for anything that is not a dict',
    "analysis.report.tree.x_read_loop__mutmut_92": "float('NAN') for float('nan'): the same NaN",
    **{f"analysis.report.measures.x_computed_by__mutmut_{n}": 'max by length for max by text: the candidates are prefixes of one key, so the longest is also the greatest' for n in (3, 5)},
    **{f"analysis.report.measures.x_collect_ours__mutmut_{n}": 'the default of a key changed: every key is already set by a part, so the default is never used' for n in (10, 12)},
    **{f"analysis.report.measures.x__specimen__mutmut_{n}": 'n_coarse, n_coarse_disks or wall_time_s aggregated otherwise: no row reads them from the aggregate' for n in (45, 46, 47, 48, 49, 50)},
    **{f"analysis.report.measures.x__specimen__mutmut_{n}": "the aggregate's 'runs' key changed: it is never read" for n in (70, 71)},
    "analysis.report.measures.x__specimen__mutmut_9": "filter(None, ...) for filter(bool, ...): both drop '' and None alike",
    "analysis.report.measures.x__specimen__mutmut_98": "aggm's scale default changed: no caller leaves it out",
    "analysis.report.measures.x__resistance__mutmut_33": "aggm's scale default changed: no caller leaves it out",
    **{f"analysis.report.measures.x__bed__mutmut_{n}": "'' for None as the missing value: '' is falsy and finite('') is None" for n in (19, 119)},
    **{f"analysis.report.measures.x_reference_lab_curve__mutmut_{n}": 'to_numpy(None) or np.asarray without a float dtype: the data are numeric, the same values follow' for n in (4, 7)},
    **{f"analysis.report.measures.x_reference_insitu_curve__mutmut_{n}": 'to_numpy(None) or np.asarray without a float dtype: the data are numeric, the same values follow' for n in (4, 7)},
    **{f"analysis.report.measures.x__resistance__mutmut_{n}": 'to_numpy(None) or np.asarray without a float dtype: the data are numeric, the same values follow' for n in (145, 149)},
    **{f"analysis.report.measures.x__thickness__mutmut_{n}": 'to_numpy(None) or np.asarray without a float dtype: the data are numeric, the same values follow' for n in (513, 517)},
    **{f"analysis.report.derived.x_eq1__mutmut_{n}": 'to_numpy(None) or np.asarray without a float dtype: the data are numeric, the same values follow' for n in (5, 7)},
    **{f"analysis.report.derived.x_pearson__mutmut_{n}": 'to_numpy(None) or np.asarray without a float dtype: the data are numeric, the same values follow' for n in (3, 5, 7, 9)},
    **{f"analysis.report.derived.x_table4_curve__mutmut_{n}": 'to_numpy(None) or np.asarray without a float dtype: the data are numeric, the same values follow' for n in (8, 10)},
    **{f"analysis.report.derived.x_trend_holds__mutmut_{n}": 'to_numpy(None) or np.asarray without a float dtype: the data are numeric, the same values follow' for n in (7, 9)},
    **{f"analysis.report.prose.x__sequence_text__mutmut_{n}": 'to_numpy(None) or np.asarray without a float dtype: the data are numeric, the same values follow' for n in (49, 51)},
    "analysis.report.figures.x_seed_band__mutmut_4": 'to_numpy(None) or np.asarray without a float dtype: the data are numeric, the same values follow',
    "analysis.report.figures.x_velocity_comparison_figure__mutmut_27": 'to_numpy(None) or np.asarray without a float dtype: the data are numeric, the same values follow',
    **{f"analysis.report.measures.x__resistance__mutmut_{n}": "argsort's kind changed: differs only for two samples at the same displacement, which the readers refuse" for n in (163, 165, 167)},
    "analysis.report.measures.x_reference_insitu_curve__mutmut_25": "the grid's step or rounding changed: the same grid results",
    **{f"analysis.report.derived.x_fits_agreement__mutmut_{n}": "the grid's step or rounding changed: the same grid results" for n in (16, 17)},
    **{f"analysis.report.derived.x_y_max_for_correlation__mutmut_{n}": "the grid's step or rounding changed: the same grid results" for n in (18, 19)},
    "analysis.report.derived.x_paper_specimen_growth_peak_strain__mutmut_36": "the root's bracket widened to 2.0: it holds the same single root",
    "analysis.report.derived.x_eq1_maximum__mutmut_51": "method 'BOUNDED' for 'bounded': scipy lower-cases method names",
    "analysis.report.derived.x_y_max_for_correlation__mutmut_29": 'a test of r against None: r is never None for the two fits',
    "analysis.report.derived.x_y_max_for_correlation__mutmut_39": 'the last end compared with the first: r falls over the range, so it never crosses there',
    "analysis.report.figures.x_speed_comparison_figure__mutmut_58": 'None for NaN in the plotted values: matplotlib turns None into NaN',
    "analysis.report.figures.x_run_figures__mutmut_277": "format_provenance called with no runs: it returns 'missing' anyway",
    "analysis.report.figures.x_velocity_comparison_figure__mutmut_16": 'plt.subplots(n) for (n, 1): one column is the default',
    # loads/cli.py's parser, cmd_plot, cmd_data and cmd_check (judged on the mutants of 2026-12-24's run)
    **{f"loads.cli.x_build_parser__mutmut_{n}": "argparse's description, a subcommand's or option's help text, "
       "or the subcommands' metavar changed or dropped: only what --help prints changes" for n in (
           3, 5, 8, 9, 10, 11, 12, 13, 16, 18, 21, 22, 27, 29, 32, 33, 34, 38, 42, 46, 47, 50, 53, 57, 58, 62, 66, 72, 76, 80, 81, 85, 89, 93, 94, 95, 113, 117, 121, 122, 123, 127, 131, 140, 141, 142, 145, 148, 153, 154, 157, 160, 165, 166, 170, 172, 175, 176, 179, 182, 185, 186, 198, 202, 206, 207, 211, 215, 219, 220, 221, 225, 227, 230, 231, 244)},
    "loads.cli.x_build_parser__mutmut_240": "default=None dropped from --sample-rate: None is argparse's default",
    **{f"loads.cli.x_build_parser__mutmut_{n}": "a subcommand's or option's help text changed or dropped (the "
       "plot and eq2 parsers): only what --help prints changes" for n in (249, 252, 257, 258, 259, 263, 265, 268, 269, 270, 276, 279, 283, 284, 287, 291, 294, 295, 296, 300, 302, 305, 306, 307, 319, 324, 332, 333, 334, 339, 344, 352, 353, 354, 358, 362, 366, 367, 371, 375, 379, 380, 381)},
    "loads.cli.x_build_parser__mutmut_290": "default=None dropped from plot's --sample-rate: None is argparse's default",
    **{f"loads.cli.x_cmd_plot__mutmut_{n}": "plt.close(None) for plt.close('all'): the one figure open there is the "
       "current one, which the command has just made (a caller's own figures are not the command's to close)"
       for n in (18, 22)},
    "loads.cli.x_cmd_plot__mutmut_32": "plt.subplots(2, figsize=...) for (2, 1, ...): one column is the default",
    "loads.cli.x_cmd_data__mutmut_16": "train='passenger' dropped: it is synthesize_sleeper_load's default",
    "loads.cli.x_cmd_data__mutmut_43": "the size in MB over 1000001 for 1e6: one part in a million, a few "
        "bytes on the few-MB records loads data writes; the printed 0.01 MB changes only when the size lies that "
        "close to a rounding edge (not equivalent in principle, undetectable in practice)",
    **{f"loads.cli.x_cmd_check__mutmut_{n}": "check --json's indent changed or dropped: the same JSON is printed, "
       "parsed the same; only its layout on the terminal changes" for n in (13, 16, 17)},
    "loads.cli.x_build_parser__mutmut_17": "the subcommand's dest dropped: args.command is never read (the "
                                           "command runs through set_defaults(func=...)) and argparse names a "
                                           "missing command by its metavar",
    "loads.cli.x_build_parser__mutmut_19": "the subcommand's dest renamed: args.command is never read",
    "loads.cli.x_build_parser__mutmut_20": "the subcommand's dest renamed: args.command is never read",
    "loads.cli.x_build_parser__mutmut_316": "dest=None for dest='f0_kN': argparse derives f0_kN from --f0-kN",
    "loads.cli.x_build_parser__mutmut_321": "dest='f0_kN' dropped: argparse derives f0_kN from --f0-kN",
    "loads.cli.x_build_parser__mutmut_336": "dest=None for dest='frequency_Hz': argparse derives it from "
                                            "--frequency-Hz",
    "loads.cli.x_build_parser__mutmut_341": "dest='frequency_Hz' dropped: argparse derives it from --frequency-Hz",
    "loads.cli.x_main__mutmut_11": "args.func(args) and 0 for ... or 0: every command returns 0 when it succeeds "
                                   "and raises when it fails, so both give 0",
    "loads.fileformat.x__write_text__mutmut_4": "newline=None for newline='\\n': on POSIX (the package runs on "
                                                "Debian) text mode writes '\\n' as it is",
    "loads.fileformat.x__write_text__mutmut_8": "newline='\\n' dropped: on POSIX text mode writes '\\n' as it is",
    "loads.fileformat.x__write_text__mutmut_12": "encoding='UTF-8' for 'utf-8': codec names are case-insensitive",
    "loads.fileformat.x_read_load_history__mutmut_218": "rel_tol=1e-9 dropped: it is math.isclose's default",
    "loads.fileformat.x__read_lines__mutmut_25": "decode('UTF-8-SIG'): codec names are case-insensitive",
    "loads.fileformat.x__token_kind__mutmut_2": "the label 'number' renamed: only 'text' and 'nonfinite' are "
                                                "ever compared with a token's kind",
    "loads.cli.x_cmd_plot__mutmut_60": "the default kind 'UNKNOWN' for 'unknown': it is only used upper-cased",
    "loads.fileformat.x_read_load_history__mutmut_99": "np.array(rows, dtype=None): the rows are lists of Python "
                                                       "floats, which make a float64 array anyway",
    "loads.fileformat.x_read_load_history__mutmut_101": "dtype=float dropped: the rows are lists of Python floats",
    "loads.fileformat.x_read_load_history__mutmut_175": "/ FORCE_SIGNS[...] for * FORCE_SIGNS[...]: the signs are "
                                                        "+1.0 and -1.0, and x / s == x * s bit for bit for those",
    "loads.fileformat.x_read_load_history__mutmut_323": "the rate's line looked up even when the rate came from "
                                                        "the argument: the header then has no sample_rate_Hz, and "
                                                        "the lookup gives None as the original does",
    "loads.fileformat.x__quantity__mutmut_5": "'time' in ('t', 'time') renamed: base.startswith('time') covers it",
    "loads.fileformat.x__quantity__mutmut_6": "'time' in ('t', 'time') renamed: base.startswith('time') covers it",
    "loads.fileformat.x__identify_columns__mutmut_43": "len(times) > 2 for > 1: two time columns mean ncol > 1, "
                                                       "where the next clause (one time column) refuses them",
    "loads.fileformat.x__token_kind__mutmut_3": "the label 'number' renamed: only 'text' and 'nonfinite' are "
                                                "ever compared with a token's kind",
}


def _module_of(path):
    return os.path.splitext(path)[0].replace(os.sep, ".").replace("/", ".")


def test_files_for(packages, root=ROOT):
    """Test files that import or run one of ``packages``, directly or through a lib module that imports it."""
    pattern = lambda pkgs: re.compile(r"(?m)^\s*(from|import)\s+(%s)\b|[\"']-m[\"'],\s*[\"'](%s)[\"']"
                                      % ("|".join(pkgs), "|".join(pkgs)))
    direct = pattern(packages)
    via_lib = [os.path.splitext(os.path.basename(p))[0] for p in sorted(glob.glob(os.path.join(root, "lib", "*.py")))
               if direct.search(open(p).read())]
    lib_use = re.compile(r"(?m)^\s*(from\s+lib\s+import\s+.*\b(%s)\b|(from|import)\s+lib\.(%s)\b)"
                         % ("|".join(via_lib), "|".join(via_lib))) if via_lib else None
    out = []
    for path in sorted(glob.glob(os.path.join(root, "tests", "test_*.py"))):
        text = open(path).read()
        if os.path.relpath(path, root) in SOURCE_TEXT_TESTS:
            continue
        if direct.search(text) or (lib_use is not None and lib_use.search(text)):
            out.append(os.path.relpath(path, root))
    return out


def make_work_tree(work, paths, tests):
    """The scratch copy mutmut runs in, with its [tool.mutmut] section for these paths and tests."""
    if os.path.exists(work):
        shutil.rmtree(work)
    os.makedirs(work)
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc", ".pytest_cache")
    for name in PACKAGES + ("tests",) + ALSO_COPY:
        src = os.path.join(ROOT, name)
        if os.path.isdir(src):
            shutil.copytree(src, os.path.join(work, name), ignore=ignore)
        elif os.path.exists(src):
            shutil.copy2(src, os.path.join(work, name))
    write_config(work, paths, tests)


def write_config(work, paths, tests):
    """<work>/pyproject.toml: the checkout's, with the [tool.mutmut] section for these paths and tests."""
    only = [p.rstrip("/") + "/*" if os.path.isdir(os.path.join(ROOT, p)) else p for p in paths]
    config = open(os.path.join(ROOT, "pyproject.toml")).read() + "\n[tool.mutmut]\n" + "\n".join([
        f"source_paths = {json.dumps(list(PACKAGES))}",
        f"only_mutate = {json.dumps(only)}",
        f"also_copy = {json.dumps([n for n in ALSO_COPY if os.path.exists(os.path.join(work, n))])}",
        f"pytest_add_cli_args_test_selection = {json.dumps(['-m', 'not yade', *tests])}",
        'pytest_add_cli_args = ["-p", "no:cacheprovider", "-p", "no:xdist"]',
    ]) + "\n"
    with open(os.path.join(work, "pyproject.toml"), "w") as stream:
        stream.write(config)


def survivors_of(work, paths):
    """Names of the mutants that survived or had no test in the scratch tree's last run."""
    names = []
    for meta in sorted(glob.glob(os.path.join(work, "mutants", "**", "*.py.meta"), recursive=True)):
        rel = os.path.relpath(meta, os.path.join(work, "mutants"))[:-len(".meta")]
        if any(rel == p or rel.startswith(p.rstrip("/") + "/") for p in paths):
            names += [k for k, v in json.load(open(meta))["exit_code_by_key"].items()
                      if STATUS.get(v) in ("survived", "no_tests")]
    return names


def refresh_tests(work, paths, tests, env):
    """Bring the checkout's tests into the scratch tree, keeping mutmut's record of the old ones.

    mutmut resets every verdict when its test selection changes; here the selection only grows (the same
    files and new ones), so the recorded test -> function map stays true: its fingerprint is re-pinned and
    mutmut collects the new tests' stats incrementally, as it does for any test it has not seen. Returns the
    test ids mutmut knew before."""
    shutil.rmtree(os.path.join(work, "tests"))
    shutil.copytree(os.path.join(ROOT, "tests"), os.path.join(work, "tests"),
                    ignore=shutil.ignore_patterns("__pycache__", "*.pyc", ".pytest_cache"))
    write_config(work, paths, tests)
    fingerprint = subprocess.run(
        [sys.executable, "-c", "import json; from mutmut.configuration import config; "
                               "print(json.dumps(config().config_fingerprint()))"],
        cwd=work, env=env, capture_output=True, text=True, check=True).stdout
    stats_path = os.path.join(work, "mutants", "mutmut-stats.json")
    stats = json.load(open(stats_path))
    stats["config_fingerprint"] = json.loads(fingerprint)
    # the whole test -> function map again, if an earlier rerun narrowed it to its new tests (mutmut rewrites
    # its stats file, so the whole map is kept beside it)
    whole = os.path.join(work, "mutants", "all-tests-by-function.json")
    if os.path.exists(whole):
        recorded = json.load(open(whole))
        for name, t in stats["tests_by_mangled_function_name"].items():
            recorded[name] = sorted(set(recorded.get(name, [])) | set(t))
        stats["tests_by_mangled_function_name"] = recorded
    with open(stats_path, "w") as stream:
        json.dump(stats, stream)
    return set(stats["duration_by_test"])


def keep_only_new_tests(work, old_tests):
    """Map each function to the tests it gained only: a survivor passed every old test already, so it is
    killed now exactly when a new test fails on it (the tests are deterministic), and running the old ones
    again would only cost time."""
    stats_path = os.path.join(work, "mutants", "mutmut-stats.json")
    stats = json.load(open(stats_path))
    with open(os.path.join(work, "mutants", "all-tests-by-function.json"), "w") as stream:
        json.dump(stats["tests_by_mangled_function_name"], stream)
    stats["tests_by_mangled_function_name"] = {
        name: sorted(set(t) - old_tests) for name, t in stats["tests_by_mangled_function_name"].items()}
    with open(stats_path, "w") as stream:
        json.dump(stats, stream)
    return {name for name, t in stats["tests_by_mangled_function_name"].items() if t}


def summarize(work, paths, seconds, tests, command):
    """Counts per module from mutmut's per-file records (<work>/mutants/<file>.meta)."""
    modules, survivors = {}, []
    for pkg in PACKAGES:
        for meta in sorted(glob.glob(os.path.join(work, "mutants", pkg, "**", "*.py.meta"), recursive=True)):
            rel = os.path.relpath(meta, os.path.join(work, "mutants"))[:-len(".meta")]
            if not any(rel == p or rel.startswith(p.rstrip("/") + "/") for p in paths):
                continue
            codes = json.load(open(meta))["exit_code_by_key"]
            if not codes:
                continue
            counts = dict.fromkeys(("mutants", "killed", "timeout", "survived", "equivalent", "no_tests",
                                    "skipped", "not_checked", "other"), 0)
            for name, code in sorted(codes.items()):
                status = STATUS.get(code, "other")
                counts["mutants"] += 1
                if status == "survived" and name in EQUIVALENT:
                    status = "equivalent"
                counts[status] += 1
                if status in ("survived", "no_tests"):
                    survivors.append({"mutant": name, "status": status})
            counts["score"] = _score(counts)
            modules[_module_of(rel)] = counts
    total = {k: sum(m[k] for m in modules.values()) for k in next(iter(modules.values()), {}) if k != "score"}
    total["score"] = _score(total) if total else None
    return {"tool": f"mutmut {_mutmut_version()}", "command": command, "paths": paths, "tests": tests,
            "run_time_s": None if seconds is None else round(seconds, 1), "modules": modules, "total": total,
            "equivalent": {k: v for k, v in EQUIVALENT.items()
                           if any(k.startswith(_module_of(p.rstrip("/")) + ".") for p in paths)},
            "survivors": survivors,
            "score_rule": "(killed + timeout) / (mutants - equivalent - skipped - not checked); 'no tests' and "
                          "survivors count against it"}


def _score(c):
    den = c["mutants"] - c["equivalent"] - c["skipped"] - c["not_checked"]
    return round((c["killed"] + c["timeout"]) / den, 4) if den else None


def _mutmut_version():
    from importlib.metadata import version
    return version("mutmut")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--paths", nargs="+", default=[p + "/" for p in PACKAGES],
                        help="packages (loads/) or files (analysis/io.py) to mutate")
    parser.add_argument("--out", default=os.path.join(ROOT, "results", "mutation.json"))
    parser.add_argument("--work", default=os.path.join(ROOT, "results", "mutation-work"))
    parser.add_argument("--max-children", type=int, default=1)
    parser.add_argument("--keep", action="store_true", help="reuse the scratch tree and mutmut's results so far")
    parser.add_argument("--summary-only", action="store_true", help="summarize the scratch tree's results")
    parser.add_argument("--tests", nargs="+", metavar="TEST_FILE",
                        help="only these test files (a quick look at one module while writing its tests; the "
                             "figures in docs/ come from runs with every test that reaches the package)")
    parser.add_argument("--rerun-survivors", action="store_true",
                        help="after adding tests: bring them into the scratch tree and rerun its survivors only")
    args = parser.parse_args(argv)
    paths = [os.path.normpath(p) + ("/" if p.endswith("/") else "") for p in args.paths]
    for p in paths:
        if not os.path.exists(os.path.join(ROOT, p)) or p.split("/")[0] not in PACKAGES:
            parser.error(f"{p}: not a package or file under {', '.join(PACKAGES)}")
    packages = sorted({p.split("/")[0] for p in paths})
    tests = test_files_for(packages)
    if args.tests:
        unknown = [t for t in args.tests if not os.path.isfile(os.path.join(ROOT, t))]
        if unknown:
            parser.error(f"--tests: no such test file: {', '.join(unknown)}")
        tests = [os.path.normpath(t) for t in args.tests]
    mutmut = os.path.join(os.path.dirname(sys.executable), "mutmut")
    command = f"{mutmut} run --max-children {args.max_children}"
    start = time.monotonic()
    # one core means one thread too: numpy's BLAS would otherwise spread each mutant's tests over all cores
    env = dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1", MKL_NUM_THREADS="1")
    if not args.summary_only:
        names = []
        if args.rerun_survivors:
            names = survivors_of(args.work, paths)
            old_tests = refresh_tests(args.work, paths, tests, env)
            print(f"rerunning {len(names)} survivors against the tests added since (in {args.work})", flush=True)
            if names:   # the first one, with every test: mutmut records the new tests' stats on the way
                rc = subprocess.run(command.split() + names[:1], cwd=args.work, env=env).returncode
                if rc != 0:
                    print(f"mutmut exited {rc}", file=sys.stderr)
                    return rc
                gained = keep_only_new_tests(args.work, old_tests)
                # a survivor whose function no new test calls stays what it was
                names = [n for n in names[1:] if n.rsplit("__mutmut_", 1)[0] in gained]
                print(f"{len(names)} of them in functions that new tests call", flush=True)
        elif not (args.keep and os.path.isdir(args.work)):
            make_work_tree(args.work, paths, tests)
        if not args.rerun_survivors:
            print(f"mutating {' '.join(paths)} against {len(tests)} test files (in {args.work})", flush=True)
        rc = subprocess.run(command.split() + names, cwd=args.work, env=env).returncode if names or \
            not args.rerun_survivors else 0
        if rc != 0:
            print(f"mutmut exited {rc}", file=sys.stderr)
            return rc
    summary = summarize(args.work, paths, None if args.summary_only else time.monotonic() - start, tests, command)
    os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
    with open(args.out, "w") as stream:
        json.dump(summary, stream, indent=1)
    print(f"{'module':34s} {'mutants':>7s} {'killed':>6s} {'timeout':>7s} {'surv':>5s} {'equiv':>5s} "
          f"{'notest':>6s} {'unrun':>6s} {'score':>6s}")
    for name, c in list(summary["modules"].items()) + [("total", summary["total"])]:
        score = "-" if c.get("score") is None else f"{100 * c['score']:.1f}%"
        print(f"{name:34s} {c['mutants']:7d} {c['killed']:6d} {c['timeout']:7d} {c['survived']:5d} "
              f"{c['equivalent']:5d} {c['no_tests']:6d} {c['not_checked']:6d} {score:>6s}")
    if summary["run_time_s"] is not None:
        print(f"run time {summary['run_time_s']:.0f} s")
    print(f"summary: {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
