"""The rows of E M as op-amp summing networks for the chosen arrangement (the motor pods of
``board_design``; issue 10, items 2 and 6): weights from the geometry, resistors, the E96
rounding of every weight and what it does to force and torque, and a 1 % tolerance Monte Carlo.

Each output row k is v_k = sum_i w_ki (v_i - VREF) with w_k = s_k E M_k, E M in N (or N m)
per volt of ADXL335 output and s_k the output scale: full scale ``FULL_SCALE`` maps to
``OUTPUT_SWING`` volts about VREF. Each row's feedback resistor puts its largest weight's
resistor at ``R_MIN``; inputs that would need more than ``R_MAX`` are left out. The accelerometer
outputs are taken as buffered (the 32 kOhm outputs would otherwise load into every row).
"""

from dataclasses import dataclass

import numpy as np

from bioflight.analysis.accel.board_design import ARRANGEMENTS
from bioflight.analysis.devices.benches import ADXL_LIB
from bioflight.analysis.tools.libparams import subckt_params
from bioflight.models.accel import summing
from bioflight.models.accel.estimator import estimator
from bioflight.models.accel.geometry import chip_array
from bioflight.models.accel.inertia import INERTIA_2_32, MASS_KG, force_torque_matrix
from bioflight.models.accel.kinematics import G0, specific_state
from bioflight.models.accel.trajectory import hand_motion

__all__ = ["OUTPUTS", "FULL_SCALE", "OUTPUT_SWING", "R_MIN", "R_MAX", "Row", "NetworkDesign", "network_design"]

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


def network_design(seed=10, runs=1000, mass=MASS_KG, inertia=INERTIA_2_32):
    p = subckt_params(ADXL_LIB, "ADXL335")
    vs = 3.0
    volts = p["SENS"] * vs / G0                            # V per m/s^2
    arr = chip_array(ARRANGEMENTS["pods"], kappa=volts)
    em = force_torque_matrix(mass, inertia) @ estimator(arr.measurement_matrix(), "pods")
    scale = OUTPUT_SWING / FULL_SCALE
    rows, dropped = [], 0
    for k, name in enumerate(OUTPUTS):
        w = scale[k] * em[k]
        rf = R_MIN * np.abs(w).max()
        net = summing.design(w, rf, R_MAX)
        dropped += int(np.sum(~np.isfinite(net.r_in) & (w != 0)))
        e96 = net.rounded()
        rows.append(Row(name, net, e96, w, summing.weights_of(e96)))
    # the motion: the hand-held calibration motion, as readings in volts about the 0 g level
    rng = np.random.default_rng(seed)
    s = hand_motion(rng).states(np.arange(0, 30, 0.005))
    y = arr.readings(specific_state(s.a, s.omega, s.alpha, s.g_body))
    y = y - y.mean(0)                                       # the offsets are trimmed, not estimated here
    ideal = y @ np.array([r.weights for r in rows]).T
    real = y @ np.array([r.realised for r in rows]).T
    err_e96 = np.sqrt(np.mean((real - ideal) ** 2, axis=0)) / OUTPUT_SWING
    tol = np.zeros((runs, len(rows)))
    for run in range(runs):
        for k, r in enumerate(rows):
            def jitter(x):
                return x * (1 + TOLERANCE * rng.uniform(-1, 1, np.shape(x)))
            net = summing.Network(jitter(r.e96.r_in), r.e96.positive, float(jitter(r.e96.rf)),
                                  float(jitter(r.e96.rg_p)), float(jitter(r.e96.rg_n)))
            tol[run, k] = np.sqrt(np.mean((y @ summing.weights_of(net) - ideal[:, k]) ** 2)) / OUTPUT_SWING
    return NetworkDesign(arr.labels, arr, volts, em, scale, rows, err_e96, tol, dropped)
