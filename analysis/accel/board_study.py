"""The daughterboard's part of the verification, in one call: the KiCad project's counts, the
weights against the geometry, the exported netlist in ngspice (time, frequency, noise, the
tolerance Monte Carlo) and the angular-acceleration floor."""

from dataclasses import dataclass

from bioflight.analysis.accel import board_checks, board_mc, network_checks, network_sim
from bioflight.analysis.accel.board import PROJECT, board_bench, read_board
from bioflight.analysis.ocellar.board_checks import kicad_checks, netlist_parts_check

__all__ = ["BoardResults", "board_study"]


@dataclass
class BoardResults:
    board: object              # board.BoardDesign
    bench: object              # network_sim.Bench on the exported netlist
    kicad: dict                # ERC and DRC counts
    transient: object
    frequency: dict
    noise: tuple               # (measured, expected) densities per output
    mc: object                 # board_mc.MonteCarlo
    checks: list


def _netlist_check(bench, board):
    excluded = {p.ref for p in board.schematic.parts if p.ref.startswith("J")}      # connectors: not simulated
    return netlist_parts_check("accel_board.parts_in_netlist", PROJECT.pcb, bench.deck([]), excluded,
                               stage="daughterboard")


def board_study(timed, quick=False):
    """``timed(label, fn)`` runs and times each step (the accelerometer study's helper)."""
    board = timed("daughterboard: geometry and schematic", read_board)
    bench = timed("daughterboard: SPICE export", lambda: board_bench(board))
    kicad, counts = timed("daughterboard: ERC and DRC", lambda: kicad_checks(PROJECT, "daughterboard", "accel_board"))
    tran = timed("daughterboard in ngspice, time domain",
                 lambda: network_sim.transient(bench, duration_s=0.8 if quick else 2.0))
    freq = timed("daughterboard in ngspice, frequency domain", lambda: network_sim.frequency_response(bench))
    noise = timed("daughterboard in ngspice, noise",
                  lambda: (board_checks.noise_density(bench), board_checks.expected_noise(bench)))
    mc = timed("daughterboard tolerance Monte Carlo (ngspice batches)",
               lambda: board_mc.run(board, bench, runs=100 if quick else 1000))
    found = (kicad + [_netlist_check(bench, board)] + board_checks.weight_checks(board)
             + network_checks.network_checks(tran, freq, bench, prefix="accel_board.network", stage="daughterboard")
             + board_checks.truth_checks(tran) + board_checks.noise_checks(*noise) + board_checks.mc_checks(mc)
             + board_checks.floor_checks(board))
    return BoardResults(board, bench, counts, tran, freq, noise, mc, found)
