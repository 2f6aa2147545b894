"""The board's outputs are defined in its KiCad jobset, and the BOM can be ordered from."""

import pytest

from bioflight.analysis.kicad.outputs import jobset_jobs
from bioflight.analysis.kicad.pcb import board_parts
from bioflight.analysis.ocellar.board import PROJECT


@pytest.fixture(scope="module")
def jobs():
    return {j["type"]: j for j in jobset_jobs(PROJECT)} | {"_all": jobset_jobs(PROJECT)}


def test_the_jobset_separates_plated_and_non_plated_holes(jobs):
    drills = [j for j in jobs["_all"] if j["type"] == "pcb_export_drill"]
    assert drills and all(j["settings"]["excellon.combine_pth_npth"] is False for j in drills)


def test_the_jobset_bom_carries_manufacturer_and_part_number(jobs):
    fields = jobs["sch_export_bom"]["settings"]["fields_ordered"]
    assert {"Reference", "Value", "Footprint", "Spec", "Manufacturer", "MPN"} <= set(fields)


def test_the_jobset_draws_the_assembly_from_the_fab_layer(jobs):
    pdfs = [j for j in jobs["_all"] if j["type"] == "pcb_export_pdf"]
    assert any("F.Fab" in j["settings"]["layers"] for j in pdfs)


@pytest.mark.parametrize("kind", ["pcb_export_gerbers", "pcb_export_pos", "sch_export_plot_pdf", "pcb_render",
                                  "sch_erc", "pcb_drc"])
def test_the_jobset_makes_every_other_output(jobs, kind):
    assert kind in jobs


def test_every_part_on_the_board_has_an_orderable_line(verification):
    """Every footprint's symbol (read by the verification's board step from kicad-cli's
    netlist of the committed schematic) has a manufacturer, a part number and a spec."""
    on_board = {ref for ref, p in board_parts(PROJECT.pcb).items() if not p["board_only"]}
    parts = {p.ref: p for p in verification.data["board"]["parts"]}
    missing = sorted(ref for ref in on_board
                     if not all(parts[ref].fields.get(name, "").strip() for name in ("MPN", "Manufacturer", "Spec")))
    assert missing == []
