"""Check records of the accelerometer daughterboard (hardware/accel_pcb): ERC, DRC
and parity; the schematic's weights against the geometry's; the exported netlist in ngspice
against numpy's E M y and the true force and torque, in time and frequency; the output noise
as force and torque densities against the sensors' noise through the weights; the tolerance
Monte Carlo against its limit and against numpy's own run of the same values; the board's
angular-acceleration floor beside the dissertation's array."""

import math

import numpy as np

from bioflight.analysis.accel.board import E96_STEP, weight_errors
from bioflight.analysis.accel.board_design import assess, candidates
from bioflight.analysis.accel.estimator_network import OUTPUTS
from bioflight.analysis.accel.network_checks import MATCH_FS
from bioflight.analysis.accel.network_sim import axis_response
from bioflight.analysis.devices.benches import ADXL_LIB
from bioflight.analysis.tools.checks import absolute_check, bound_check, relative_check, versus_text
from bioflight.analysis.tools.libparams import subckt_params
from bioflight.analysis.tools.ngspice import Analysis, run_deck
from bioflight.models.accel.array import SensorArray
from bioflight.models.accel.estimator import crb, estimator
from bioflight.models.accel.kinematics import STATES
from bioflight.models.ties import first_largest

__all__ = ["PREFIX", "weight_checks", "truth_checks", "noise_density", "expected_noise", "noise_checks",
           "mc_checks", "floor_checks", "efficiency", "MC_AGREE_FS", "NOISE_TOL", "NOISE_HZ", "TRUTH_TOL",
           "EFFICIENCY_TOL"]

PREFIX = "accel_board"
#: ngspice's Monte Carlo error against numpy's from the same resistors: the op-amps' finite gain
#: and input currents move an output by under 1e-4 of the swing (6e-5 to 7e-5 at most on Fx, Fy,
#: Fz and tau_z, the same over 12 and 200 runs: a systematic error, not one that grows with the
#: draw). A resistor whose drawn value one side lost moves it by its deviation times its share of
#: the output, up to 1e-3 for a 0.1 % part carrying full scale and 1e-2 for a 1 % part.
MC_AGREE_FS = 5e-4
#: output noise against the sensors' noise through the weights: the op-amps' voltage noise and
#: the resistors' thermal noise (tens of nV/rtHz against hundreds of uV/rtHz) add well under 1 %
NOISE_TOL = 0.02
NOISE_HZ = 10.0
#: SPICE's error against the true force and torque, less numpy's prediction of that error (the same
#: readings through each axis' filter and the rows' realised weights), rms over the motion as a
#: fraction of full scale. What is left is the op-amps' finite gain, offsets and input currents:
#: about 1e-5 on the committed board. A single weight one E96 step (2.8 %) off moves it by 2e-4 (the
#: largest weight of Fx) to 4e-3 (of tau_x), so a limit of 1e-4 is exceeded by any wrong resistor
#: and never by the op-amps.
TRUTH_TOL = 1e-4


def weight_checks(board):
    """Every weight the schematic makes within one E96 step of the geometry's, and the same inputs."""
    out = []
    for name, (rel, missing, extra) in weight_errors(board).items():
        err = float(np.nanmax(np.abs(rel))) if np.isfinite(rel).any() else math.inf
        worst = board.wanted.labels[first_largest(np.abs(rel))] if np.isfinite(rel).any() else "-"
        out.append(bound_check(f"{PREFIX}.weights.{name}", "(2.50), (2.51)", err, E96_STEP, "relative",
                               stage="daughterboard",
                               note=f"largest |w_schematic / w_geometry - 1| (at {worst}); weights from the sensors' "
                                    "places in accel.kicad_pcb and the pods' fields, E96 values; one step of the "
                                    "series is the bound"))
        out.append(bound_check(f"{PREFIX}.inputs.{name}", "(2.50)", len(missing) + len(extra), 0, "inputs",
                               stage="daughterboard",
                               note=("missing " + ", ".join(missing) + "; " if missing else "")
                               + ("not wanted " + ", ".join(extra) if extra else "")
                               or "the schematic's inputs are the geometry's"))
    return out


def truth_checks(tran):
    """SPICE against the true force and torque. A check: SPICE's error signal against the truth is the
    error numpy predicts sample by sample (the sensors' 50 Hz poles and the realised weights), within
    TRUTH_TOL. A record: the error's rms against the design requirement of 1 % of full scale."""
    out = []
    for k, name in enumerate(OUTPUTS):
        fs = tran.full_scale[k]
        error = tran.spice[:, k] - tran.truth[:, k]
        predicted = tran.numpy_e96[:, k] - tran.truth[:, k]
        unexplained = float(np.sqrt(np.mean((error - predicted) ** 2)) / fs)
        total = float(np.sqrt(np.mean(error ** 2)) / fs)
        out.append(bound_check(f"{PREFIX}.truth.{name}", "(2.51)", unexplained, TRUTH_TOL, "of full scale",
                               stage="daughterboard",
                               note=f"rms of SPICE's error against the true m(a - g), I alpha + omega x I omega "
                                    f"({100 * total:.2g} % of full scale) less numpy's prediction of it: the same "
                                    "readings through each axis' filter and the schematic's weights"))
        out.append(bound_check(f"{PREFIX}.truth.{name}.design_limit", "(2.51)", total, MATCH_FS, "of full scale",
                               stage="daughterboard", role="record",
                               note="rms |SPICE - truth| over the flight-like motion against the design requirement of "
                                    "1 % of full scale (the sensors' 50 Hz poles make most of it)"))
    return out


def noise_density(bench, hz=NOISE_HZ):
    """Output noise density of each row at ``hz``, in N (N m) per sqrt(Hz), by ngspice's .noise."""
    drives = [f"Vacc_{c}{n} {bench.drive(c, n)} 0 DC 0" for c in range(len(bench.design.labels) // 3)
              for n in "xyz"]
    # each noise analysis makes two plots (spectrum, integrated): the k-th spectrum is noise<2k+1>
    analyses = [Analysis(f"noise v({o},{bench.ref}) VSUP lin 1 {hz:g} {hz:g}", ["onoise_spectrum"],
                         plot=f"noise{2 * k + 1}") for k, o in enumerate(bench.outputs)]
    res = run_deck(bench.deck(drives), analyses, name="accel_board_noise")
    volts = np.array([float(np.abs(np.asarray(r["onoise_spectrum"]))[0]) for r in res])
    return volts / bench.design.scale


def expected_noise(bench, hz=NOISE_HZ):
    """The same by numpy: each axis' noise density (the model's ENXY, ENZ) through its filter and its
    realised weight, added in power."""
    p = subckt_params(ADXL_LIB, "ADXL335")
    design = bench.design
    n = len(design.labels)
    en = np.where(np.arange(n) % 3 == 2, p["ENZ"], p["ENXY"])
    h = np.abs(axis_response(bench.cx, 2 * np.pi * hz))
    real = np.array([r.realised for r in design.rows])
    return np.sqrt(((real * (en * h)[None, :]) ** 2).sum(axis=1)) / design.scale


def noise_checks(measured, expected, hz=NOISE_HZ):
    units = ["N/rtHz"] * 3 + ["N m/rtHz"] * 3
    return [relative_check(f"{PREFIX}.noise.{name}", "(2.50)", measured[k], expected[k], NOISE_TOL, units[k],
                           stage="daughterboard",
                           note=f"output noise density at {hz:g} Hz (ngspice .noise on the exported netlist) over "
                                "the ADXL335 noise through each axis' filter and weight")
            for k, name in enumerate(OUTPUTS)]


def mc_checks(mc):
    """The Monte Carlo's 99th percentile within 1 % of full scale, and ngspice's runs against numpy's."""
    out = []
    p99 = np.percentile(mc.spice, 99, axis=0)
    agree = np.abs(mc.spice - mc.numpy).max(axis=0)
    for k, name in enumerate(OUTPUTS):
        out.append(bound_check(f"{PREFIX}.mc.{name}.p99", "(2.51)", p99[k], MATCH_FS, "of full scale",
                               stage="daughterboard", role="record",
                               note=f"{len(mc.spice)} runs in ngspice, every resistor within its Spec "
                                    "tolerance; largest static error over the probe states"))
        out.append(absolute_check(f"{PREFIX}.mc.{name}.vs_numpy", "(2.51)", agree[k], 0.0, MC_AGREE_FS,
                                  "of full scale", stage="daughterboard",
                                  note="largest |ngspice - numpy| over the runs, numpy's from the same drawn values "
                                       "through the general summing formula"))
    return out


#: The board's least squares against the bound: the two routes (pinv(C) through its sandwich
#: formula, and the inverse of the information matrix) differ by rounding, some 1e-15, where the
#: geometry makes least squares efficient; one pod turned 10 deg about its x axis (its z axis off
#: the body's z) puts least squares 0.14 % above the bound (at ay).
EFFICIENCY_TOL = 1e-9


def efficiency(array, noise):
    """Per state: the sd of the estimator the board realises, plain least squares M = pinv(C) of
    (2.50), by its sandwich formula sqrt diag(M S M^T), over the Cramer-Rao bound's sd."""
    c = array.measurement_matrix()
    m = estimator(c, "board")
    return np.sqrt(np.diag((m * np.asarray(noise) ** 2) @ m.T) / np.diag(crb(c, noise, "board")))


def floor_checks(board, design_candidates=None):
    """The board's angular-acceleration floor (the bound with ADXL335 noise, its own geometry) beside
    the dissertation's arm-distributed ADXL345s, and whether the board's least squares meets that bound."""
    cands = {c.name: c for c in (design_candidates or candidates())}
    chips = board.chips
    array = SensorArray.from_chips([c.position for c in chips], [c.rotation for c in chips], 1.0)
    mine = assess("board", array)
    diss = cands["dissertation"].sd
    out = [bound_check(f"{PREFIX}.rank", "(2.30)", 12 - mine.rank, 0, "states unseen", stage="daughterboard",
                       note="rank of the board's measurement matrix as laid out: "
                            + (", ".join(mine.unseen) if mine.unseen else "all twelve states seen"))]
    for state in ("pdot", "qdot", "rdot"):
        sd = mine.sd[state]
        # the text's claim holds when the board sees the state at least as well as the arm array does
        seen = math.isfinite(sd) and sd <= diss[state]
        out.append(bound_check(f"{PREFIX}.floor.{state}", "(2.50)", sd, diss[state], "rad/s^2",
                               stage="daughterboard",
                               **versus_text("the accelerometers on the arms estimate angular acceleration",
                                             agreement="agrees" if seen else "differs"),
                               note=f"the bound's sd of {state} for the board as laid out (ADXL335, 50 Hz) against "
                                    f"the dissertation's array's {diss[state]:.2f} rad/s^2"))
    if mine.rank == 12:
        ratio = efficiency(array, mine.noise)
        worst = first_largest(ratio)
        out.append(bound_check(f"{PREFIX}.efficiency", "(2.50)", float(ratio[worst] - 1), EFFICIENCY_TOL, "relative",
                               stage="daughterboard",
                               note=f"the board's rows realise plain least squares E pinv(C), not the weighted "
                                    f"estimator, though its ADXL335s' z axes are twice as noisy; its sd over the "
                                    f"bound's, less 1, at the worst state ({STATES[worst]}): every chip's z axis "
                                    "along body z keeps C's column space invariant under the noise covariance, "
                                    "where least squares is efficient"))
    return out

