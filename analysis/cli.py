"""Command line: ``bioflight report`` (every check and the HTML report) and
``bioflight check`` (the checks only). Errors are one line, without a traceback."""

import argparse
import sys
from pathlib import Path

from .errors import BioflightError

__all__ = ["main"]


def _report(args):
    from .full_report import build_report
    return build_report(args)


def _check(args):
    from .verification import run
    return run(args.values, progress=not args.quiet, mc_runs=args.mc_runs), None, None


def _simulate(args):
    from .ngspice import Analysis, run_deck
    try:
        text = args.netlist.read_text()
    except OSError as exc:
        raise BioflightError(f"{args.netlist}: cannot read netlist ({exc.strerror})") from None
    lines = [ln for ln in text.splitlines() if ln.strip().lower() != ".end"]
    result, = run_deck("\n".join(lines), [Analysis(args.analysis, args.vectors)], name=args.netlist.stem)
    for name in args.vectors:
        print(name, " ".join(f"{x:.6g}" for x in result[name.lower()][:10]))
    return 0


def main(argv=None):
    parser = argparse.ArgumentParser(prog="bioflight", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    for name, helptext in (("report", "run every check and write build/report/index.html and checks.json"),
                           ("check", "run every check and print the verdicts")):
        p = sub.add_parser(name, help=helptext)
        p.add_argument("--values", type=Path, default=None,
                       help="component values (.param lines) for the stage netlists; default: generated "
                       "from the KiCad schematic into build/values.inc")
        p.add_argument("--quiet", action="store_true", help="no progress lines")
        p.add_argument("--mc-runs", type=int, default=1000, help="runs of the tolerance Monte Carlo (1000)")
        if name == "report":
            p.add_argument("--out", type=Path, default=Path("build/report"))
            p.add_argument("--no-sensitivity", action="store_true", help="skip the parameter sweeps")
            p.add_argument("--no-render", action="store_true", help="skip the 3D renders of the board")
            p.add_argument("--no-characterisation", action="store_true",
                           help="skip the sensor-in-the-loop characterisation of ch. 3.2 (about 1.5 minutes)")
            p.add_argument("--no-identification", action="store_true",
                           help="skip the Monte Carlo identification of ch. 2.1.2 (about a minute)")
    p = sub.add_parser("values", help="write the schematic's component values as .param lines")
    p.add_argument("--out", type=Path, default=None, help="default build/values.inc")
    p = sub.add_parser("simulate", help="run one analysis of a netlist and print vectors")
    p.add_argument("netlist", type=Path)
    p.add_argument("--analysis", default="op", help="ngspice analysis command, default 'op'")
    p.add_argument("vectors", nargs="+", help="vectors to print, e.g. v(out)")
    args = parser.parse_args(argv)
    if args.command in ("simulate", "values"):
        try:
            if args.command == "values":
                from .board import write_values_file
                from .paths import VALUES_FILE
                print(write_values_file(args.out or VALUES_FILE))
                return 0
            return _simulate(args)
        except BioflightError as exc:
            print(f"bioflight: error: {exc}", file=sys.stderr)
            return 2
    try:
        v, html_path, json_path = (_report if args.command == "report" else _check)(args)
    except BioflightError as exc:
        print(f"bioflight: error: {exc}", file=sys.stderr)
        return 2
    failed = [c for c in v.checks if not c.passed]
    for c in v.checks:
        if not c.passed or args.command == "check":
            mark = "pass" if c.passed else "FAIL"
            print(f"{mark:4}  {c.name:40} measured {c.measured:.6g}  expected {c.expected:.6g}  ({c.ref})")
    print(f"{len(v.checks) - len(failed)} passed, {len(failed)} failed")
    if html_path:
        print(f"report: {html_path}\nverdicts: {json_path}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
