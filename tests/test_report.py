"""The report command writes index.html and checks.json with the agreed fields."""

import json

from bioflight.analysis.cli import main


def test_report_files(tmp_path):
    out = tmp_path / "report"
    assert main(["report", "--out", str(out), "--quiet", "--no-sensitivity", "--no-identification", "--no-characterisation", "--no-render",
                 "--mc-runs", "100"]) == 0
    record = json.loads((out / "checks.json").read_text())
    assert record["passed"] is True and record["checks"]
    for check in record["checks"]:
        assert {"name", "ref", "measured", "expected", "tolerance", "unit", "passed"} <= set(check)
        assert check["ref"]
    html = (out / "index.html").read_text()
    assert "ngspice-" in html and "KiCad" in html and "data:image/png;base64," in html
    assert "Amax" in html and "(2.23)" in html
    # the board section: its checks and the pictures kicad-cli drew, beside the report
    names = {c["name"] for c in record["checks"]}
    assert {"board.erc_errors", "board.drc_unconnected", "board_bandpass_left.max_phase_error"} <= names
    assert (out / "board-top.svg").exists() and 'src="board-top.svg"' in html
