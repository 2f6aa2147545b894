"""The rows of E M as op-amp summing networks for the chosen arrangement (the motor pods of
``board_design``): weights from the geometry, resistors, the E96
rounding of every weight and what it does to force and torque, and a 1 % tolerance Monte Carlo.

Each output row k is v_k = sum_i w_ki (v_i - VREF) with w_k = s_k E M_k, E M in N (or N m)
per volt of ADXL335 output and s_k the output scale: full scale ``FULL_SCALE`` maps to
``OUTPUT_SWING`` volts about VREF. Each row's feedback resistor puts its largest weight's
resistor between ``R_MIN`` and twice that, chosen among the E96 values so that the rounded
resistors come closest to the weights (:func:`best_row`); inputs that would need more than
``R_MAX`` are left out. The accelerometer
outputs are taken as buffered (the 32 kOhm outputs would otherwise load into every row).
"""

from dataclasses import dataclass

import numpy as np

from bioflight.analysis.accel.board_design import ARRANGEMENTS
from bioflight.analysis.devices.benches import ADXL_LIB
from bioflight.analysis.tools.libparams import subckt_params
from bioflight.models.accel import summing
from bioflight.models.accel.array import SensorArray
from bioflight.models.accel.estimator import estimator
from bioflight.models.accel.geometry import chip_array
from bioflight.models.accel.inertia import INERTIA_2_32, MASS_KG, force_torque_matrix
from bioflight.models.accel.kinematics import G0, STATES, specific_state
from bioflight.models.accel.trajectory import hand_motion
from bioflight.models.ties import first_smallest

__all__ = ["OUTPUTS", "FULL_SCALE", "OUTPUT_SWING", "R_MIN", "R_MAX", "Row", "PROBES", "probe_states", "probe_readings",
           "row_error", "axis_names", "best_row", "NetworkDesign", "network_design"]

OUTPUTS = ("Fx", "Fy", "Fz", "tau_x", "tau_y", "tau_z")
#: Full scale of each output (N, N m): assumptions for a 1 kg quadrotor -- 1 g sideways,
#: 2 g of thrust change, and the torque of 2 N of differential thrust at 0.12 m (0.1 in yaw).
FULL_SCALE = np.array([9.8, 9.8, 19.6, 0.24, 0.24, 0.1])
#: Volts about VREF at full scale (a 3 V rail-to-rail output with 0.3 V to spare).
OUTPUT_SWING = 1.2
R_MIN = 10e3
R_MAX = 10e6
TOLERANCE = 0.01


@dataclass
class Row:
    name: str
    ideal: summing.Network
    e96: summing.Network
    weights: np.ndarray            # (n,) wanted
    realised: np.ndarray           # (n,) with the E96 values


@dataclass
class NetworkDesign:
    labels: tuple
    array: object                  # the pods' SensorArray, gains in volts per m/s^2
    volts_per_ms2: float
    em: np.ndarray                 # (6, n) N (N m) per volt
    scale: np.ndarray              # (6,) volts per N (N m)
    rows: list
    error_e96: np.ndarray          # (6,) rms error over the motion, fraction of full scale
    error_tol: np.ndarray          # (runs, 6) rms error with 1 % parts, fraction of full scale
    dropped: int                   # inputs left out (weight too small for R_MAX)


#: the states the static error is judged on: each alone, scaled to drive its output to full scale
PROBES = ("ax", "ay", "az", "pdot", "qdot", "rdot")


def probe_states(c, weights):
    """(probes, 12): each probe state alone, scaled so that the output it drives most, through the
    measurement matrix ``c`` (volts per unit state) and the wanted ``weights`` (rows, axes),
    reaches full scale."""
    xs = []
    for state in PROBES:
        x = np.zeros(c.shape[1])
        x[STATES.index(state)] = 1.0
        xs.append(x * OUTPUT_SWING / np.abs(weights @ (c @ x)).max())
    return np.array(xs)


def probe_readings(c, weights):
    """Readings (probes, axes) of the probe states and the ideal outputs (probes, rows)."""
    y = probe_states(c, weights) @ c.T
    return y, y @ weights.T


def row_error(network, y, ideal_k):
    """The static error of one row (a :class:`summing.Network`): largest over the probes, / swing."""
    return float(np.abs(y @ summing.weights_of(network) - ideal_k).max() / OUTPUT_SWING)


def best_row(w, y, ideal_k):
    """The row's network and its E96 rounding, with the feedback resistor chosen among the E96
    values that put the largest weight's resistor between R_MIN and 2 R_MIN: the one whose
    rounded resistors make the smallest static error over the probes (a weight's error alone
    says little: the torque rows cancel large weights against each other)."""
    tried = []
    for rf in R_MIN * np.abs(w).max() * summing.E96[summing.E96 < 2.0]:
        net = summing.design(w, float(summing.nearest_e96(rf)), R_MAX)
        e96 = net.rounded()
        tried.append((row_error(e96, y, ideal_k), net, e96))
    # errors equal to ties.DIGITS figures go to the smallest feedback resistor (the first tried),
    # so the choice never rests on the last bits of the sums
    _, net, e96 = tried[first_smallest([t[0] for t in tried])]
    return net, e96


def axis_names(chips):
    """Net names of the chips' axes: ``POD1_X`` ... (one per axis, chip by chip)."""
    return tuple(f"{c.name}_{a}" for c in chips for a in "XYZ")


def network_design(seed=10, runs=1000, mass=MASS_KG, inertia=INERTIA_2_32, chips=None):
    """The rows for ``chips`` (a list of :class:`board_geometry.Chip`, as read from the board),
    or for the study's nominal pods arrangement when None."""
    p = subckt_params(ADXL_LIB, "ADXL335")
    vs = 3.0
    volts = p["SENS"] * vs / G0                            # V per m/s^2
    if chips is None:
        arr = chip_array(ARRANGEMENTS["pods"], kappa=volts)
    else:
        arr = SensorArray.from_chips([c.position for c in chips], [c.rotation for c in chips], kappa=volts)
    em = force_torque_matrix(mass, inertia) @ estimator(arr.measurement_matrix(), "pods")
    scale = OUTPUT_SWING / FULL_SCALE
    rows, dropped = [], 0
    wanted = scale[:, None] * em
    y_probe, ideal = probe_readings(arr.measurement_matrix(), wanted)
    for k, name in enumerate(OUTPUTS):
        w = wanted[k]
        net, e96 = best_row(w, y_probe, ideal[:, k])
        dropped += int(np.sum(~np.isfinite(net.r_in) & (w != 0)))
        rows.append(Row(name, net, e96, w, summing.weights_of(e96)))
    # the motion: the hand-held calibration motion, as readings in volts about the 0 g level
    rng = np.random.default_rng(seed)
    s = hand_motion(rng).states(np.arange(0, 30, 0.005))
    y = arr.readings(specific_state(s.a, s.omega, s.alpha, s.g_body))
    y = y - y.mean(0)                                       # the offsets are trimmed, not estimated here
    ideal = y @ np.array([r.weights for r in rows]).T
    real = y @ np.array([r.realised for r in rows]).T
    err_e96 = np.sqrt(np.mean((real - ideal) ** 2, axis=0)) / OUTPUT_SWING
    # every run's draws at once, in the order one run after another would take them: per run and
    # row, one uniform per input resistor, then the feedback and the two balance resistors
    n = len(arr.labels)
    u = TOLERANCE * rng.uniform(-1, 1, (runs, len(rows), n + 3))
    tol = np.zeros((runs, len(rows)))
    for k, r in enumerate(rows):
        net, d = r.e96, 1 + u[:, k]
        w = summing.weights_of_many(net.r_in * d[:, :n], net.positive, net.rf * d[:, n], net.rg_p * d[:, n + 1],
                                    net.rg_n * d[:, n + 2])
        tol[:, k] = np.sqrt(np.mean((y @ w.T - ideal[:, k:k + 1]) ** 2, axis=0)) / OUTPUT_SWING
    labels = axis_names(chips) if chips is not None else arr.labels
    return NetworkDesign(labels, arr, volts, em, scale, rows, err_e96, tol, dropped)
