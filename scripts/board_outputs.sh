#!/usr/bin/env bash
# Manufacturing and documentation outputs of both boards, in one command:
#
#   bash scripts/board_outputs.sh [OCELLAR_DIR [ACCEL_DIR]]   (default build/ocellar_pcb, build/accel_pcb)
#
# Gerbers + Excellon drill (+ a zip to upload), BOM (CSV), pick-and-place (CSV),
# schematic PDF and SVGs, board SVGs, 3D renders (PNG), ERC and DRC reports (JSON).
# Needs KiCad 9 (kicad-cli) and the project's virtual environment (`make setup`).
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
py="$here/.venv/bin/python"
[ -x "$py" ] || { echo "board_outputs: no $py; run \`make setup\` first" >&2; exit 1; }
"$py" -m bioflight.analysis.cli board-outputs --board ocellar --out "${1:-$here/build/ocellar_pcb}"
exec "$py" -m bioflight.analysis.cli board-outputs --board accel --out "${2:-$here/build/accel_pcb}"
