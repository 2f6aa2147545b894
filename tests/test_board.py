"""The KiCad board: ERC/DRC/parity clean, libraries local, and the SPICE netlist it
exports is the circuit the analysis expects. Every expectation here is computed from
the schematic as it is (read from its files, or as kicad-cli exports it), never from
today's values."""

import re
from pathlib import Path

import numpy as np
import pytest
from kicad_edit import symbols_by_reference

from bioflight.analysis.kicad.pcb import board_geometry, board_parts, design_rules
from bioflight.analysis.kicad.schematic import spice_elements
from bioflight.analysis.kicad.sexpr import parse_sexpr
from bioflight.analysis.ocellar import bandpass_checks, estimator_checks
from bioflight.analysis.ocellar.board import PART_ROLES, PROJECT
from bioflight.analysis.ocellar.values import CHANNELS4, STAGE_ROLES, stage_key
from bioflight.analysis.tools.ngspice import Analysis, run_deck, vector
from bioflight.analysis.tools.notation import parse_spice_number
from bioflight.analysis.tools.paths import ROOT
from bioflight.models.ocellar.bandpass import response
from bioflight.models.ocellar.diffamp import DiffAmp
from bioflight.models.ocellar.estimator import circuit_matrix4

# the chain checks' bounds (bioflight.analysis.ocellar.bandpass_checks): band-pass response
# against (3.3) over 0.1 .. 1e4 rad/s; estimator matrix entries against (3.5), absolute
DB_TOL, DEG_TOL, MATRIX_TOL = 0.05, 0.5, 2e-3
W = np.logspace(-1, 4, 101)
LIGHTS = {"fwd": "light_fwd", "aft": "light_aft", "right": "light_right", "left": "light_left"}


def bench(chain, ac_on):
    """The chain with 50 uW/cm^2 on every photodiode, AC 1 on the ones in ``ac_on``."""
    lines = [chain.text] + chain.supply_lines()
    for ch, node in LIGHTS.items():
        lines.append(f"VL{ch} {node} 0 DC 50" + (" AC 1" if ch in ac_on else ""))
    return "\n".join(lines)


def ac(chain, ac_on, vectors, w=W):
    f = w / (2 * np.pi)
    cmd = f"ac dec {(len(w) - 1) / np.log10(w[-1] / w[0]):.6g} {f[0]:.6g} {f[-1]:.6g}"
    result = run_deck(bench(chain, ac_on), [Analysis(cmd, vectors)], name="board_ac")[0]
    return 2 * np.pi * result["frequency"], result


def bandpass_error(chain, ch):
    bp, pd = f"v({chain.node('bp_' + ch)})", f"v({chain.node('pd_' + ch)})"
    w, res = ac(chain, {ch}, [bp, pd])
    measured = vector(res, bp) / vector(res, pd)
    expected = response(chain.stage(ch), w)
    db = 20 * np.log10(np.abs(measured) / np.abs(expected))
    deg = np.degrees(np.angle(measured / expected))
    return np.max(np.abs(db)), np.max(np.abs(deg)), w, measured


def measured_matrix(chain, w0=300.0):
    """[[p_hat/bp_j], [q_hat/bp_j]] and cm/bp_j, light on one channel at a time, at w0 rad/s."""
    m, cm = np.zeros((2, 4)), np.zeros(4)
    w = np.array([w0, w0 * 1.001])
    for j, ch in enumerate(CHANNELS4):
        names = [f"v({chain.node(n)})" for n in ("p_hat", "q_hat", "cm", f"bp_{ch}")]
        _, res = ac(chain, {ch}, names, w)
        p_hat, q_hat, cm_out, bp = (vector(res, n)[0] for n in names)
        m[0, j] = (p_hat / bp).real
        m[1, j] = (q_hat / bp).real
        cm[j] = (cm_out / bp).real
    return m, cm


def expected_matrix(values):
    roll = DiffAmp(values["RC1"], values["RC2"], values["RC3"], values["RC4"])
    pitch = DiffAmp(values["RP1"], values["RP2"], values["RP3"], values["RP4"])
    return circuit_matrix4(roll, pitch)


# --------------------------------------------------------------------------- KiCad checks

def test_erc_is_clean(verification):
    """kicad-cli's ERC of the committed schematic (the run the board step of the verification made)."""
    erc = verification.data["board"]["erc"]
    assert (erc["errors"], erc["warnings"]) == (0, 0), erc["violations"]


def test_drc_parity_and_connections_are_clean(verification):
    """kicad-cli's DRC of the committed board with schematic parity (the verification's run)."""
    drc = verification.data["board"]["drc"]
    assert (drc["violations"], drc["unconnected"], drc["parity"]) == (0, 0, 0), drc["details"]


def expand(uri):
    return (uri.replace("${KIPRJMOD}", str(PROJECT.directory))
            .replace("${KICAD9_SYMBOL_DIR}", "/usr/share/kicad/symbols")
            .replace("${KICAD9_FOOTPRINT_DIR}", "/usr/share/kicad/footprints"))


def test_libraries_are_project_local_or_stock():
    tables = {}
    for name in ("sym-lib-table", "fp-lib-table"):
        for lib in parse_sexpr((PROJECT.directory / name).read_text())[1:]:
            if isinstance(lib, list) and lib[0] == "lib":
                fields = {f[0]: f[1] for f in lib[1:]}
                assert fields["uri"].startswith(("${KIPRJMOD}/", "${KICAD9_")), fields
                assert Path(expand(fields["uri"])).exists(), fields
                tables[(name, fields["name"])] = Path(expand(fields["uri"]))
    used = set()
    for sheet in PROJECT.directory.glob("*.kicad_sch"):
        used |= {("sym-lib-table", m.split(":")[0]) for m in re.findall(r'\(lib_id "([^"]+)"\)', sheet.read_text())}
    for ref, part in board_parts(PROJECT.pcb).items():
        lib, name = part["footprint"].split(":")
        assert ("fp-lib-table", lib) in tables, (ref, lib)
        assert (tables[("fp-lib-table", lib)] / f"{name}.kicad_mod").exists(), (ref, part)
    assert used <= set(tables), used - set(tables)
    # nothing in the committed project points at this machine
    for item in PROJECT.directory.rglob("*"):
        if item.is_file() and item.suffix in (".kicad_sch", ".kicad_pcb", ".kicad_pro", ".kicad_sym",
                                              ".kicad_mod", ".lib") or item.name.endswith("-lib-table"):
            assert str(ROOT) not in item.read_text(), item


def test_board_schematic_and_netlist_hold_the_same_parts(board_chain):
    """Every symbol of the schematic files (power symbols aside) is a footprint on the
    board and an element of the exported netlist, and nothing else is."""
    drawn = {ref for ref in symbols_by_reference(PROJECT.directory) if not ref.startswith("#")}
    on_board = {r for r, p in board_parts(PROJECT.pcb).items() if not p["board_only"]}
    in_netlist = set(spice_elements(board_chain.text))
    assert drawn == on_board == in_netlist, (sorted(drawn ^ on_board), sorted(on_board ^ in_netlist))


def test_each_key_comes_from_the_part_its_role_and_sheet_name(board_chain):
    """RS_RIGHT is the part with Role RS on sheet instance bandpass_right; RC2 the part
    with Role RC2; read from the schematic files, not from kicad-cli."""
    symbols = symbols_by_reference(PROJECT.directory)
    expected = {}
    for ref, s in symbols.items():
        if s["role"] in STAGE_ROLES:
            expected[stage_key(s["role"], s["sheet"].removeprefix("bandpass_"))] = ref
        elif s["role"] in PART_ROLES:
            expected[s["role"]] = ref
    assert board_chain.refs == expected


def test_values_are_the_numbers_kicad_exports(board_chain):
    """Each value the analysis uses equals the number kicad-cli wrote for that part into
    the netlist that ngspice simulates (KiCad's own reading of the Value field)."""
    elements = spice_elements(board_chain.text)
    for key, ref in board_chain.refs.items():
        assert board_chain.values[key] == pytest.approx(parse_spice_number(elements[ref].value, ref), rel=1e-12), key


def test_tolerances_are_the_bom_spec(board_chain):
    symbols = symbols_by_reference(PROJECT.directory)
    for key, ref in board_chain.refs.items():
        percent = float(re.search(r"(\d+(?:\.\d+)?)\s*%", symbols[ref]["spec"]).group(1))
        assert board_chain.values[f"TOL_{key}"] == pytest.approx(percent / 100), (key, symbols[ref]["spec"])


def test_chain_nodes_and_supply(board_chain):
    assert board_chain.has_supply and board_chain.channels == CHANNELS4
    assert not re.search(r"^\.(end|title)\b", board_chain.text, re.MULTILINE)
    for role in ("vref", "p_hat", "q_hat", "cm", "pd_fwd", "bp_left"):
        node = board_chain.nodes[role]
        assert re.search(rf"\s{re.escape(node)}(\s|$)", board_chain.text, re.MULTILINE), node
    j1 = spice_elements(board_chain.text)["J1"]
    assert board_chain.values["VSUP"] == pytest.approx(
        parse_spice_number(re.search(r"VSUP=(\S+)", j1.line).group(1), "J1"))


# --------------------------------------------------------------------------- simulation of the export

@pytest.mark.parametrize("ch", CHANNELS4)
def test_exported_bandpass_matches_33(board_chain, ch):
    db, deg, _, _ = bandpass_error(board_chain, ch)
    assert db < DB_TOL and deg < DEG_TOL, (ch, db, deg)


def test_exported_estimator_matches_35(board_chain):
    m, cm = measured_matrix(board_chain)
    np.testing.assert_allclose(m, expected_matrix(board_chain.values), atol=MATRIX_TOL)
    rcmf = board_chain.values["RCMF"]
    expected_cm = [-rcmf / board_chain.values[f"RCMI_{ch.upper()}"] for ch in CHANNELS4]
    np.testing.assert_allclose(cm, expected_cm, rtol=MATRIX_TOL)


def test_board_summary_matches_the_files():
    geometry = board_geometry(PROJECT.pcb)
    rules = design_rules(PROJECT.pro)
    pcb = PROJECT.pcb.read_text()
    assert geometry["layer_count"] == len(set(re.findall(r'\(\d+ "([FB]\.Cu|In\d+\.Cu)" signal\)', pcb)))
    assert geometry["track_segments"] == pcb.count("\n\t(segment") and geometry["vias"] == pcb.count("\n\t(via")
    assert rules["rules"]["min_clearance"] > 0


def test_the_chain_checks_pass_on_the_board(board_chain):
    """The stage-level checks, run unchanged on the exported netlist."""
    results = []
    for ch in CHANNELS4:
        results += bandpass_checks.checks(bandpass_checks.measure_in_chain(board_chain, ch), prefix=f"b.{ch}")[0]
    results += estimator_checks.matrix_checks(board_chain, ac=estimator_checks.measure_chain_matrices(board_chain))[0]
    failed = [(c.name, c.measured, c.expected, c.tolerance) for c in results if not c.passed]
    assert results and not failed, failed
