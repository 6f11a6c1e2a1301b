"""Friction of the shoulder ballast on the sleeper's end faces: what a plane model cannot carry.

The plane (longitudinal-section) model represents the sleeper's base and its two
crib faces, scaled to the sleeper's length. A real sleeper also has two end
faces, normal to the plane, buried in the shoulder ballast. When the sleeper is
pushed along the track the ballast slides along those faces, and the friction
adds to the longitudinal resistance. This module is that element: a
spring-slider on the pushed sleeper, acting along the push.

Normal stress on an end face at depth d below the top of the shoulder heap:
sigma_h = K * gamma * d (K the lateral earth pressure coefficient, gamma the
ballast's unit weight). The face is the sleeper's cross-section: a trapezoid
(top width ``top_width_m``, bottom width ``bottom_width_m``, height
``height_m``) whose top stands ``height_m - buried_depth_m`` above the crib
surface, and the shoulder is heaped ``heap_m`` above the crib surface. The
normal force on one face is N = K * gamma * integral(d * w(d)) dd over the face.
The resistance of both faces, F_max = 2 * mu * N, is mobilised as
F = F_max * tanh(y / y_m): wall friction on granular fill mobilises over about a
millimetre of slip.

K is the switch (0 = off, the paper's baseline). Its physical range runs from
the at-rest value (1 - sin(phi), ~0.3 for ballast) to Rankine's passive value,
tan^2(45 deg + phi/2) (5.8 for phi = 45 deg): the switch's range, in the loop's catalogue
(analysis/catalogue.py).

Pure numpy (no yade): the resistance script and the tests both use it.
"""

import numpy as np

GRAVITY_M_S2 = 9.81
# China's ballasted main lines heap the shoulder 0.15 m above the sleeper top level (TB 10001, TB 10082).
SHOULDER_HEAP_M = 0.15
MOBILISATION_MM = 1.0


def end_face_normal_force_N(pressure_coefficient, unit_weight_N_m3, top_width_m, bottom_width_m, height_m,
                            buried_depth_m, heap_m=SHOULDER_HEAP_M):
    """Normal force (N) of the shoulder ballast on one end face of the sleeper.

    Parameters
    ----------
    pressure_coefficient : float
        Lateral earth pressure coefficient K (-).
    unit_weight_N_m3 : float
        Unit weight of the ballast, gamma (N/m^3).
    top_width_m, bottom_width_m, height_m : float
        The sleeper's trapezoidal cross-section (m).
    buried_depth_m : float
        Depth of the sleeper bottom below the crib surface (m).
    heap_m : float
        Height of the shoulder heap above the crib surface (m).
    """
    if min(unit_weight_N_m3, top_width_m, bottom_width_m, height_m, buried_depth_m) <= 0 or heap_m < 0:
        raise ValueError("unit weight and sleeper dimensions must be positive, the heap non-negative")
    if pressure_coefficient < 0:
        raise ValueError(f"pressure_coefficient must be >= 0, got {pressure_coefficient}")
    top = max(heap_m - (height_m - buried_depth_m), 0.0)  # depth of the face's buried top below the heap top
    bottom = heap_m + buried_depth_m
    # width grows linearly from the sleeper top (depth heap - exposed height) to the bottom
    d0 = heap_m - (height_m - buried_depth_m)
    slope = (bottom_width_m - top_width_m) / height_m

    def moment(d):  # integral of d * w(d) dd, w(d) = top_width + slope * (d - d0)
        a = top_width_m - slope * d0
        return a * d * d / 2 + slope * d ** 3 / 3

    return pressure_coefficient * unit_weight_N_m3 * (moment(bottom) - moment(top))


def end_face_resistance_kN(displacement_mm, pressure_coefficient, friction, unit_weight_N_m3, top_width_m,
                           bottom_width_m, height_m, buried_depth_m, heap_m=SHOULDER_HEAP_M,
                           mobilisation_mm=MOBILISATION_MM):
    """Longitudinal resistance (kN) of both end faces of the sleeper at a displacement (mm).

    F = 2 * friction * N * tanh(y / y_m), N from :func:`end_face_normal_force_N`.
    Zero when ``pressure_coefficient`` is 0. Works on scalars and arrays.
    """
    if friction < 0:
        raise ValueError(f"friction must be >= 0, got {friction}")
    normal = end_face_normal_force_N(pressure_coefficient, unit_weight_N_m3, top_width_m, bottom_width_m,
                                     height_m, buried_depth_m, heap_m)
    return 2.0 * friction * normal * mobilised_fraction(displacement_mm, mobilisation_mm) / 1e3


def mobilised_fraction(displacement_mm, mobilisation_mm=MOBILISATION_MM):
    """Fraction (0-1) of the end-face friction mobilised at a displacement (mm): tanh(y / y_m)."""
    if mobilisation_mm <= 0:
        raise ValueError(f"mobilisation_mm must be > 0, got {mobilisation_mm}")
    y = np.asarray(displacement_mm, dtype=float)
    return np.tanh(np.maximum(y, 0.0) / mobilisation_mm)
