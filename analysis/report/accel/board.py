"""The report's section on the accelerometer daughterboard (hardware/accel_pcb): the board, its
geometry and rows as read from its files, the exported netlist in ngspice, noise, tolerances
and the delay beside the digital estimator's. Takes the :class:`analysis.accel.board_study.BoardResults`."""

import math
from pathlib import Path

import numpy as np

from bioflight.analysis.accel import plots
from bioflight.analysis.accel.board import E96_STEP, ROW_NET, weight_errors
from bioflight.analysis.accel.board_checks import TRUTH_TOL
from bioflight.analysis.accel.board_mc import mismatch_p99
from bioflight.analysis.accel.estimator_network import FULL_SCALE, OUTPUT_SWING, OUTPUTS, R_MAX
from bioflight.analysis.accel.network_checks import DIGITAL_DELAY_S
from bioflight.analysis.accel.network_sim import FLIGHT_MOTION, VS_OPAMP
from bioflight.analysis.report.html import (
    board_facts_table,
    checks_table,
    esc,
    figure_html,
    fmt,
    image_html,
    output_images_html,
)
from bioflight.models.accel.rotation import matrix_to_euler

__all__ = ["board_section"]

_UNITS = ("N", "N", "N", "N m", "N m", "N m")


def _pick(checks, prefix):
    return [c for c in checks if c.name.startswith(prefix)]


def _pictures(files):
    out = [output_images_html(files, (
        ("render_iso_png", "3D render (kicad-cli pcb render)", "3D render (kicad-cli pcb render): the two on-board "
         "ADXL335s, the op-amps and the connectors to the flight controller and the four pods."),
        ("board_svg", "top: the sensors, op-amps, connectors", "Top: the sensors, op-amps and connectors; the "
         "geometry table below is read from these footprints' positions."),
        ("board_svg_bottom", "bottom (mirrored): the summing resistors", "Bottom (mirrored): the summing "
         "resistors of the rows, whose values the weights table compares with the geometry's.")))]
    sheets = sorted(Path(files["schematic_svg"]).glob("*.svg")) if "schematic_svg" in files else []
    for sheet in sheets:
        out.append(image_html(sheet, f"schematic {sheet.stem}", f"schematic sheet {sheet.stem}"))
    return "".join(out)


def _geometry_table(board):
    rows = []
    for chip in board.chips:
        roll, pitch, yaw = np.degrees(matrix_to_euler(chip.rotation))
        where = "PCB footprint" if chip.ref.startswith("U") else "connector fields Pod.*"
        rows.append(f"<tr><td class=l>{esc(chip.name)}</td><td class=l>{esc(chip.ref)}</td><td class=l>{where}</td>"
                    + "".join(f"<td>{1000 * v:.1f}</td>" for v in chip.position)
                    + "".join(f"<td>{v:.0f}</td>" for v in (roll, pitch, yaw)) + "</tr>")
    return ("<table><tr><th class=l>chip</th><th class=l>part</th><th class=l>read from</th><th>x mm</th>"
            "<th>y mm</th><th>z mm</th><th>roll</th><th>pitch</th><th>yaw</th></tr>" + "".join(rows) + "</table>")


def _rows_table(board, mc):
    errs = weight_errors(board)
    p50, p99 = np.percentile(mc.spice, [50, 99], axis=0)
    rows = []
    for k, name in enumerate(OUTPUTS):
        net = board.rows[name]
        rel = errs[name][0]
        refs = [ref for (kind, row, _), ref in board.refs.items() if row == name]
        tols = sorted({board.tolerance.get(r, float("nan")) for r in refs})
        rows.append(f"<tr><td class=l>{esc(name)}</td><td class=l>{ROW_NET[name]}</td><td>{fmt(FULL_SCALE[k], 3)} "
                    f"{_UNITS[k]}</td><td>{fmt(net.rf, 3)}</td><td>{int(np.isfinite(net.r_in).sum())}</td>"
                    f"<td class=l>{esc(', '.join(f'{100 * t:g} %' for t in tols))}</td>"
                    f"<td>{100 * float(np.nanmax(np.abs(rel))):.2f} %</td>"
                    f"<td>{100 * mc.nominal[k]:.3f} %</td><td>{100 * p50[k]:.3f} %</td><td>{100 * p99[k]:.3f} %</td>"
                    "</tr>")
    return ("<table><tr><th class=l>row</th><th class=l>net</th><th>full scale</th><th>Rf (ohm)</th><th>inputs</th>"
            "<th class=l>resistors</th><th>worst weight vs geometry</th><th>static error, nominal</th>"
            "<th>Monte Carlo median</th><th>99th percentile</th></tr>" + "".join(rows) + "</table>")


def _noise_table(measured, expected):
    rows = "".join(f"<tr><td class=l>{esc(n)}</td><td>{fmt(m, 3)}</td><td>{fmt(e, 3)}</td><td class=l>{u}/rtHz</td>"
                   f"<td>{fmt(m * math.sqrt(50 * math.pi / 2), 3)}</td><td>{100 * m * math.sqrt(50 * math.pi / 2) / fs:.3f} %"
                   "</td></tr>" for n, m, e, u, fs in zip(OUTPUTS, measured, expected, _UNITS, FULL_SCALE))
    return ("<table><tr><th class=l>output</th><th>ngspice</th><th>numpy</th><th class=l>unit</th>"
            "<th>rms in the 50 Hz band</th><th>of full scale</th></tr>" + rows + "</table>")


def board_section(res, summary, files):
    b = res.board
    lag = -float(res.frequency["pdot"][2][1])
    dig = [math.degrees(100.0 * d) for d in DIGITAL_DELAY_S]
    mism = mismatch_p99(b.wanted)
    return f"""<p>The analog static estimator of ch. 1.3, built: <code>hardware/accel_pcb</code>, a KiCad 9 project
beside the ocellar board (schematic sheets sensors, buffers, rows, power; the project library holds the ADXL335, the
ISL28208 and the MCP1700 with their Sim fields). Four ADXL335 pods on the arms (each a chip and its supply capacitor on a
JST-SH cable) and two ADXL335s on the board feed 18 followers; six mixed-sign summing amplifiers form F and tau about
VREF = +3V0/2, {OUTPUT_SWING:g} V at full scale, on J1 with +5V and ground. Everything below is computed from the files:
the on-board chips' places and rotations from <code>accel.kicad_pcb</code>, the pods' from the connectors'
<code>Pod.*</code> fields, the resistors from the schematic's values, the netlist exported by kicad-cli on every run
(and checked against the schematic part by part). <code>bioflight accel board-weights --write</code> rewrites the
resistor values after a sensor moves; <code>scripts/accel_board_schematic.py</code> redraws the rows when a weight
appears or disappears (inputs needing more than {fmt(R_MAX)} ohm are left out).</p>
{board_facts_table(summary)}
{_pictures(files)}
{checks_table(_pick(res.checks, "accel_board.erc") + _pick(res.checks, "accel_board.drc")
              + _pick(res.checks, "accel_board.schematic") + _pick(res.checks, "accel_board.parts"))}
<h3>The geometry as laid out, and the weights it implies</h3>
{_geometry_table(b)}
<p>Each weight the schematic's resistors make (the general summing formula, not the design's) against the weight the
geometry asks for: the bound is one step of the E96 series ({100 * E96_STEP:.2f} %, its widest). The rows that need
them use 0.1 % resistors: with 1 % parts their 99th-percentile static error would pass 1 % of full scale.</p>
{_rows_table(b, res.mc)}
{checks_table(_pick(res.checks, "accel_board.weights") + _pick(res.checks, "accel_board.inputs"))}
<h3>The exported netlist in ngspice</h3>
<p>The bench adds +5V on J1 (excluded from simulation with the pod connectors), an ADXL335 model at the far end of each
pod cable, and drives every chip with its specific force along its own axes (g, gravity included) from a flight-like
motion ({esc(', '.join(f'{k} {v:g}' for k, v in FLIGHT_MOTION.items()))}; the dissertation's flight records are not
available) as PWL sources, and one state at a time as AC sources. numpy's E M y takes the same readings through each
axis' own filter (32 kOhm with the schematic's CX, the internal pole); the truth is m (a - g) and I alpha +
omega x I omega. Op-amps on {VS_OPAMP:g} V. SPICE's error against the truth (most of it the sensors' 50 Hz poles) is
checked sample by sample against numpy's prediction of it with the schematic's weights, to
{TRUTH_TOL:.0e} of full scale (one resistor one E96 step off exceeds that); the design requirement of 1 % of full
scale is stated as a record.</p>
{figure_html(plots.network_figure(res.transient, OUTPUTS), "daughterboard in ngspice",
             "Fz, tau_x and tau_z of the board's exported netlist in ngspice should lie on numpy's E M y of the same "
             "readings; their gap to the truth is mostly the sensors' 50 Hz poles, which numpy predicts too.",
             checks=_pick(res.checks, "accel_board.network") + _pick(res.checks, "accel_board.truth"))}
{checks_table(_pick(res.checks, "accel_board.network") + _pick(res.checks, "accel_board.truth"))}
<h3>Delay: the analog estimator beside the digital one</h3>
<p>Phase lag of tau_x at 100 rad/s: <b>{lag:.1f} deg</b> on the board (almost all of it the sensors' 50 Hz poles),
against {dig[0]:.0f}-{dig[1]:.0f} deg for the digital estimator of ch. 4.2.2.2 (2 ms per estimate plus one
12-20 ms loop period). At 10 rad/s: {-float(res.frequency['pdot'][2][0]):.2f} deg against
{dig[0] / 10:.0f}-{dig[1] / 10:.0f} deg.</p>
<h3>Noise as force and torque</h3>
<p>ngspice's .noise on the exported netlist at 10 Hz, divided by each row's output scale, against numpy's sum in power
of the ADXL335 noise through each axis' filter and weight; the op-amps and resistors add well under 1 %.</p>
{_noise_table(*res.noise)}
{checks_table(_pick(res.checks, "accel_board.noise"))}
<h3>Tolerances: {len(res.mc.spice)} boards in ngspice</h3>
<p>Every resistor of the rows and the reference divider drawn within its Spec tolerance (N(0, tol/3) clipped at tol),
<code>alter</code>ed in one ngspice run; each board's static error is the largest over rest and six probe states (each
state alone, scaled to drive its output to full scale) of |estimate - E M y|, as a fraction of full scale. numpy
repeats every run from the same drawn values.</p>
{checks_table(_pick(res.checks, "accel_board.mc"))}
<p><b>Not covered by the resistors: the sensors' own gains.</b> The ADXL335's sensitivity is 270-330 mV/g; drawn
within +-10 % per axis (N(0, 3.3 %) clipped), the same probes give a 99th-percentile error of
{', '.join(f'{n} {100 * e:.1f} %' for n, e in zip(OUTPUTS, mism))} of full scale: a per-board calibration (ch. 3.3's,
then a gain trim per axis, or weights recomputed from the calibrated gains) has to come before the resistors' 0.1 %
matters.</p>
<h3>The angular-acceleration floor</h3>
<p>The floor is the Cramer-Rao bound of the board as laid out, with the ADXL335 model's noise (z twice x and y). The
rows realise plain least squares, E pinv(C), not the weighted estimator that meets the bound for any geometry; on
this board the two coincide, because every chip's z axis lies along body z, so the readings' noise covariance leaves
the column space of C unchanged (Kruskal's condition). The efficiency check compares the rows' sd, by least squares' sandwich formula, with the bound's.</p>
{checks_table(_pick(res.checks, "accel_board.rank") + _pick(res.checks, "accel_board.floor")
              + _pick(res.checks, "accel_board.efficiency"))}"""
