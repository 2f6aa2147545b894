"""Missing ngspice and a netlist that does not converge: clear errors, non-zero exit."""

from pathlib import Path

import pytest

from bioflight.analysis.cli import main
from bioflight.analysis.errors import SimulationError, ToolMissingError
from bioflight.analysis.ngspice import Analysis, run_deck

NONCONVERGENT = Path(__file__).parent / "data" / "nonconvergent.cir"


def test_missing_ngspice_raises(monkeypatch):
    monkeypatch.setenv("BIOFLIGHT_NGSPICE", "/nonexistent/ngspice")
    with pytest.raises(ToolMissingError, match="ngspice not found.*make setup"):
        run_deck("* x\nR1 a 0 1k\nV1 a 0 1\n", [Analysis("op", ["v(a)"])])


def test_missing_ngspice_cli(monkeypatch, capsys):
    monkeypatch.setenv("BIOFLIGHT_NGSPICE", "/nonexistent/ngspice")
    assert main(["check", "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "ngspice not found" in err[0] and "apt-get install" in err[0]


def test_nonconvergence_quotes_ngspice():
    text = NONCONVERGENT.read_text().replace(".end", "")
    with pytest.raises(SimulationError) as err:
        run_deck(text, [Analysis("op", ["v(a)"])])
    assert "ngspice said:" in str(err.value)
    assert any("could not be simulated" in line or "Timestep too small" in line
               for line in err.value.ngspice_lines)


def test_nonconvergence_cli(capsys):
    assert main(["simulate", str(NONCONVERGENT), "v(a)"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "nonconvergent" in err[0] and "ngspice said:" in err[0]


def test_simulate_prints_a_good_netlist(tmp_path, capsys):
    deck = tmp_path / "divider.cir"
    deck.write_text("* divider\nV1 a 0 3\nR1 a b 2k\nR2 b 0 1k\n.end\n")
    assert main(["simulate", str(deck), "v(b)"]) == 0
    out = capsys.readouterr().out
    assert float(out.split()[1]) == pytest.approx(1.0, rel=1e-9)   # 3 V * 1k / 3k


def test_missing_kicad_cli(monkeypatch, capsys):
    """Without kicad-cli the schematic's values cannot be read: one line, how to install."""
    monkeypatch.setenv("BIOFLIGHT_KICAD_CLI", "/nonexistent/kicad-cli")
    assert main(["values", "--out", "/tmp/bioflight-never-written.inc"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "kicad-cli not found" in err[0] and "apt-get install" in err[0]
