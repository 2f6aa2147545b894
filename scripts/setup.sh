#!/usr/bin/env bash
# Set up everything the project needs on a Debian 12 or 13 machine, idempotently:
#   ngspice 46 (+ the shared library PySpice loads), KiCad 9 (kicad-cli, symbols,
#   footprints), Chromium (the browser test of the report's site, tests/test_site.py),
#   python3-venv, then a virtual environment in .venv with the package.
# On another system it lists what is missing and stops.
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
venv="$here/.venv"
stamp="$venv/.setup-done"
apt_pkgs=(ngspice libngspice0 libngspice0-dev kicad kicad-symbols kicad-footprints
          chromium python3-venv python3-pip)

say() { printf 'setup: %s\n' "$*" >&2; }

tools_ok() {
    command -v ngspice >/dev/null 2>&1 && command -v kicad-cli >/dev/null 2>&1 &&
    command -v chromium >/dev/null 2>&1 &&
    [ -d /usr/share/kicad/symbols ] && [ -d /usr/share/kicad/footprints ] &&
    ldconfig -p 2>/dev/null | grep -q 'libngspice\.so\b' &&
    ngspice_major=$(ngspice -v 2>/dev/null | sed -n 's/.*ngspice-\([0-9]\+\).*/\1/p' | head -n1) &&
    [ "${ngspice_major:-0}" -ge 42 ] &&
    kicad_major=$(kicad-cli --version 2>/dev/null | cut -d. -f1) &&
    [ "${kicad_major:-0}" -ge 9 ]
}

debian_mirror() {
    # the archive URI the machine already uses for bookworm (deb822 .sources or a one-line sources.list)
    local uri
    uri=$(awk '/^URIs:/ {u=$2} /^Suites:/ && / bookworm( |$)/ && u !~ /security/ {print u; exit}' \
          /etc/apt/sources.list.d/*.sources 2>/dev/null)
    [ -n "$uri" ] || uri=$(awk '$1 == "deb" && $3 == "bookworm" {print $2; exit}' \
          /etc/apt/sources.list /etc/apt/sources.list.d/*.list 2>/dev/null)
    [ -n "$uri" ] && printf '%s\n' "$uri"
}

install_debian() {
    . /etc/os-release
    local target=()
    case "${VERSION_CODENAME:-}" in
        bookworm)
            local src=/etc/apt/sources.list.d/bookworm-backports.sources
            if ! grep -rqs 'bookworm-backports' /etc/apt/sources.list /etc/apt/sources.list.d/; then
                # the backports suite lives in the same archive as the machine's own bookworm suite
                local mirror
                mirror=$(debian_mirror) || { say "no Debian archive for bookworm found in the apt sources"; exit 1; }
                say "adding Debian's bookworm-backports suite from $mirror ($src)"
                printf 'Types: deb\nURIs: %s\nSuites: bookworm-backports\nComponents: main\nSigned-By: %s\n' \
                    "$mirror" /usr/share/keyrings/debian-archive-keyring.gpg > "$src"
            fi
            target=(-t bookworm-backports) ;;
        trixie|forky|sid) ;;
        *) return 1 ;;
    esac
    if [ "$(id -u)" != 0 ]; then
        say "need root to install: apt-get install ${target[*]} ${apt_pkgs[*]}"
        exit 1
    fi
    say "installing Debian packages: ${apt_pkgs[*]}"
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -q >/dev/null
    apt-get install -y -q --no-install-recommends "${target[@]}" "${apt_pkgs[@]}" >/dev/null
}

if ! tools_ok || ! python3 -c 'import venv, ensurepip' >/dev/null 2>&1; then
    if [ -r /etc/os-release ] && grep -q '^ID=debian' /etc/os-release && install_debian; then
        :
    else
        say "this is not Debian 12/13; install these yourself, then rerun:"
        command -v ngspice >/dev/null 2>&1 || say "  missing: ngspice >= 42 (and its shared library libngspice.so)"
        command -v kicad-cli >/dev/null 2>&1 || say "  missing: KiCad 9 (kicad-cli, stock symbols and footprints)"
        command -v chromium >/dev/null 2>&1 || say "  missing: chromium (headless; the report's browser test)"
        python3 -c 'import venv, ensurepip' >/dev/null 2>&1 || say "  missing: Python 3.11+ with venv and ensurepip"
        exit 1
    fi
    tools_ok || { say "ngspice >= 42, KiCad 9 or chromium still missing after the install"; exit 1; }
fi

# The venv uses Debian's interpreter so that KiCad's pcbnew module (built for it) is
# importable by the board scripts; it stays isolated from Debian's other Python packages.
py=/usr/bin/python3
[ -x "$py" ] || py=$(command -v python3)
if [ ! -f "$stamp" ] || [ "$here/pyproject.toml" -nt "$stamp" ]; then
    [ -x "$venv/bin/python" ] || { say "creating $venv"; "$py" -m venv "$venv"; }
    say "installing the Python package and its dependencies into .venv"
    "$venv/bin/python" -m pip install -q --upgrade pip >/dev/null
    "$venv/bin/python" -m pip install -q -e "$here[test]"
    touch "$stamp"
fi
# InteractiveHtmlBom for the board outputs: its own code only (--no-deps), since its GUI
# dependency (wxPython) is not needed headless; it runs under Debian's Python for pcbnew.
if ! "$venv/bin/python" -c 'import importlib.util as u, sys; sys.exit(u.find_spec("InteractiveHtmlBom") is None)'; then
    say "installing InteractiveHtmlBom 2.12.0 into .venv"
    "$venv/bin/python" -m pip install -q --no-deps "InteractiveHtmlBom==2.12.0"
fi
say "ready: $(ngspice -v 2>/dev/null | grep -o 'ngspice-[0-9.]*' | head -n1), KiCad $(kicad-cli --version)"
