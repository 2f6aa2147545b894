# Freerouting 2.4.1 for the boards' routing scripts (sourced by board_route.sh and
# accel_board_route.sh): sets $work and defines say() and freeroute DSN SES PASSES.
# Needs Java >= 25 (JAVA_HOME, else /usr/lib/jvm/temurin-25-jdk-amd64) and, once, Maven,
# which fetches Freerouting and its runtime libraries from Maven Central into build/freerouting.
here=${here:?set here to the repository root before sourcing}
route_name=${route_name:-board_route}
java_home=${JAVA_HOME:-/usr/lib/jvm/temurin-25-jdk-amd64}
java="$java_home/bin/java"
work="$here/build/freerouting"
lib="$work/lib"
mkdir -p "$work"
say() { printf '%s: %s\n' "$route_name" "$*" >&2; }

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
freeroute() {  # DSN SES PASSES
    rm -f "$2"
    (cd "$work" && HOME="$work/home" "$java" -Djava.awt.headless=true -cp "$lib/*" app.freerouting.Freerouting \
        -de "$1" -do "$2" -mp "$3" -mt 1 \
        --gui.enabled=false --usage_and_diagnostic_data.disable_analytics=true > "$work/freerouting.log" 2>&1) || {
        say "Freerouting failed, see $work/freerouting.log"; tail -n 20 "$work/freerouting.log" >&2; exit 1; }
    [ -s "$2" ] || { say "no session file written, see $work/freerouting.log"; exit 1; }
    grep -o "final score: [^)]*)" "$work/freerouting.log" | tail -n 1 | sed "s/^/$route_name: /" >&2
}
