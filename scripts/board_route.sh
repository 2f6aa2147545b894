#!/usr/bin/env bash
# Design step: autoroute hardware/ocellar_pcb/ocellar.kicad_pcb with Freerouting 2.4.1.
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
java_home=${JAVA_HOME:-/usr/lib/jvm/temurin-25-jdk-amd64}
java="$java_home/bin/java"
work="$here/build/freerouting"
lib="$work/lib"
mkdir -p "$work"
say() { printf 'board_route: %s\n' "$*" >&2; }

[ -x "$java" ] || { say "no Java at $java (set JAVA_HOME to a JDK >= 25)"; exit 1; }
if ! ls "$lib"/freerouting-2.4.1.jar >/dev/null 2>&1; then
    command -v mvn >/dev/null || { say "Maven (mvn) is needed once to fetch Freerouting"; exit 1; }
    cat > "$work/pom.xml" <<'POM'
<project xmlns="http://maven.apache.org/POM/4.0.0">
  <modelVersion>4.0.0</modelVersion>
  <groupId>bioflight.local</groupId><artifactId>freerouting-runtime</artifactId><version>1</version>
  <dependencies>
    <dependency><groupId>app.freerouting</groupId><artifactId>freerouting</artifactId><version>2.4.1</version></dependency>
  </dependencies>
</project>
POM
    say "fetching Freerouting 2.4.1 from Maven Central into $lib"
    (cd "$work" && mvn -q dependency:copy-dependencies -DincludeScope=runtime -DoutputDirectory="$lib")
fi

export KICAD_CONFIG_HOME="$work/kicad-config"
mkdir -p "$KICAD_CONFIG_HOME" "$work/home"
/usr/bin/python3 "$here/scripts/board_route.py" export "$work/ocellar.dsn"
rm -f "$work/ocellar.ses"
say "routing ($passes passes at most)"
(cd "$work" && HOME="$work/home" "$java" -Djava.awt.headless=true -cp "$lib/*" app.freerouting.Freerouting \
    -de "$work/ocellar.dsn" -do "$work/ocellar.ses" -mp "$passes" -mt 1 \
    --gui.enabled=false --usage_and_diagnostic_data.disable_analytics=true > "$work/freerouting.log" 2>&1) || {
    say "Freerouting failed, see $work/freerouting.log"; tail -n 20 "$work/freerouting.log" >&2; exit 1; }
[ -s "$work/ocellar.ses" ] || { say "no session file written, see $work/freerouting.log"; exit 1; }
/usr/bin/python3 "$here/scripts/board_route.py" import "$work/ocellar.ses"
