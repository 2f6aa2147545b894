"""Versions of the tools behind a report, so that every result says what made it."""

import platform
import shutil
import subprocess
from importlib import metadata

from bioflight.analysis.tools.errors import ToolMissingError
from bioflight.analysis.tools.ngspice import ngspice_version

__all__ = ["tool_versions", "package_versions"]


def _kicad():
    exe = shutil.which("kicad-cli")
    if not exe:
        return "kicad-cli not installed"
    out = subprocess.run([exe, "--version"], capture_output=True, text=True, timeout=60)
    return f"KiCad {out.stdout.strip()}"


def tool_versions():
    """{tool: version string} for ngspice, KiCad, Python and the Python packages used."""
    try:
        spice = ngspice_version()
    except ToolMissingError:
        spice = "ngspice not installed"
    return {"ngspice": spice, "KiCad": _kicad(), "Python": platform.python_version(),
            **package_versions(("numpy", "scipy", "control", "matplotlib", "PySpice"))}


def package_versions(names):
    """{package: version} of installed Python packages ("not installed" for one that is not)."""
    found = {}
    for pkg in names:
        try:
            found[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            found[pkg] = "not installed"
    return found
