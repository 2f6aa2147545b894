#!/usr/bin/python3
"""The pcbnew halves of the routing step (scripts/board_route.sh runs Freerouting between them).

    /usr/bin/python3 scripts/board_route.py export OUT.dsn   # zones off, tracks off, write Specctra DSN
    /usr/bin/python3 scripts/board_route.py import IN.ses    # read the routed session, zones back, fill, save

The ground zones are left out of the export so that Freerouting routes GND as
tracks too: every pad is then connected by copper whatever the zone fill does. The
import keeps the board's zones and refills them around the new tracks.
"""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import pcbnew  # noqa: E402

from board_layout import PCB, PROJ, fill_and_save  # noqa: E402


def strip(board):
    """Remove tracks, vias and zones (tracks first: the SWIG track list breaks after a zone removal)."""
    for t in list(board.GetTracks()):
        board.Remove(t)
    for z in list(board.Zones()):
        board.Remove(z)


def export_dsn(out):
    board = pcbnew.LoadBoard(str(PCB))
    strip(board)
    if not pcbnew.ExportSpecctraDSN(board, str(out)):
        raise SystemExit(f"could not write {out}")
    print(f"wrote {out}")


def import_ses(ses):
    board = pcbnew.LoadBoard(str(PCB))
    for t in list(board.GetTracks()):
        board.Remove(t)
    if not pcbnew.ImportSpecctraSES(board, str(ses)):
        raise SystemExit(f"could not import {ses}")
    tracks = list(board.GetTracks())
    fill_and_save(board)
    vias = sum(1 for t in tracks if t.GetClass() == "PCB_VIA")
    print(f"{PCB.relative_to(PROJ.parent.parent)}: {len(tracks) - vias} track segments, {vias} vias")


if __name__ == "__main__":
    if len(sys.argv) != 3 or sys.argv[1] not in ("export", "import"):
        raise SystemExit(__doc__)
    (export_dsn if sys.argv[1] == "export" else import_ses)(Path(sys.argv[2]).resolve())
