#!/usr/bin/env bash
# Design step: autoroute hardware/ocellar_pcb/ocellar.kicad_pcb with Freerouting 2.4.1,
# on the top layer alone over the bottom ground plane; scripts/board_jumpers.py then
# joins what is left with the shortest bottom-layer jumpers that keep clear of the
# high-impedance nodes.
#
#   bash scripts/board_route.sh [passes]
#
# Needs Java >= 25 (JAVA_HOME, else /usr/lib/jvm/temurin-25-jdk-amd64) and Maven,
# which fetches Freerouting and its runtime libraries from Maven Central into
# build/freerouting once. The routed board is committed: neither CI nor a user of
# the board needs Java. After routing, check with `make test` (DRC 0/0/0).
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
passes=${1:-30}
. "$here/scripts/freerouting.sh"
# pass 1: top layer only, the bottom layer a ground plane
/usr/bin/python3 "$here/scripts/board_route.py" export "$work/top.dsn" --plane-only-bottom
say "pass 1: top layer only ($passes passes at most)"
freeroute "$work/top.dsn" "$work/top.ses" "$passes"
/usr/bin/python3 "$here/scripts/board_route.py" import "$work/top.ses" --lock
# then a bottom-layer jumper for each connection the top layer could not make
/usr/bin/python3 "$here/scripts/board_jumpers.py" tidy
/usr/bin/python3 "$here/scripts/board_jumpers.py"
