"""The schematic edited as a user would, in a copy of the project: the values, the
simulation and the expectations all follow, and a bad edit stops with one line that
names the file and the part."""

import numpy as np
import pytest
from kicad_edit import set_field, set_value, split_channel_sheet, symbols_by_reference

from bioflight.analysis.devices.tsl14s import photoreceptor
from bioflight.analysis.kicad.runner import KicadError
from bioflight.analysis.ocellar import bandpass_checks, estimator_checks
from bioflight.analysis.ocellar.board import board_chain4
from bioflight.analysis.ocellar.robustness import checks as robustness
from bioflight.analysis.ocellar.robustness import flicker
from bioflight.analysis.ocellar.values import CHANNELS4
from bioflight.analysis.tools.errors import ValueFormatError
from bioflight.models.ocellar.bandpass import characteristic_frequencies, response


def all_chain_checks(chain):
    """Band-pass of every channel, matrices and leaks, flicker: the checks of the report's
    board section, on an edited chain."""
    out = []
    for ch in CHANNELS4:
        out += bandpass_checks.checks(bandpass_checks.measure_in_chain(chain, ch), f"edited.{ch}")[0]
    out += estimator_checks.matrix_checks(chain, ac=estimator_checks.measure_chain_matrices(chain))[0]
    out += robustness.flicker_checks(chain)[0]
    return out


def assert_all_pass(checks):
    failed = [(c.name, c.measured, c.expected, c.tolerance) for c in checks if not c.passed]
    assert checks and not failed, failed


def _other(value, choices=((33e3, "33k"), (47e3, "47k"))):
    """A value (and its KiCad text) different from ``value``: the edit must change something."""
    return next((x, text) for x, text in choices if abs(x - value) > 1e-9 * value)


def test_bandpass_resistor_edited_on_all_channels(project_copy, board_chain):
    new, text = _other(board_chain.values["RF_FWD"])
    set_value(project_copy / "bandpass.kicad_sch", text, role="RF")
    edited = board_chain4(project_copy / "ocellar.kicad_sch")
    for ch in CHANNELS4:
        assert edited.values[f"RF_{ch.upper()}"] == pytest.approx(new)
        assert characteristic_frequencies(edited.stage(ch))["wL"] == pytest.approx(1 / (new * edited.stage(ch).cf))
    assert_all_pass(all_chain_checks(edited))
    # the simulation moved with the schematic, not only the expectation
    fwd = bandpass_checks.measure_in_chain(edited, "fwd")
    w, h = fwd.w, fwd.h
    before = response(board_chain.stage("fwd"), w)
    assert np.max(np.abs(20 * np.log10(np.abs(h / before)))) > 3.0


def test_one_channel_edited_gives_that_board_and_its_leak(project_copy, board_chain):
    """A KiCad user changes one channel by giving its sheet instance a file of its own."""
    sheet = split_channel_sheet(project_copy, "bandpass_right")
    new, text = _other(board_chain.values["RS_RIGHT"])
    set_value(sheet, text, role="RS")
    edited = board_chain4(project_copy / "ocellar.kicad_sch")
    assert edited.values["RS_RIGHT"] == pytest.approx(new)
    for ch in ("fwd", "aft", "left"):
        assert edited.stage(ch) == board_chain.stage(ch)
    checks = all_chain_checks(edited)
    assert_all_pass(checks)
    by_name = {c.name: c for c in checks}
    # the mismatch lets common-mode light into p_hat, far above the matched board's residue
    leak = by_name["estimator4.cm_into_p_leak"]
    assert leak.measured > 10 * estimator_checks.LEAK_TOL
    # and mains flicker with it: the in-phase ripple on p_hat is what each channel's own
    # band-pass predicts (right edited, left as drawn), q_hat is untouched
    fl = flicker.measure(edited)
    ripple = fl["ripple_uw"]
    for f in (100.0, 120.0):
        w = 2 * np.pi * f
        gain = lambda ch, w=w: abs(response(edited.stage(ch), w))
        sensor = photoreceptor()
        p = abs(sensor.re / (1 + 1j * f / sensor.fp)) * ripple
        # matched difference amplifier: p_hat ripple = |H_right - H_left| x (TSL14S output ripple)
        hr = response(edited.stage("right"), w)
        hl = response(edited.stage("left"), w)
        assert fl["amplitudes"][("in phase", f)]["p_hat"] == pytest.approx(abs(hr - hl) * p, rel=0.01)
        assert gain("right") != pytest.approx(gain("left"), rel=0.01)
        assert fl["amplitudes"][("in phase", f)]["q_hat"] < 1e-3 * fl["amplitudes"][("in phase", f)]["p_hat"]


def test_reference_divider_written_as_1M(project_copy):
    """1M is a megaohm in KiCad (kicad-cli exports 1Meg); the analysis must read the same.
    Both divider resistors change, so the reference stays at mid-rail."""
    symbols = symbols_by_reference(project_copy)
    refs = {s["role"]: r for r, s in symbols.items() if s["role"] in ("RREF1", "RREF2")}
    for role in ("RREF1", "RREF2"):
        set_value(project_copy / "reference_power.kicad_sch", "1M", ref=refs[role])
    edited = board_chain4(project_copy / "ocellar.kicad_sch")
    assert edited.values["RREF1"] == pytest.approx(1e6) and edited.values["RREF2"] == pytest.approx(1e6)
    assert_all_pass(all_chain_checks(edited))


def test_sim_params_on_a_valued_part_is_refused(project_copy):
    set_field(project_copy / "bandpass.kicad_sch", "Sim.Params", "r=33k", role="RF")
    with pytest.raises(ValueFormatError) as err:
        board_chain4(project_copy / "ocellar.kicad_sch")
    message = str(err.value)
    assert "\n" not in message and "bandpass.kicad_sch" in message and "Sim.Params" in message
    assert "r=33k" in message and "R2" in message


def test_malformed_value_names_file_and_reference(project_copy):
    set_value(project_copy / "bandpass.kicad_sch", "1.1kk", role="RS")
    with pytest.raises(ValueFormatError) as err:
        board_chain4(project_copy / "ocellar.kicad_sch")
    message = str(err.value)
    assert "\n" not in message and "bandpass.kicad_sch" in message and "R1" in message and "1.1kk" in message


def test_two_parts_with_one_role_are_named(project_copy):
    symbols = symbols_by_reference(project_copy)
    fwd = next(r for r, s in symbols.items() if s["role"] == "RCMI_FWD")
    aft = next(r for r, s in symbols.items() if s["role"] == "RCMI_AFT")
    set_field(project_copy / "estimator.kicad_sch", "Role", "RCMI_FWD", ref=aft)
    with pytest.raises(ValueFormatError) as err:
        board_chain4(project_copy / "ocellar.kicad_sch")
    message = str(err.value)
    assert fwd in message and aft in message and "RCMI_FWD" in message and "\n" not in message


def test_truncated_sheet_is_named_by_erc(project_copy):
    """kicad-cli exports a truncated sheet without complaint; ERC runs first and names it."""
    sheet = project_copy / "bandpass.kicad_sch"
    sheet.write_text(sheet.read_text()[:5000])
    with pytest.raises(KicadError) as err:
        board_chain4(project_copy / "ocellar.kicad_sch")
    message = str(err.value)
    assert "ERC found" in message and "bandpass.kicad_sch" in message and "\n" not in message


def test_missing_model_file_is_an_error(project_copy):
    import shutil
    shutil.rmtree(project_copy.parent.parent / "spice")
    with pytest.raises(KicadError, match="status 2"):
        board_chain4(project_copy / "ocellar.kicad_sch")


def test_board_sync_makes_parity_green_after_a_value_edit(project_copy, board_chain):
    """A value edit leaves the board's footprints behind (DRC parity reports it); the sync
    command pushes the schematic's values to them and parity is green again."""
    from bioflight.analysis.kicad.runner import run_drc, sync_board
    pcb, sch = project_copy / "ocellar.kicad_pcb", project_copy / "ocellar.kicad_sch"
    new, text = _other(board_chain.values["RF_FWD"])
    set_value(project_copy / "bandpass.kicad_sch", text, role="RF")
    before = run_drc(pcb)
    assert before["parity"] > 0, "the edit should show as a parity mismatch"
    changed = sync_board(pcb, sch)
    assert len(changed["values"]) == 4 and all(c.endswith(f"-> {text}") for c in changed["values"])
    after = run_drc(pcb)
    assert (after["violations"], after["unconnected"], after["parity"]) == (0, 0, 0), after["details"]
    assert sync_board(pcb, sch) == {"values": [], "fields": [], "nets": []}      # nothing left to do


def test_board_sync_refuses_layout_work(project_copy):
    """A symbol whose footprint changed is a layout decision: refused, board untouched."""
    from bioflight.analysis.kicad.runner import sync_board
    pcb = project_copy / "ocellar.kicad_pcb"
    before = pcb.read_bytes()
    set_field(project_copy / "bandpass.kicad_sch", "Footprint", "Resistor_SMD:R_0805_2012Metric", role="RF")
    with pytest.raises(KicadError, match=r"has footprint .*\(layout work"):
        sync_board(pcb, project_copy / "ocellar.kicad_sch")
    assert pcb.read_bytes() == before
