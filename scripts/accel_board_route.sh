#!/usr/bin/env bash
# Design step: autoroute hardware/accel_pcb/accel.kicad_pcb with Freerouting 2.4.1 on its two
# signal layers (F.Cu, B.Cu); the inner layers are planes (In1.Cu ground, In2.Cu +5V), reached
# through vias.
#
#   bash scripts/accel_board_route.sh [passes]
#
# Lay the board out first (/usr/bin/python3 scripts/accel_board_layout.py). Needs Java >= 25
# and, once, Maven (see scripts/freerouting.sh). The routed board is committed; check it with
# `make test` (DRC 0/0/0).
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
passes=${1:-40}
route_name=accel_board_route
. "$here/scripts/freerouting.sh"
/usr/bin/python3 "$here/scripts/accel_board_layout.py" export "$work/accel.dsn" 2>/dev/null
say "routing ($passes passes at most)"
freeroute "$work/accel.dsn" "$work/accel.ses" "$passes"
/usr/bin/python3 "$here/scripts/accel_board_layout.py" import "$work/accel.ses" 2>/dev/null
