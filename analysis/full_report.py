"""The whole verification as one report: the chain, device and board checks, the
analyses beyond the dissertation, the Monte Carlo identification of ch. 2.1.2 and the
sensor-in-the-loop characterisation of ch. 3.2. Compute, then plot, then write."""

import os
import shutil
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from bioflight.models.identification import IdentificationSettings, run_identification

from . import board
from .characterisation_report import run as characterise
from .characterisation_report import section_html
from .report import checks_table, figure_html, write_report
from .report_sections import board_section, egomotion_checks, egomotion_section
from .sensitivity import bandpass_error_vs
from .verification import run
from .versions import tool_versions

__all__ = ["build_report"]


def build_report(args):
    """Every check and the report; ``args`` are the command line's (see cli.py).

    The board's outputs (Gerbers, renders; about 40 s of kicad-cli) are made in a
    thread while the simulations run.
    """
    extra, sections = [], []
    if not args.no_identification:
        extra.append(("Monte Carlo identification (ch. 2.1.2)", _identification))
    if not args.no_characterisation:
        extra.append(("sensor in the loop: characterisation of ch. 3.2", _characterisation))
    with ThreadPoolExecutor(max_workers=1) as pool:
        outputs = pool.submit(board.outputs, render=not args.no_render, checks=False)
        v = run(args.values, progress=not args.quiet, extra_steps=extra, mc_runs=args.mc_runs)
        files = outputs.result()
    if "identification" in v.data:
        results, checks = v.data["identification"]
        sections.append(egomotion_section(results, checks, figure_html, checks_table))
    if "characterisation" in v.data:
        sections.append(section_html(v.data["characterisation"], figure_html, checks_table))
    sens = []
    if not args.no_sensitivity:
        if not args.quiet:
            print("[+] sensitivity to the assumed op-amp figures ...", file=sys.stderr, flush=True)
        vf = v.data["values_file"]
        sens = [("GBW", bandpass_error_vs("GBW", [0.1e6, 0.2e6, 0.4e6, 1e6, 3e6], vf), 0.4e6),
                ("AOL", bandpass_error_vs("AOL", [1e4, 1e5, 1e6, 1e7], vf), 1e6)]
    if "board" in v.data:
        sections.insert(0, _board_section(v, args, files))
    html_path, json_path = write_report(v, args.out, tool_versions(), sens, sections)
    return v, html_path, json_path


def _board_section(v, args, files):
    summary = board.board_summary(run_checks=False)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    pictures = []
    for key, name, alt in (("render_iso_png", "board-render.png", "3D render (kicad-cli pcb render)"),
                           ("board_svg", "board-top.svg", "top copper, silkscreen and outline"),
                           ("board_svg_bottom", "board-bottom.svg", "bottom side (mirrored)")):
        if key in files and Path(files[key]).exists():
            shutil.copy(files[key], out / name)
            pictures.append((name, alt))
    # one picture per sheet file: the band-pass sheet is drawn once, used four times
    sheets = [s for s in sorted(Path(files["schematic_svg"]).glob("*.svg"))
              if "bandpass_" not in s.stem or s.stem.endswith("bandpass_fwd")]
    for k, sheet in enumerate(sheets):
        shutil.copy(sheet, out / f"schematic-{k}.svg")
        pictures.append((f"schematic-{k}.svg", f"schematic sheet {sheet.stem}"))
    return board_section(v, summary, pictures, checks_table)


def _characterisation(v, ctx):
    result = characterise(ctx.get("board_chain"), progress=ctx["progress"])
    v.checks += result.checks
    v.data["characterisation"] = result


def _identification(v, ctx):
    settings = IdentificationSettings(n_workers=max(1, min(2, os.cpu_count() or 1)))
    results = run_identification(settings=settings, progress=ctx["progress"])
    checks = egomotion_checks(results)
    v.checks += checks
    v.data["identification"] = (results, checks)
