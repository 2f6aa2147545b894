"""The board step of the verification: ERC, DRC and parity counts from kicad-cli, the
parts of the board found in its exported netlist, and the chain checks (band-pass
(3.3)/(3.4) in every channel, estimator and end-to-end matrices) run on the netlist
exported from the schematic, with the values read from the same schematic."""

from . import bandpass_checks, estimator_checks
from .board import (DEFAULT_PCB, DEFAULT_SCHEMATIC, DRC_JSON, ERC_JSON, board_chain4, board_parts,
                    netlist_elements, read_parts)
from .checks import bound_check
from .kicad import run_drc, run_erc
from .paths import BUILD_DIR

__all__ = ["board_step"]


def _kicad_checks(summary_stage="KiCad project"):
    reports = BUILD_DIR / "ocellar_pcb"       # beside the manufacturing outputs
    erc = run_erc(DEFAULT_SCHEMATIC, reports / ERC_JSON)
    drc = run_drc(DEFAULT_PCB, reports / DRC_JSON)
    checks = [bound_check("board.erc_errors", "kicad-cli sch erc", erc["errors"], 0, "count", stage=summary_stage),
              bound_check("board.erc_warnings", "kicad-cli sch erc", erc["warnings"], 0, "count", stage=summary_stage,
                          note=f"{erc['exclusions']} excluded"),
              bound_check("board.drc_violations", "kicad-cli pcb drc", drc["violations"], 0, "count",
                          stage=summary_stage),
              bound_check("board.drc_unconnected", "kicad-cli pcb drc", drc["unconnected"], 0, "count",
                          stage=summary_stage),
              bound_check("board.schematic_parity", "kicad-cli pcb drc --schematic-parity", drc["parity"], 0,
                          "count", stage=summary_stage)]
    return checks, {"erc": erc, "drc": drc}


def board_step(v, ctx):
    """Run everything the board must show; adds checks and v.data['board']."""
    checks, data = _kicad_checks()
    chain = board_chain4()
    on_board = {ref for ref, part in board_parts(DEFAULT_PCB).items() if not part["board_only"]}
    in_netlist = set(netlist_elements(chain.text))
    missing = sorted(on_board - in_netlist)
    checks.append(bound_check("board.parts_in_netlist", "exported SPICE netlist", len(missing), 0, "parts missing",
                              stage="KiCad project", note=", ".join(missing) or f"all {len(on_board)} parts"))
    data["bandpass"] = {}
    for ch in chain.channels:
        cs, bp_data = bandpass_checks.checks(bandpass_checks.measure_in_chain(chain, ch), f"board_bandpass_{ch}")
        checks += cs
        data["bandpass"][ch] = bp_data
    cs, m_data = estimator_checks.matrix_checks(chain, None, estimator_checks.measure_chain_matrices(chain),
                                                prefix="board_estimator4")
    checks += cs
    data["estimator"] = m_data
    data["chain"] = chain
    data["parts"] = read_parts(DEFAULT_SCHEMATIC)
    v.checks += checks
    v.data["board"] = data
    ctx["board_chain"] = chain
