"""The accelerometer daughterboard (hardware/accel_pcb): its KiCad counts, the weights its
schematic holds against the ones its sensors' geometry implies, the exported netlist in ngspice
against numpy, noise, the tolerance Monte Carlo and the floor -- and every check family failing
on a broken input: an edited resistor, a moved sensor, a resistor on the wrong node, a noisier
expectation, a flat board."""

import dataclasses
import re
import shutil
import types

import numpy as np
import pytest
from check_helpers import verdicts
from kicad_edit import set_field, set_value

from bioflight.analysis.accel import board as accel_board
from bioflight.analysis.accel import board_checks, board_mc, network_checks, network_sim
from bioflight.analysis.accel.board_geometry import PROJECT, board_chip, footprint_frame, read_pcb_chips, stack_height_m
from bioflight.analysis.accel.estimator_network import OUTPUT_SWING, OUTPUTS
from bioflight.analysis.kicad.project import KicadProject
from bioflight.analysis.ocellar.board_checks import count_checks, kicad_checks, netlist_parts_check
from bioflight.analysis.tools.errors import ValueFormatError
from bioflight.analysis.tools.ngspice import run_script
from bioflight.analysis.tools.notation import format_kicad_value, parse_kicad_value
from bioflight.analysis.tools.paths import ROOT
from bioflight.models.accel.rotation import euler_to_matrix


@pytest.fixture(scope="module")
def board():
    return accel_board.read_board()


@pytest.fixture(scope="module")
def bench(board):
    return accel_board.board_bench(board)


@pytest.fixture
def accel_copy(tmp_path):
    """The daughterboard's project copied with the SPICE models it points to."""
    dest = tmp_path / "hardware" / PROJECT.label
    shutil.copytree(PROJECT.directory, dest, ignore=shutil.ignore_patterns("*-backups", "fp-info-cache", "*.kicad_prl"))
    shutil.copytree(ROOT / "spice" / "models", tmp_path / "spice" / "models")
    return KicadProject(dest, PROJECT.name)


# --- the KiCad project ------------------------------------------------------------------------

def test_erc_drc_and_parity_are_zero():
    found, _ = kicad_checks(PROJECT, "daughterboard", "accel_board")
    assert [c.name for c in found][0] == "accel_board.erc_errors"
    assert all(c.passed for c in found), [(c.name, c.measured) for c in found if not c.passed]


def test_count_checks_fail_on_any_count():
    erc = {"errors": 0, "warnings": 1, "exclusions": 0}
    drc = {"violations": 0, "unconnected": 2, "parity": 0}
    v = verdicts(count_checks(erc, drc, prefix="accel_board"))
    assert not v["accel_board.erc_warnings"] and not v["accel_board.drc_unconnected"]
    assert v["accel_board.erc_errors"] and v["accel_board.schematic_parity"]


# --- geometry and weights ---------------------------------------------------------------------

def test_footprint_frame_is_a_rotation_with_the_chip_z_up():
    for theta in (0, 90, 180, 270, 30):
        r = footprint_frame(theta)
        assert np.allclose(r @ r.T, np.eye(3)) and np.linalg.det(r) == pytest.approx(1.0)
        assert np.allclose(r[:, 2], [0, 0, -1])        # out of the top is up, body z is down
    # turned 90 deg counter-clockwise, the chip's x points up the screen: forward
    assert np.allclose(footprint_frame(90)[:, 0], [1, 0, 0])


def test_board_chip_position_is_about_the_centre_in_body_axes():
    chip = board_chip("BRD1", "U1", 100.0, 88.0, 90.0, (100.0, 100.0), -0.02)
    assert np.allclose(chip.position, [0.012, 0.0, -0.02])     # 12 mm up the screen is 12 mm forward
    chip = board_chip("BRD1", "U1", 105.0, 100.0, 0.0, (100.0, 100.0), 0.0)
    assert np.allclose(chip.position, [0.0, 0.005, 0.0])       # right on the screen is body y


def test_the_committed_board_reads_its_stack_height_and_two_chips():
    chips = read_pcb_chips(PROJECT)
    assert [c.ref for c in chips] == ["U1", "U2"]
    assert all(c.position[2] == pytest.approx(stack_height_m(PROJECT)) for c in chips)


def test_schematic_weights_are_the_geometry_within_an_e96_step(board):
    found = board_checks.weight_checks(board)
    assert len(found) == 12 and all(c.passed for c in found), [(c.name, c.measured) for c in found if not c.passed]


def test_an_edited_resistor_fails_its_row(accel_copy, board):
    ref = board.refs[("W", "tau_x", next(a for (k, r, a) in board.refs if k == "W" and r == "tau_x"))]
    old = parse_kicad_value(board.schematic.part(ref).value, ref)
    set_value(accel_copy.directory / "rows.kicad_sch", format_kicad_value(old * 1.1), ref=ref)
    v = verdicts(board_checks.weight_checks(accel_board.read_board(accel_copy)))
    assert not v["accel_board.weights.tau_x"]
    assert v["accel_board.weights.Fx"] and v["accel_board.inputs.tau_x"]


def _move_footprint(pcb, ref, dx_mm):
    text = pcb.read_text()
    start = text.index(f'(property "Reference" "{ref}"')
    head = text.rfind("\n\t(footprint ", 0, start)
    at = re.compile(r"\(at ([-\d.]+) ([-\d.]+)( [-\d.]+)?\)")
    m = at.search(text, head)
    new = f"(at {float(m.group(1)) + dx_mm:g} {m.group(2)}{m.group(3) or ''})"
    pcb.write_text(text[:m.start()] + new + text[m.end():])


def test_a_moved_sensor_fails_until_the_weights_are_rewritten(accel_copy):
    _move_footprint(accel_copy.pcb, "U1", 3.0)             # 3 mm to the right: body y
    moved = accel_board.read_board(accel_copy)
    assert moved.chips[4].position[1] == pytest.approx(read_pcb_chips(PROJECT)[0].position[1] + 0.003)
    v = verdicts(board_checks.weight_checks(moved))
    assert not all(v[f"accel_board.weights.{n}"] for n in ("tau_x", "tau_y", "tau_z"))
    try:
        changed = accel_board.write_weights(moved, accel_copy)
    except ValueFormatError as exc:                          # the move made a weight appear or vanish
        assert "accel_board_schematic.py" in str(exc)
        return
    assert changed
    rewritten = accel_board.read_board(accel_copy)
    assert all(verdicts(board_checks.weight_checks(rewritten)).values())
    some = next(iter(changed))
    part = rewritten.schematic.part(some)
    assert part.value == changed[some][1]
    assert part.fields["MPN"] == accel_board.resistor_mpn(part.value, rewritten.tolerance[some])


def test_a_resistor_moved_to_another_axis_is_refused_by_the_writer(accel_copy, board):
    (kind, row, axis), ref = next((k, r) for k, r in board.refs.items() if k[0] == "W" and k[1] == "Fz")
    other = next(a for a in board.wanted.labels if a != axis and a.endswith("_X"))
    set_field(accel_copy.directory / "rows.kicad_sch", "Role", f"W:Fz:{other}", ref=ref)
    edited = accel_board.read_board(accel_copy)
    assert not verdicts(board_checks.weight_checks(edited))["accel_board.inputs.Fz"]
    with pytest.raises(ValueFormatError, match="accel_board_schematic.py"):
        accel_board.wanted_values(edited)


def test_a_malformed_pod_field_is_one_line_naming_the_part(accel_copy):
    set_field(accel_copy.directory / "sensors.kicad_sch", "Pod.Position_mm", "84.9 x", ref="J2")
    with pytest.raises(ValueFormatError, match=r"sensors.kicad_sch: J2 field Pod.Position_mm"):
        accel_board.read_board(accel_copy)


def test_resistor_part_numbers():
    assert accel_board.resistor_mpn("4.02k", 0.01) == "RC0402FR-074K02L"
    assert accel_board.resistor_mpn("1M62", 0.001) == "RT0402BRD071M62L"
    assert accel_board.resistor_mpn("49R9", 0.01) == "RC0402FR-0749R9L"


@pytest.mark.parametrize("ohms", [4020, 10000, 1.62e6, 49.9, 499, 6650, 95300, 1e6, 1050])
def test_kicad_value_text_reads_back(ohms):
    assert parse_kicad_value(format_kicad_value(ohms), "test") == pytest.approx(ohms, rel=1e-12)


# --- the exported netlist in ngspice ----------------------------------------------------------

@pytest.fixture(scope="module")
def honest(bench):
    return network_sim.transient(bench, duration_s=0.5), network_sim.frequency_response(bench)


def test_the_board_matches_numpy_and_the_truth(bench, honest):
    tran, freq = honest
    found = network_checks.network_checks(tran, freq, bench, prefix="accel_board.network")
    found += board_checks.truth_checks(tran)
    assert all(c.passed for c in found), [(c.name, c.measured, c.expected) for c in found if not c.passed]


def test_a_resistor_on_the_wrong_node_fails_the_simulation(accel_copy, board):
    """The schematic is edited (a tau_x input moved from one summing node to the other), numpy
    keeps the committed board: the simulated board must disagree."""
    (_, _, axis), ref = next((k, r) for k, r in board.refs.items() if k[0] == "W" and k[1] == "tau_x")
    node = "TX_P" if board.rows["tau_x"].positive[board.wanted.labels.index(axis)] else "TX_N"
    other = "TX_N" if node == "TX_P" else "TX_P"
    sheet = accel_copy.directory / "rows.kicad_sch"
    text = sheet.read_text()
    # the labels follow their symbol: the first one naming the node after the part is its lower pin's
    at = text.index(f'(global_label "{node}"', text.index(f'(property "Reference" "{ref}"'))
    sheet.write_text(text[:at] + f'(global_label "{other}"' + text[at + len(f'(global_label "{node}"'):])
    drawn = accel_board.board_bench(accel_board.read_board(accel_copy), accel_copy)
    broken = network_sim.Bench(drawn.name, accel_board.board_network(board), drawn.deck, drawn.drive,
                               drawn.outputs, drawn.ref, drawn.cx)
    tran = network_sim.transient(broken, duration_s=0.5)
    v = verdicts(network_checks.network_checks(tran, network_sim.frequency_response(broken), broken, prefix="x"))
    assert not (v["x.tau_x.vs_numpy"] and v["x.pdot_to_tau_x.gain_10"])
    assert v["x.Fz.vs_numpy"]


def test_truth_checks_fail_on_a_board_of_the_wrong_sign(honest):
    """Outputs inverted (a row wired to the wrong node of its amplifier): the distance to the truth
    is no longer numpy's, the filters' lag alone."""
    tran = honest[0]
    inverted = network_sim.Transient(tran.t, -tran.spice, tran.numpy, tran.truth, tran.full_scale, tran.numpy_e96)
    v = verdicts(board_checks.truth_checks(inverted))
    assert all(not v[f"accel_board.truth.{n}"] for n in OUTPUTS), v
    assert all(not v[f"accel_board.truth.{n}.design_limit"] for n in OUTPUTS), v      # the records too


def test_truth_checks_fail_on_one_weight_one_e96_step_off(bench):
    """numpy's side of the board with the largest weight of Fx one E96 step high, SPICE the committed
    board: the difference in Fx's error against the truth exceeds the limit, the other rows keep theirs."""
    design = bench.design
    rows = list(design.rows)
    realised = rows[0].realised.copy()
    realised[int(np.argmax(np.abs(realised)))] *= 1 + accel_board.E96_STEP
    rows[0] = dataclasses.replace(rows[0], realised=realised)
    wrong = network_sim.Bench(bench.name, dataclasses.replace(design, rows=rows), bench.deck, bench.drive,
                              bench.outputs, bench.ref, bench.cx)
    v = verdicts(board_checks.truth_checks(network_sim.transient(wrong, duration_s=0.5)))
    assert not v["accel_board.truth.Fx"]
    assert all(v[f"accel_board.truth.{n}"] for n in OUTPUTS[1:])


def test_noise_matches_the_sensors_and_fails_on_a_wrong_expectation(bench):
    measured, expected = board_checks.noise_density(bench), board_checks.expected_noise(bench)
    assert all(verdicts(board_checks.noise_checks(measured, expected)).values())
    assert not any(verdicts(board_checks.noise_checks(measured, 1.05 * expected)).values())


@pytest.fixture(scope="module")
def mc12(board, bench):
    return board_mc.run(board, bench, runs=12, batches=1)


def test_monte_carlo_agrees_with_numpy_and_its_checks_can_fail(mc12):
    mc = mc12
    v = verdicts(board_checks.mc_checks(mc))
    assert all(v[f"accel_board.mc.{n}.vs_numpy"] for n in ("Fx", "tau_z"))
    assert all(v[f"accel_board.mc.{n}.p99"] for n in ("Fx", "Fy", "Fz", "tau_x", "tau_y", "tau_z"))
    off = board_mc.MonteCarlo(mc.refs, mc.values, mc.spice + 0.02, mc.numpy, mc.nominal)
    v = verdicts(board_checks.mc_checks(off))
    assert not v["accel_board.mc.Fx.p99"] and not v["accel_board.mc.Fx.vs_numpy"]


def test_monte_carlo_is_the_same_in_two_batches(board, bench, mc12):
    two = board_mc.run(board, bench, runs=12, batches=2)
    assert np.array_equal(two.values, mc12.values) and np.array_equal(two.spice, mc12.spice)
    assert np.array_equal(two.nominal, mc12.nominal)


def test_the_rest_point_start_does_not_move_the_monte_carlo(board, bench, mc12):
    """Runs started from the nominal rest point (.nodeset) against the same runs from ngspice's own
    start (gmin stepping): the start moves no output by a tenth of the Monte Carlo's tolerance."""
    rest = board_mc.rest_point(bench)
    assert rest and not any("." in n or n.startswith("acc_") or n in ("sw", "+5v") for n in rest)
    samples = mc12.values[:3]
    probes = len(board_mc.en.PROBES) + 1
    own = board_mc._parse(run_script(board_mc._deck(bench, mc12.refs, samples), "mc_own"), [0, 1, 2], probes)
    fast = board_mc._parse(run_script(board_mc._deck(bench, mc12.refs, samples, rest=rest), "mc_rest"), [0, 1, 2],
                           probes)
    worst = max(np.abs(own[k] - fast[k]).max() for k in range(3))
    assert worst < 0.1 * board_checks.MC_AGREE_FS * OUTPUT_SWING


def test_monte_carlo_refuses_too_few_runs(board, bench):
    with pytest.raises(ValueFormatError, match="at least"):
        board_mc.run(board, bench, runs=3)


def test_the_floor_beats_the_dissertation_and_a_flat_board_fails(board):
    assert all(verdicts(board_checks.floor_checks(board)).values())
    flat = [types.SimpleNamespace(name=c.name, ref=c.ref, position=np.array([c.position[0], c.position[1], -0.02]),
                                  rotation=np.eye(3)) for c in board.chips]
    v = verdicts(board_checks.floor_checks(types.SimpleNamespace(chips=flat)))
    assert not v["accel_board.rank"]


def _chips(board, scale=1.0, tilt_first_deg=0.0):
    out = [types.SimpleNamespace(name=c.name, ref=c.ref, position=np.asarray(c.position) * scale,
                                 rotation=np.asarray(c.rotation)) for c in board.chips]
    out[0].rotation = out[0].rotation @ euler_to_matrix(np.radians(tilt_first_deg), 0.0, 0.0)
    return types.SimpleNamespace(chips=out)


def test_the_floor_agreement_follows_the_numbers(board):
    """Every chip pulled to a tenth of its distance: the bound grows ten times (it scales as 1/r) and
    passes the dissertation's, so the floor FAILs and the text's claim is no longer borne out."""
    found = {c.name: c for c in board_checks.floor_checks(_chips(board, scale=0.1))}
    for state in ("pdot", "qdot", "rdot"):
        assert not found[f"accel_board.floor.{state}"].passed
        assert found[f"accel_board.floor.{state}"].agreement == "differs"
    honest = {c.name: c for c in board_checks.floor_checks(board)}
    assert all(honest[f"accel_board.floor.{s}"].agreement == "agrees" for s in ("pdot", "qdot", "rdot"))


def test_the_boards_least_squares_meets_the_bound_until_a_z_axis_tilts(board):
    """The rows are plain least squares although the z axes are twice as noisy: efficient only because
    every chip's z axis lies along body z. One pod tilted 10 deg about its x axis breaks that."""
    assert verdicts(board_checks.floor_checks(board))["accel_board.efficiency"]
    assert not verdicts(board_checks.floor_checks(_chips(board, tilt_first_deg=10.0)))["accel_board.efficiency"]


def test_a_part_missing_from_the_netlist_fails_the_parts_check(bench, board):
    text = bench.deck([])
    connectors = {p.ref for p in board.schematic.parts if p.ref.startswith("J")}
    assert netlist_parts_check("x", PROJECT.pcb, text, connectors).passed
    without = "\n".join(ln for ln in text.splitlines() if not ln.startswith("R101 "))
    found = netlist_parts_check("x", PROJECT.pcb, without, connectors)
    assert not found.passed and found.measured == 1 and "R101" in found.note
    assert not netlist_parts_check("x", PROJECT.pcb, text).passed          # the connectors are not simulated


def test_a_resistor_without_a_tolerance_is_refused():
    """The Monte Carlo must not take a resistor without a Spec tolerance as exact: one line naming it."""
    from types import SimpleNamespace

    from bioflight.analysis.accel.board import tolerances
    from bioflight.analysis.tools.errors import BioflightError

    def part(ref, tol):
        return SimpleNamespace(ref=ref, spec_tolerance=tol, where=lambda: f"rows.kicad_sch: {ref}")
    ok = SimpleNamespace(parts=[part("R1", 0.01), part("C1", None), part("U1", None)])
    assert tolerances(ok) == {"R1": 0.01}
    with pytest.raises(BioflightError, match=r"rows.kicad_sch: R7: no tolerance in its Spec field"):
        tolerances(SimpleNamespace(parts=[part("R1", 0.01), part("R7", None)]))
