"""The paper's published numbers and the trends it states, one home for every figure the paper gives.

``PAPER`` holds each number with its group, quantity, unit, section or table and, where the paper is read
one way of several, a note; ``TRENDS`` the trends the paper states, as sequences of ``PAPER`` ids. The
reference curves in ``calibration/`` (the laboratory curve, the in-situ curve, Table 4), the report and the
tests read them from here (:func:`value`). These are the paper's values, not results of this study. Plain
Python: no yade.
"""

# "does not change much" (Sec. 3.3): spread (max - min) of at most this fraction of the mean.
FLAT_TOLERANCE = 0.10
LAYERS = ("sleeper", "ballast", "asphalt", "subgrade")
THICKNESSES_CM = ("8", "16", "24")
SPEEDS_KMH = ("80", "120", "160")

# =============================================================================
# The paper's published numbers (not our results)
# =============================================================================
def row(group, quantity, value, unit, source, printed=None, note=""):
    """One number's row: its group, quantity, value in ``unit``, the section it comes from, how the paper
    prints it and a note on how it is read."""
    return {"group": group, "quantity": quantity, "value": float(value), "unit": unit, "source": source,
            "printed": printed if printed is not None else f"{value:g}", "note": note}


_p = row  # the short name for the table below


#: Every number the paper reports, keyed by row id, with the section it comes from.
#: Source: the paper in ../shared/paper/ ("Research on Mechanical Characteristics of
#: Asphalt Graded Gravel Layer with Ballast Bed under Train Load"). These are the
#: paper's published values, not results of this study.
PAPER = {
    # ---- Sec. 2.1, Table 1, Fig. 4: uniaxial compression --------------------------------------
    "specimen.peak_lab": _p("specimen", "peak compressive strength, laboratory test", 5.37, "MPa",
                            "§2.1 text (with Fig. 4)"),
    "specimen.peak_sim": _p("specimen", "peak compressive strength, paper's PFC2D simulation", 5.42, "MPa",
                            "§2.1 text (with Fig. 4)"),
    "specimen.r2_pre": _p("specimen", "correlation R² test vs simulation, before the peak", 0.994, "-",
                          "§2.1 text; Table 1"),
    "specimen.r2_post": _p("specimen", "correlation R² test vs simulation, after the peak", 0.957, "-",
                           "§2.1 text; Table 1"),
    "specimen.pre_A_lab": _p("specimen", "growth fit σ = Aε + Bε² + Cε³, laboratory: A", 88195, "kPa",
                             "Table 1", note="units not stated; kPa with ε a ratio (calibration/specimen/README.md)"),
    "specimen.pre_B_lab": _p("specimen", "growth fit, laboratory: B", -1.32, "kPa", "Table 1"),
    "specimen.pre_C_lab": _p("specimen", "growth fit, laboratory: C", 5.78, "kPa", "Table 1"),
    "specimen.pre_A_sim": _p("specimen", "growth fit σ = Aε + Bε² + Cε³, simulation: A", 88217, "kPa", "Table 1"),
    "specimen.pre_B_sim": _p("specimen", "growth fit, simulation: B", -1.21, "kPa", "Table 1"),
    "specimen.pre_C_sim": _p("specimen", "growth fit, simulation: C", 5.72, "kPa", "Table 1"),
    "specimen.post_m_lab": _p("specimen", "reduce fit y = 1/x^m, laboratory: m", 1.14, "-", "Table 1",
                              note="read as σ/σp = (ε/εp)^-m"),
    "specimen.post_m_sim": _p("specimen", "reduce fit y = 1/x^m, simulation: m", 1.18, "-", "Table 1"),
    # ---- Sec. 2.2, Eq. 1: longitudinal resistance ---------------------------------------------
    "resistance.Q0_meas": _p("resistance", "Eq. 1 fit of the in-situ measurement: Q0", 8.59, "kN", "§2.2, Eq. 1 fit"),
    "resistance.B_meas": _p("resistance", "Eq. 1 fit of the in-situ measurement: B",
                            17.55, "kN/mm", "§2.2, Eq. 1 fit"),
    "resistance.C_meas": _p("resistance", "Eq. 1 fit of the in-situ measurement: C", 30.01, "kN/mm^0.75",
                            "§2.2, Eq. 1 fit"),
    "resistance.Q0_sim": _p("resistance", "Eq. 1 fit of the paper's simulation: Q0", 2.63, "kN", "§2.2, Eq. 1 fit"),
    "resistance.B_sim": _p("resistance", "Eq. 1 fit of the paper's simulation: B", 13.01, "kN/mm", "§2.2, Eq. 1 fit"),
    "resistance.C_sim": _p("resistance", "Eq. 1 fit of the paper's simulation: C", 27.26, "kN/mm^0.75",
                           "§2.2, Eq. 1 fit"),
    "resistance.Z": _p("resistance", "Eq. 1 exponent Z (both fits)", 1.0, "-", "§2.2, Eq. 1 fits (linear y term)"),
    "resistance.N": _p("resistance", "Eq. 1 exponent N (both fits)",
                       4.0 / 3.0, "-", "§2.2 (\"N is taken as 4/3\" [16])",
                       printed="4/3"),
    "resistance.correlation": _p("resistance", "correlation coefficient, DEM vs in-situ measurement", 0.925, "-",
                                 "§2.2 text",
                                 note="range and kind (r or R²) not stated; ours: Pearson r over the overlap"),
    # ---- Sec. 3.1, Table 4, Fig. 12: velocity by layer ----------------------------------------
    "table4.A_sleeper": _p("velocity", "Table 4 fit v = A(-1 - sin(2πft - π/2)), sleeper: A",
                           0.49, "m/s", "§3.1, Table 4"),
    "table4.f_sleeper": _p("velocity", "Table 4 fit, sleeper: f", 9.95, "Hz", "§3.1, Table 4"),
    "table4.r2_sleeper": _p("velocity", "Table 4 fit, sleeper: R²", 0.997, "-", "§3.1, Table 4"),
    "table4.A_ballast": _p("velocity", "Table 4 fit, ballast: A", 0.44, "m/s", "§3.1, Table 4"),
    "table4.f_ballast": _p("velocity", "Table 4 fit, ballast: f", 9.55, "Hz", "§3.1, Table 4"),
    "table4.r2_ballast": _p("velocity", "Table 4 fit, ballast: R²", 0.917, "-", "§3.1, Table 4"),
    "table4.A_asphalt": _p("velocity", "Table 4 fit, asphalt gravel: A", 0.26, "m/s", "§3.1, Table 4"),
    "table4.f_asphalt": _p("velocity", "Table 4 fit, asphalt gravel: f", 9.37, "Hz", "§3.1, Table 4"),
    "table4.r2_asphalt": _p("velocity", "Table 4 fit, asphalt gravel: R²", 0.908, "-", "§3.1, Table 4"),
    "table4.A_subgrade": _p("velocity", "Table 4 fit, subgrade: A", 0.16, "m/s", "§3.1, Table 4"),
    "table4.f_subgrade": _p("velocity", "Table 4 fit, subgrade: f", 8.89, "Hz", "§3.1, Table 4"),
    "table4.r2_subgrade": _p("velocity", "Table 4 fit, subgrade: R²", 0.907, "-", "§3.1, Table 4"),
    "velocity.peak_ballast": _p("velocity", "velocity peak, ballast layer", 1.15, "m/s", "§3.1 text (Fig. 12)"),
    "velocity.peak_asphalt": _p("velocity", "velocity peak, asphalt gravel layer",
                                0.89, "m/s", "§3.1 text (Fig. 12)"),
    "velocity.peak_subgrade": _p("velocity", "velocity peak, subgrade", 0.65, "m/s", "§3.1 text (Fig. 12)"),
    "velocity.atten_ballast_asphalt": _p("velocity", "velocity attenuation ballast → asphalt", 22.6, "%",
                                         "§3.1 text", note="(v_upper - v_lower)/v_upper"),
    "velocity.atten_asphalt_subgrade": _p("velocity", "velocity attenuation asphalt → subgrade", 26.6, "%",
                                          "§3.1 text", note="(v_upper - v_lower)/v_upper"),
    # ---- Sec. 3.2, Fig. 13: vertical dynamic displacement -----------------------------------
    "disp.8.ballast": _p("displacement", "vertical dynamic displacement, 8 cm asphalt, ballast",
                         4.53, "cm", "§3.2 text; Fig. 13a"),
    "disp.8.asphalt": _p("displacement", "vertical dynamic displacement, 8 cm asphalt, asphalt layer",
                         2.58, "cm", "§3.2 text; Fig. 13a"),
    "disp.8.subgrade": _p("displacement", "vertical dynamic displacement, 8 cm asphalt, subgrade",
                          1.69, "cm", "§3.2 text; Fig. 13a"),
    "disp.16.ballast": _p("displacement", "vertical dynamic displacement, 16 cm asphalt, ballast",
                          4.23, "cm", "§3.2 text; Fig. 13b",
                          note="text says \"8 cm\" here; read as 16 cm"),
    "disp.16.asphalt": _p("displacement", "vertical dynamic displacement, 16 cm asphalt, asphalt layer",
                          2.48, "cm", "§3.2 text; Fig. 13b"),
    "disp.16.subgrade": _p("displacement", "vertical dynamic displacement, 16 cm asphalt, subgrade",
                           0.71, "cm", "§3.2 text; Fig. 13b"),
    "disp.24.ballast": _p("displacement", "vertical dynamic displacement, 24 cm asphalt, ballast",
                          4.02, "cm", "§3.2 text; Fig. 13c"),
    "disp.24.asphalt": _p("displacement", "vertical dynamic displacement, 24 cm asphalt, asphalt layer",
                          2.62, "cm", "§3.2 text; Fig. 13c"),
    "disp.24.subgrade": _p("displacement", "vertical dynamic displacement, 24 cm asphalt, subgrade",
                           0.69, "cm", "§3.2 text; Fig. 13c"),
    "disp.reduction_ballast_8_16": _p("displacement", "ballast displacement reduction 8 → 16 cm",
                                      6.6, "%", "§3.2 text",
                                      note="successive: 1 - x16/x8"),
    "disp.reduction_ballast_16_24": _p("displacement", "ballast displacement reduction 16 → 24 cm",
                                       4.9, "%", "§3.2 text",
                                       note="successive: 1 - x24/x16"),
    # ---- Sec. 3.3, Fig. 14: vertical dynamic stress -------------------------------------------
    "stress.8.ballast": _p("stress", "vertical dynamic stress peak, 8 cm asphalt, ballast",
                           0.32, "MPa", "§3.3 text; Fig. 14a"),
    "stress.8.asphalt": _p("stress", "vertical dynamic stress peak, 8 cm asphalt, asphalt layer",
                           1.26, "MPa", "§3.3 text; Fig. 14a"),
    "stress.8.subgrade": _p("stress", "vertical dynamic stress peak, 8 cm asphalt, subgrade",
                            1.64, "MPa", "§3.3 text; Fig. 14a"),
    "stress.16.ballast": _p("stress", "vertical dynamic stress peak, 16 cm asphalt, ballast",
                            0.24, "MPa", "§3.3 text; Fig. 14b"),
    "stress.16.asphalt": _p("stress", "vertical dynamic stress peak, 16 cm asphalt, asphalt layer",
                            0.97, "MPa", "§3.3 text; Fig. 14b"),
    "stress.16.subgrade": _p("stress", "vertical dynamic stress peak, 16 cm asphalt, subgrade",
                             1.79, "MPa", "§3.3 text; Fig. 14b"),
    "stress.24.ballast": _p("stress", "vertical dynamic stress peak, 24 cm asphalt, ballast",
                            0.12, "MPa", "§3.3 text; Fig. 14c"),
    "stress.24.asphalt": _p("stress", "vertical dynamic stress peak, 24 cm asphalt, asphalt layer",
                            0.78, "MPa", "§3.3 text; Fig. 14c"),
    "stress.24.subgrade": _p("stress", "vertical dynamic stress peak, 24 cm asphalt, subgrade",
                             1.72, "MPa", "§3.3 text; Fig. 14c"),
    "stress.reduction_8_16": _p("stress", "vertical dynamic stress reduction 8 → 16 cm (ballast)",
                                25, "%", "§3.3 text",
                                note="layer not named; ballast reproduces it, successive"),
    "stress.reduction_16_24": _p("stress", "vertical dynamic stress reduction 16 → 24 cm (ballast)",
                                 50, "%", "§3.3 text",
                                 note="layer not named; ballast reproduces it, successive"),
    # ---- Sec. 3.4, Fig. 16: train speed -------------------------------------------------------
    "speed.freq_80": _p("speed", "ballast acceleration spectrum peak frequency, 80 km/h",
                        1089, "Hz", "§3.4 text; Fig. 16a"),
    "speed.freq_120": _p("speed", "ballast acceleration spectrum peak frequency, 120 km/h",
                         2669, "Hz", "§3.4 text; Fig. 16b"),
    "speed.freq_160": _p("speed", "ballast acceleration spectrum peak frequency, 160 km/h",
                         3188, "Hz", "§3.4 text; Fig. 16c"),
    "speed.amp_80": _p("speed", "ballast acceleration amplitude peak, 80 km/h", 15.21, "g", "§3.4 text; Fig. 16a"),
    "speed.amp_120": _p("speed", "ballast acceleration amplitude peak, 120 km/h", 17.71, "g", "§3.4 text; Fig. 16b"),
    "speed.amp_160": _p("speed", "ballast acceleration amplitude peak, 160 km/h", 24.57, "g", "§3.4 text; Fig. 16c"),
    # ---- set-up numbers (inputs and model sizes) ----------------------------------------------
    "setup.specimen_diameter": _p("setup", "specimen diameter",
                                  50, "mm", "§2.1", note="ours: a plane 50 mm wide section"),
    "setup.specimen_height": _p("setup", "specimen height", 100, "mm", "§2.1"),
    "setup.test_temperature": _p("setup", "test temperature", 15, "°C", "§2.1"),
    "setup.fine_ball_diameter": _p("setup", "fine-aggregate ball size", 0.5, "mm", "§2.1",
                                   note="\"particle size ... 0.5 mm\": read as diameter"),
    "setup.n_fine_balls": _p("setup", "ball elements (fine aggregate) in the specimen", 4427, "-", "§2.1"),
    "setup.n_clump_elements": _p("setup", "clump elements (coarse aggregate) in the specimen", 912, "-", "§2.1",
                                 note="read as the disks making up the stones (README)"),
    "setup.n_sleepers": _p("setup", "sleepers in the bed model", 7, "-", "§2.2"),
    "setup.sleeper_spacing": _p("setup", "sleeper spacing", 0.67, "m", "§2.2"),
    "setup.sleeper_buried_depth": _p("setup", "sleeper buried depth", 0.185, "m", "§2.2"),
    "setup.ballast_thickness": _p("setup", "ballast layer thickness (under the sleeper)", 0.3, "m", "§2.2"),
    "setup.n_ballast_shapes": _p("setup", "irregular ballast shapes", 5, "-", "§2.2 (Figs. 7-8)"),
    "setup.n_ballast": _p("setup", "ballast particles", 8633, "-", "§2.2"),
    "setup.n_asphalt": _p("setup", "asphalt layer particles", 22425, "-", "§2.2"),
    "setup.n_subgrade": _p("setup", "subgrade particles", 7177, "-", "§2.2"),
    "setup.boundary_damping": _p("setup", "damping coefficient of the boundary walls", 0.8, "-", "§2.2"),
    "setup.push_speed": _p("setup", "sleeper push speed (resistance test)", 1, "mm/s", "§2.2"),
    "setup.sieve_22_4": _p("setup", "ballast gradation: passing 22.4 mm", 3, "%", "Table 2"),
    "setup.sieve_31_5": _p("setup", "ballast gradation: passing 31.5 mm", 25, "%", "Table 2"),
    "setup.sieve_40": _p("setup", "ballast gradation: passing 40 mm", 65, "%", "Table 2"),
    "setup.sieve_50": _p("setup", "ballast gradation: passing 50 mm", 99, "%", "Table 2"),
    "setup.sieve_60": _p("setup", "ballast gradation: passing 60 mm", 100, "%", "Table 2"),
    "setup.t3_ballast_facet_friction": _p("setup", "Table 3 ballast friction coefficient (ball-facet)",
                                          0.7, "-", "Table 3",
                                          note="the other ballast values are blank in our copy of the paper"),
    "setup.t3_asphalt_pb_kn": _p("setup", "Table 3 asphalt pb_kn (ball-ball)", 1000, "MN/m", "Table 3"),
    "setup.t3_asphalt_friction": _p("setup", "Table 3 asphalt friction coefficient (ball-ball)", 0.5, "-", "Table 3"),
    "setup.t3_asphalt_dp_nratio": _p("setup", "Table 3 asphalt normal critical damping ratio", 0.5, "-", "Table 3"),
    "setup.t3_asphalt_dp_sratio": _p("setup", "Table 3 asphalt shear critical damping ratio", 0.5, "-", "Table 3"),
    "setup.t3_asphalt_pb_ten": _p("setup", "Table 3 asphalt bond tensile strength pb_ten", 100, "MPa", "Table 3"),
    "setup.t3_asphalt_pb_coh": _p("setup", "Table 3 asphalt bond cohesion pb_coh", 500, "MPa", "Table 3"),
    "setup.contact_stress": _p("setup", "sleeper-ballast contact stress under a train", 370, "kPa", "§3.1 [18]"),
    "setup.contact_width": _p("setup", "sleeper-ballast contact width (per 1 m)", 0.32, "m", "§3.1"),
    "setup.contact_force": _p("setup", "sleeper-ballast contact force", 118.4, "kN", "§3.1"),
    "setup.eq2_F0": _p("setup", "Eq. 2 half-peak force F0", 60, "kN", "§3.1, Eq. 2"),
    "setup.eq2_peak": _p("setup", "Eq. 2 peak force 2F0", 120, "kN", "§3.1, Eq. 2 (2 × 60 kN)", note="implied by F0"),
    "setup.eq2_f": _p("setup", "Eq. 2 frequency f", 10, "Hz", "§3.1, Eq. 2"),
    "setup.eq2_cycles": _p("setup", "load cycles monitored", 3, "-", "§3.1"),
    "setup.thickness_8": _p("setup", "asphalt layer thickness studied (1)", 8, "cm", "§3.1"),
    "setup.thickness_16": _p("setup", "asphalt layer thickness studied (2)", 16, "cm", "§3.1"),
    "setup.thickness_24": _p("setup", "asphalt layer thickness studied (3)", 24, "cm", "§3.1"),
    "setup.speed_80": _p("setup", "train speed studied (1)", 80, "km/h", "§3.4"),
    "setup.speed_120": _p("setup", "train speed studied (2)", 120, "km/h", "§3.4"),
    "setup.speed_160": _p("setup", "train speed studied (3)", 160, "km/h", "§3.4"),
}


def _t(group, quantity, source, claim, direction, sequences, note=""):
    return {"group": group, "quantity": quantity, "source": source, "claim": claim, "direction": direction,
            "sequences": sequences, "note": note}


def _layers(prefix, thickness):
    return [f"{prefix}.{thickness}.{layer}" for layer in ("ballast", "asphalt", "subgrade")]


def _thick(prefix, layer):
    return [f"{prefix}.{cm}.{layer}" for cm in THICKNESSES_CM]


#: Trends the paper states; each is checked on the paper's own numbers (ids into PAPER) and on ours.
#: direction: "decreasing" / "increasing" along each sequence, or "flat" (spread <= FLAT_TOLERANCE of the mean).
TRENDS = {
    "trend.table4_A_depth": _t("velocity", "Table 4 amplitude A falls with depth (sleeper → subgrade)",
                               "§3.1; abstract", "falls", "decreasing", [[f"table4.A_{x}" for x in LAYERS]]),
    "trend.table4_f_depth": _t("velocity", "Table 4 frequency f falls with depth (sleeper → subgrade)",
                               "§3.1; abstract", "falls", "decreasing", [[f"table4.f_{x}" for x in LAYERS]]),
    "trend.velocity_depth": _t("velocity", "velocity peak attenuates with depth (ballast → asphalt → subgrade)",
                               "§3.1", "falls", "decreasing",
                               [["velocity.peak_ballast", "velocity.peak_asphalt", "velocity.peak_subgrade"]]),
    "trend.disp_depth": _t("displacement", "displacement falls from ballast to asphalt to subgrade, every thickness",
                           "§3.2", "falls", "decreasing", [_layers("disp", cm) for cm in THICKNESSES_CM]),
    "trend.disp_ballast_thickness": _t("displacement", "ballast displacement falls with asphalt thickness",
                                       "§3.2; conclusion 2", "falls", "decreasing", [_thick("disp", "ballast")]),
    "trend.disp_asphalt_thickness": _t("displacement", "asphalt-layer displacement falls with asphalt thickness",
                                       "§3.2", "falls", "decreasing", [_thick("disp", "asphalt")]),
    "trend.stress_ballast_thickness": _t("stress", "ballast stress falls with asphalt thickness", "§3.3; conclusion 2",
                                         "falls", "decreasing", [_thick("stress", "ballast")]),
    "trend.stress_asphalt_thickness": _t("stress", "asphalt-layer stress falls with asphalt thickness", "§3.3",
                                         "falls", "decreasing", [_thick("stress", "asphalt")]),
    "trend.stress_subgrade_thickness": _t("stress", "subgrade stress \"does not change much\" with thickness",
                                          "§3.3; conclusion 2", "flat", "flat", [_thick("stress", "subgrade")],
                                          note=f"flat: spread <= {100 * FLAT_TOLERANCE:g} % of the mean"),
    "trend.stress_depth": _t("stress", "stress rises from ballast to asphalt to subgrade, every thickness",
                             "Fig. 14 numbers (not stated as a trend)", "rises", "increasing",
                             [_layers("stress", cm) for cm in THICKNESSES_CM]),
    "trend.speed_frequency": _t("speed", "spectrum peak frequency rises with train speed", "§3.4; conclusion 3",
                                "rises", "increasing", [[f"speed.freq_{v}" for v in SPEEDS_KMH]]),
    "trend.speed_amplitude": _t("speed", "acceleration amplitude peak rises with train speed", "§3.4; conclusion 3",
                                "rises", "increasing", [[f"speed.amp_{v}" for v in SPEEDS_KMH]]),
}


def value(key):
    """The number the paper gives for ``key`` (a ``PAPER`` id), in the row's unit."""
    return PAPER[key]["value"]


def eq1_fit(which):
    """The paper's Eq. 1 coefficients (Q0 kN, B kN/mm, Z, C kN/mm^(1/N), N) of its ``"meas"`` (in-situ) or
    ``"sim"`` (PFC2D) fit, y in mm (Sec. 2.2)."""
    return tuple(value(k) for k in (f"resistance.Q0_{which}", f"resistance.B_{which}", "resistance.Z",
                                    f"resistance.C_{which}", "resistance.N"))


def eq1_label(which):
    """Eq. 1 as the paper prints it, with this fit's numbers (N = 4/3: y^(3/4))."""
    q0, b, z, c, n = eq1_fit(which)
    return f"Q = {q0:g} - {b:g}y + {c:g}y^(3/4)" if (z, n) == (1.0, 4.0 / 3.0) else \
        f"Q = {q0:g} - {b:g}y^{z:g} + {c:g}y^(1/{n:g})"
