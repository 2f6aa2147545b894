"""The KiCad board: ERC/DRC/parity clean, libraries local, and the SPICE netlist it
exports is the circuit the analysis expects, computed from the schematic's values."""

import re
import shutil
from pathlib import Path

import numpy as np
import pytest

from bioflight.analysis import board
from bioflight.analysis.errors import ValueFormatError
from bioflight.analysis.kicad import KicadError, parse_sexpr, run_drc, run_erc
from bioflight.analysis.ngspice import Analysis, run_deck
from bioflight.analysis.paths import ROOT
from bioflight.models.bandpass import BandPass, characteristic_frequencies, response
from bioflight.models.diffamp import DiffAmp, gains
from bioflight.models.estimator import circuit_matrix4

PROJECT = board.PROJECT_DIR
# the chain checks' tolerances (bioflight.analysis.bandpass_checks): band-pass response
# against (3.3) over 0.1 .. 1e4 rad/s; estimator matrix entries against (3.5), absolute
DB_TOL, DEG_TOL, MATRIX_TOL = 0.05, 0.5, 2e-3
W = np.logspace(-1, 4, 101)
LIGHTS = {"fwd": "light_fwd", "aft": "light_aft", "right": "light_right", "left": "light_left"}


@pytest.fixture(scope="module")
def chain():
    return board.board_chain4()


def bench(chain, ac_on):
    """The chain with 50 uW/cm^2 on every photodiode, AC 1 on the ones in ``ac_on``."""
    lines = [chain.text] + chain.supply_lines()
    for ch, node in LIGHTS.items():
        lines.append(f"VL{ch} {node} 0 DC 50" + (" AC 1" if ch in ac_on else ""))
    return "\n".join(lines)


def ac(chain, ac_on, vectors, w=W):
    f = w / (2 * np.pi)
    points = len(w) - 1
    decades = np.log10(w[-1] / w[0])
    cmd = f"ac dec {points / decades:.6g} {f[0]:.6g} {f[-1]:.6g}"
    result = run_deck(bench(chain, ac_on), [Analysis(cmd, vectors)], name="board_ac")[0]
    return 2 * np.pi * result["frequency"], result


def bandpass_error(chain, ch="fwd"):
    w, res = ac(chain, {ch}, [f"v(bp_{ch})", f"v(pd_{ch})"])
    measured = res[f"v(bp_{ch})"] / res[f"v(pd_{ch})"]
    expected = response(BandPass.from_values(chain.values), w)
    db = 20 * np.log10(np.abs(measured) / np.abs(expected))
    deg = np.degrees(np.angle(measured / expected))
    return np.max(np.abs(db)), np.max(np.abs(deg)), w, measured


def measured_matrix(chain, w0=300.0):
    """[[p_hat/bp_j], [q_hat/bp_j]] and cm/bp_j, light on one channel at a time, at w0 rad/s."""
    m, cm = np.zeros((2, 4)), np.zeros(4)
    w = np.array([w0, w0 * 1.001])
    for j, ch in enumerate(board.CHANNELS):
        _, res = ac(chain, {ch}, ["v(p_hat)", "v(q_hat)", "v(cm)", f"v(bp_{ch})"], w)
        bp = res[f"v(bp_{ch})"][0]
        m[0, j] = (res["v(p_hat)"][0] / bp).real
        m[1, j] = (res["v(q_hat)"][0] / bp).real
        cm[j] = (res["v(cm)"][0] / bp).real
    return m, cm


def expected_matrix(values):
    roll = DiffAmp(values["RC1"], values["RC2"], values["RC3"], values["RC4"])
    pitch = DiffAmp(values["RP1"], values["RP2"], values["RP3"], values["RP4"])
    return circuit_matrix4(roll, pitch)


@pytest.fixture
def project_copy(tmp_path):
    """The project copied with the SPICE models it points to (same relative layout)."""
    dest = tmp_path / "hardware" / "ocellar_pcb"
    shutil.copytree(PROJECT, dest, ignore=shutil.ignore_patterns("*-backups", "fp-info-cache", "*.kicad_prl"))
    shutil.copytree(ROOT / "spice" / "models", tmp_path / "spice" / "models")
    return dest


def set_value(sheet, new, ref=None, role=None):
    """Change the Value of the symbol with this Reference or Role in a .kicad_sch copy."""
    text = sheet.read_text()
    starts = [m.start() for m in re.finditer(r"^\t\(symbol\n\t\t\(lib_id", text, re.MULTILINE)]
    for start in starts:
        end = text.index("\n\t)\n", start)
        block = text[start:end]
        if (ref and f'(property "Reference" "{ref}"' in block) or (role and f'(property "Role" "{role}"' in block):
            block = re.sub(r'\(property "Value" "[^"]*"', f'(property "Value" "{new}"', block, count=1)
            sheet.write_text(text[:start] + block + text[end:])
            return
    raise AssertionError(f"no symbol {ref or role} in {sheet}")


# --------------------------------------------------------------------------- KiCad checks

def test_erc_is_clean():
    erc = run_erc(PROJECT / "ocellar.kicad_sch")
    assert (erc["errors"], erc["warnings"]) == (0, 0), erc["violations"]


def test_drc_parity_and_connections_are_clean():
    drc = run_drc(PROJECT / "ocellar.kicad_pcb")
    assert (drc["violations"], drc["unconnected"], drc["parity"]) == (0, 0, 0), drc["details"]


def expand(uri):
    return (uri.replace("${KIPRJMOD}", str(PROJECT))
            .replace("${KICAD9_SYMBOL_DIR}", "/usr/share/kicad/symbols")
            .replace("${KICAD9_FOOTPRINT_DIR}", "/usr/share/kicad/footprints"))


def test_libraries_are_project_local_or_stock():
    tables = {}
    for name in ("sym-lib-table", "fp-lib-table"):
        for lib in parse_sexpr((PROJECT / name).read_text())[1:]:
            if isinstance(lib, list) and lib[0] == "lib":
                fields = {f[0]: f[1] for f in lib[1:]}
                assert fields["uri"].startswith(("${KIPRJMOD}/", "${KICAD9_")), fields
                assert Path(expand(fields["uri"])).exists(), fields
                tables[(name, fields["name"])] = Path(expand(fields["uri"]))
    used = set()
    for sheet in PROJECT.glob("*.kicad_sch"):
        used |= {("sym-lib-table", m.split(":")[0]) for m in re.findall(r'\(lib_id "([^"]+)"\)', sheet.read_text())}
    for ref, part in board.board_parts(PROJECT / "ocellar.kicad_pcb").items():
        lib, name = part["footprint"].split(":")
        assert ("fp-lib-table", lib) in tables, (ref, lib)
        assert (tables[("fp-lib-table", lib)] / f"{name}.kicad_mod").exists(), (ref, part)
    assert used <= set(tables), used - set(tables)
    # nothing in the committed project points at this machine
    for item in PROJECT.rglob("*"):
        if item.is_file() and item.suffix in (".kicad_sch", ".kicad_pcb", ".kicad_pro", ".kicad_sym",
                                              ".kicad_mod", ".lib") or item.name.endswith("-lib-table"):
            assert str(ROOT) not in item.read_text(), item


def test_every_board_part_is_in_the_spice_netlist(chain):
    on_board = {r for r, p in board.board_parts(PROJECT / "ocellar.kicad_pcb").items() if not p["board_only"]}
    in_netlist = set(board.netlist_elements(chain.text))
    assert on_board == in_netlist, (sorted(on_board - in_netlist), sorted(in_netlist - on_board))
    assert len(on_board) == 50


def test_chain_reads_values_and_nodes_from_the_schematic(chain):
    assert chain.values["RS"] == pytest.approx(1.1e3) and chain.values["RF"] == pytest.approx(20e3)
    assert chain.values["CS"] == pytest.approx(1e-6) and chain.values["CF"] == pytest.approx(0.47e-6)
    assert chain.values["RCMF"] == pytest.approx(2.49e3) and chain.values["VSUP"] == pytest.approx(5.0)
    assert chain.has_supply and chain.channels == ("fwd", "aft", "right", "left")
    assert not re.search(r"^\.(end|title)\b", chain.text, re.MULTILINE)
    for node in ("vref", "p_hat", "q_hat", "cm", "pd_fwd", "bp_left"):
        assert re.search(rf"\s{node}(\s|$)", chain.text, re.MULTILINE), node


# --------------------------------------------------------------------------- simulation of the export

def test_exported_bandpass_matches_33(chain):
    for ch in board.CHANNELS:
        db, deg, _, _ = bandpass_error(chain, ch)
        assert db < DB_TOL and deg < DEG_TOL, (ch, db, deg)


def test_exported_estimator_matches_35(chain):
    m, cm = measured_matrix(chain)
    expected = expected_matrix(chain.values)
    np.testing.assert_allclose(m, expected, atol=MATRIX_TOL)
    np.testing.assert_allclose(cm, -chain.values["RCMF"] / chain.values["RCMI"], rtol=MATRIX_TOL)


def test_editing_rf_in_a_copy_moves_wl(project_copy):
    set_value(project_copy / "bandpass.kicad_sch", "40k", role="RF")
    edited = board.board_chain4(project_copy / "ocellar.kicad_sch")
    assert edited.values["RF"] == pytest.approx(40e3)
    wl = characteristic_frequencies(BandPass.from_values(edited.values))["wL"]
    assert wl == pytest.approx(1 / (40e3 * 0.47e-6))
    db, deg, w, measured = bandpass_error(edited)
    assert db < DB_TOL and deg < DEG_TOL
    old = response(BandPass(1.1e3, 1e-6, 20e3, 0.47e-6), w)
    assert np.max(np.abs(20 * np.log10(np.abs(measured / old)))) > 3.0   # the simulation moved too


def test_editing_an_estimator_resistor_changes_the_matrix(project_copy):
    set_value(project_copy / "estimator.kicad_sch", "2k", ref="R10")    # RC2, roll feedback
    edited = board.board_chain4(project_copy / "ocellar.kicad_sch")
    assert edited.values["RC2"] == pytest.approx(2e3)
    a2, a1 = gains(DiffAmp(1e3, 2e3, 1e3, 1e3))
    assert (a2, a1) == pytest.approx((1.5, -2.0))
    m, _ = measured_matrix(edited)
    np.testing.assert_allclose(m, expected_matrix(edited.values), atol=MATRIX_TOL)
    np.testing.assert_allclose(m[0], [0, 0, 1.5, -2.0], atol=MATRIX_TOL)


def test_malformed_value_names_file_and_reference(project_copy):
    set_value(project_copy / "bandpass.kicad_sch", "1.1kk", role="RS")
    with pytest.raises(ValueFormatError) as err:
        board.board_chain4(project_copy / "ocellar.kicad_sch")
    message = str(err.value)
    assert "\n" not in message
    assert "bandpass.kicad_sch" in message and "R1" in message and "1.1kk" in message


def test_roles_that_disagree_are_named(project_copy):
    set_value(project_copy / "estimator.kicad_sch", "12k", ref="R18")   # one of the four RCMI
    with pytest.raises(ValueFormatError, match=r"RCMI disagree \(R17=10k, R18=12k, R19=10k, R20=10k\)"):
        board.board_chain4(project_copy / "ocellar.kicad_sch")


def test_missing_model_file_is_an_error(project_copy):
    shutil.rmtree(project_copy.parent.parent / "spice")
    with pytest.raises(KicadError, match="status 2"):
        board.board_chain4(project_copy / "ocellar.kicad_sch")


def test_board_summary_reports_size_layers_rules():
    summary = board.board_summary(run_checks=False)
    assert summary["layer_count"] == 2
    assert summary["width_mm"] == pytest.approx(38.0) and summary["height_mm"] == pytest.approx(38.0)
    assert summary["rules"]["min_clearance"] == pytest.approx(0.2)
    assert summary["parts_on_board"] == 50 and summary["board_only"] == ["H1", "H2", "H3", "H4"]
    assert summary["track_segments"] > 0 and summary["vias"] > 0


def test_the_chain_checks_pass_on_the_board(chain):
    """The stage-level checks of the chain issue, run unchanged on the exported netlist."""
    from bioflight.analysis import bandpass_checks, estimator_checks
    results = []
    for ch in board.CHANNELS:
        results += bandpass_checks.checks(bandpass_checks.measure_in_chain(chain, ch), prefix=f"board.bp_{ch}")[0]
    ac_data = estimator_checks.measure_chain_matrices(chain)
    results += estimator_checks.matrix_checks(chain, ac=ac_data)[0]
    failed = [(c.name, c.measured, c.expected, c.tolerance) for c in results if not c.passed]
    assert len(results) >= 36 and not failed, failed
