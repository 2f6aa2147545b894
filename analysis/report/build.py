"""The whole verification as one report: the chain, device and board checks, the
analyses beyond the dissertation, the Monte Carlo identification of ch. 2.1.2, the
sensor-in-the-loop characterisation of ch. 3.2, the accelerometer array and flight control.
Compute, then plot, then write.

Before any work the output folders (the report's, the boards') are checked for writing
and for files a user put there, and a previous report in it is marked out of date; the new
one replaces it only when complete (``report.document``). The long studies run beside the
ocellar steps on the other cores (``report.pipeline``, ``report.jobs``), each read from the
cache when nothing it depends on changed -- its code, its arguments, the netlist it simulates,
the tool versions -- so a run after a schematic edit repeats only what simulates that board.
"""

import datetime as _dt
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from bioflight.analysis.accel.board_geometry import PROJECT as ACCEL_PROJECT
from bioflight.analysis.devices.isl28208 import params as opamp_params
from bioflight.analysis.flight.all import GYRO_PART
from bioflight.analysis.kicad import outputs as kicad_outputs
from bioflight.analysis.ocellar.board import PROJECT
from bioflight.analysis.ocellar.identification.checks import identification_checks
from bioflight.analysis.ocellar.verification import run
from bioflight.analysis.report import jobs as study_jobs
from bioflight.analysis.report.accel import sections as accel_sections
from bioflight.analysis.report.accel.board import board_section as accel_board_section
from bioflight.analysis.report.document import Document, check_writable, mark_stale
from bioflight.analysis.report.flight import sections as flight_sections
from bioflight.analysis.report.flight.identify import identify_section
from bioflight.analysis.report.flight.indi import indi_section
from bioflight.analysis.report.ocellar import chain as chain_sections
from bioflight.analysis.report.ocellar import robustness as robustness_sections
from bioflight.analysis.report.ocellar.board import board_section, values_table
from bioflight.analysis.report.ocellar.characterisation import section_html as characterisation_html
from bioflight.analysis.report.ocellar.identification import identification_section
from bioflight.analysis.report.pipeline import Scheduler
from bioflight.analysis.report.readiness import board_readiness
from bioflight.analysis.tools.versions import tool_versions

__all__ = ["build_report"]

#: the steps that start the studies on the ocellar circuit and wait for all of them
_STUDY_STEPS = ("start the studies that simulate the ocellar circuit", "waiting for the long studies")

def build_report(args):
    """Every check and the report; ``args`` are the command line's (see cli.py).

    The board's outputs (Gerbers, renders; tens of seconds of kicad-cli) are made in a
    thread while the simulations run. With ``--values`` (a what-if study) the board's
    steps and outputs are left out: they can only simulate the schematic as drawn.
    """
    out = Path(args.out)
    check_writable(out)
    if args.values is None:                   # the board outputs' folders are replaced too: check them now
        kicad_outputs.check_out(PROJECT)
    if not getattr(args, "no_accel", False):
        kicad_outputs.check_out(ACCEL_PROJECT)
    started = _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%d %H:%M UTC")
    mark_stale(out, f"A new run started at {started} and has not finished.")
    try:
        paths, v = _build(args, out)
    except BaseException as exc:
        why = "was interrupted" if isinstance(exc, KeyboardInterrupt) else f"failed: {exc}"
        mark_stale(out, f"The run started at {started} {why}.")
        raise
    return v, *paths


def _build(args, out):
    """Run the ocellar steps here and the long studies beside them (``pipeline``), each from the
    cache when nothing it depends on changed; then the document."""
    what_if = args.values is not None
    found, progress, title = {}, not args.quiet, {}
    with Scheduler(progress=progress) as jobs, ThreadPoolExecutor(max_workers=1) as pool:
        def submit(name, study):
            title[name] = jobs.submit(study).study.title

        # what needs no ocellar circuit starts at once; what simulates it, once the board is exported
        if not args.no_identification:
            submit("identification", study_jobs.identification(progress, 1))   # ~20 s of CPU: one process
        if not getattr(args, "no_accel", False):
            submit("accel", study_jobs.accelerometers(progress, ACCEL_PROJECT.directory))
        if not getattr(args, "no_flight", False):
            submit("flight models", study_jobs.flight_models(progress))

        def dispatch(v, ctx):
            if not args.no_sensitivity:
                submit("sensitivity", study_jobs.sensitivity(ctx["values_file"]))
            if not args.no_characterisation:
                submit("characterisation", study_jobs.characterisation(
                    ctx.get("board_chain") or ctx.get("stage_chain"), progress))
            if not getattr(args, "no_flight", False):
                submit("flight board", study_jobs.flight_board(ctx.get("board_chain"), progress))

        def gather(v, ctx):           # in a fixed order, whichever study finished first
            if "identification" in title:
                study = jobs.result(title["identification"])
                found["identification"] = (study, identification_checks(study))
                v.checks += found["identification"][1]
            if "sensitivity" in title:
                found["sensitivity"] = jobs.result(title["sensitivity"])
            for name in ("characterisation", "accel"):
                if name in title:
                    found[name] = jobs.result(title[name])
                    v.checks += found[name].checks
            if "flight board" in title:     # the board-free studies, then the board's, in the order of flight.all
                (models, times), (board, board_times) = (jobs.result(title[k]) for k in ("flight models", "flight board"))
                found["flight"] = {k: st for k, st in {**models, **board}.items() if k != GYRO_PART}
                found["flight_timings"] = {**times, **board_times}
                for _, checks in found["flight"].values():
                    v.checks += checks
        board_files = None if what_if else pool.submit(kicad_outputs.outputs, PROJECT, render=not args.no_render,
                                                       checks=False)
        accel_files = None if getattr(args, "no_accel", False) else pool.submit(
            kicad_outputs.outputs, ACCEL_PROJECT, render=not args.no_render, checks=False)
        v = run(args.values, progress=progress, mc_runs=args.mc_runs,
                before_robustness=[(_STUDY_STEPS[0], dispatch)], extra_steps=[(_STUDY_STEPS[1], gather)])
        files = board_files.result() if board_files else {}
        if accel_files:
            found["accel_files"] = accel_files.result()
    found["studies"] = jobs.summary()
    sens = found.get("sensitivity", [])
    doc = Document("Insect-inspired flight sensors: SPICE, KiCad and the models against the dissertation", v.checks,
                   tool_versions(),
                   intro=_intro(v))
    _sections(doc, v, files, sens, found)
    return doc.write(out), v


def _intro(v):
    if v.what_if:
        return (f'<div class="banner warn"><b>What-if study.</b> Every value in this report comes from '
                f"<code>{v.what_if}</code>, not from the KiCad schematic, and runs on the stage netlists of "
                "<code>spice/stages</code>; the sections that simulate the board as drawn (ERC, DRC, its exported "
                "netlist) are left out.</div>")
    chain = v.data["context"].get("board_chain")
    return (f"<p>Every component value comes from the KiCad schematic <code>{chain.source}</code>, part by part, and "
            "every expected value is computed from those values by an independent route; the dissertation's "
            "numbers are shown beside them and judged separately.</p>"
            f"<details><summary>The values, part by part</summary>{values_table(chain)}</details>")


def _sections(doc, v, files, sens, found):
    op = opamp_params()
    doc.page("ocellar", "The ocellar rate sensor (ch. 2.1, 3.1, 3.2)", "Ocellar sensor")
    doc.add("Device models", chain_sections.devices_section(v), "devices")
    doc.add("Band-pass stage (3.3), (3.4), in every place it is simulated", chain_sections.bandpass_section(v),
            "bandpass")
    doc.add("Difference amplifier (3.5), (3.6)", chain_sections.diffamp_section(v), "diffamp")
    doc.add("Estimation matrices (2.22)-(2.25)", chain_sections.estimator_section(v), "estimator")
    if sens:
        assumed = ", ".join(f"{k} {op[k]:g}" for k in ("GBW", "SR", "AOL"))
        doc.add("Dependence on the assumed op-amp figures", chain_sections.sensitivity_section(sens, assumed),
                "sensitivity")
    if "board" in v.data:
        summary = kicad_outputs.board_summary(PROJECT, erc=v.data["board"]["erc"], drc=v.data["board"]["drc"])
        doc.add("The KiCad board, simulated from its own schematic", board_section(v, summary, files), "board")
    doc.add("Beyond the dissertation: noise", robustness_sections.noise_section(v), "noise")
    doc.add("Beyond the dissertation: mains flicker", robustness_sections.flicker_section(v), "flicker")
    doc.add("Beyond the dissertation: component tolerances", robustness_sections.tolerance_section(v), "tolerance")
    if "identification" in found:
        study, checks = found["identification"]
        doc.add("Monte Carlo identification of the ocellar measurement matrix (ch. 2.1.2)",
                identification_section(study, checks), "identification")
    if "characterisation" in found:
        doc.add("Open-loop characterisation against a gyro (ch. 3.2, figs. 3.8-3.14)",
                characterisation_html(found["characterisation"]), "characterisation")
    if "accel" in found:
        acc = found["accel"]
        doc.page("accelerometers", "The distributed accelerometer array (ch. 2.2, 3.3, 3.4)", "Accelerometers")
        doc.add("The array model, its estimator and the Cramer-Rao bound (2.26)-(2.51)",
                accel_sections.model_section(acc), "accel-model")
        doc.add("Estimate error against axes, SNR and position error (figs. 2.9-2.11)",
                accel_sections.study_section(acc), "accel-study")
        doc.add("Calibration from a recording (ch. 3.3, figs. 3.17-3.19)", accel_sections.calibration_section(acc),
                "accel-calibration")
        doc.add("Random subsets of the calibrated axes (3.17), (3.18), fig. 3.20", accel_sections.subset_section(acc),
                "accel-subsets")
        doc.page("daughterboard", "The analog estimator daughterboard (ch. 1.3, hardware/accel_pcb)", "Daughterboard")
        board = acc.network["board"]
        summary = kicad_outputs.board_summary(ACCEL_PROJECT, erc=board.kicad["erc"], drc=board.kicad["drc"])
        doc.add("The analog estimator daughterboard (ch. 1.3), simulated from its own schematic",
                accel_board_section(board, summary, found.get("accel_files", {})), "accel-board")
    if "flight" in found:
        fl = found["flight"]
        doc.page("flight", "Flight control (ch. 4)", "Flight control")
        doc.add("The 6-DOF quadrotor (4.10)-(4.15) and appendix A: T_o, S_o G_Md, S_o G_Mn two ways",
                flight_sections.sixdof_section(*fl["sixdof"]), "flight-sixdof")
        doc.add("The 1-DOF roll loop (4.54)-(4.60): S_i, T, poles and margins", flight_sections.roll_section(
            *fl["roll"]), "flight-roll")
        doc.add("The 2-DOF lateral model (4.61)-(4.63), table 4.3: eigenvalues", flight_sections.lateral_section(
            *fl["lateral"]), "flight-lateral")
        doc.add("Force feedback and force-adaptive feedback (4.34)-(4.41), tables 4.4 and 4.5",
                flight_sections.fafb_section(*fl["fafb"]), "flight-fafb")
        doc.add("Beyond the dissertation: FAFB's (gain, delay) region with the accelerometer noise, INDI beside it, "
                "disk margins", indi_section(*fl["indi"]), "flight-indi")
        doc.add("Output-error identification of G_A (4.60) and table 4.3 from simulated doublet flights",
                identify_section(*fl["identify"]), "flight-identify")
        doc.add("The flight models in ngspice: native-element plants and the law (4.56) against python-control",
                flight_sections.spice_loops_section(*fl["spice_loops"]), "flight-spice")
        doc.add("FAFB in ngspice: the algebraic inner loop (4.40) in behavioural sources, and through a lag",
                flight_sections.spice_fafb_section(*fl["spice_fafb"]), "flight-spice-fafb")
        doc.add("The ocellar board flying in the roll loop: table 4.1's D terms in ngspice",
                flight_sections.ocellar_loop_section(*fl["ocellar_loop"]), "flight-ocellar-loop")
        doc.add("Beyond the dissertation: the all-analog loop against the sampled one, and mains flicker",
                flight_sections.sampled_section(*fl["sampled"]), "flight-sampled")
    # the steps run here (the last waits for the studies), then each long study ("study: ", run
    # beside the steps; what it took when computed, and whether it came from the cache), then the
    # accel and flight studies inside theirs; the index page's timing table shows them
    studies = found.get("studies", {})
    doc.timings = dict(v.timings)
    doc.timings.update({f"study: {k}": t for k, (t, _) in studies.items()})
    doc.cached = {k: hit for k, (_, hit) in studies.items()}
    doc.timings.update({f"accel: {k}": t for k, t in found["accel"].timings.items()} if "accel" in found else {})
    doc.timings.update({f"flight: {k}": t for k, t in found.get("flight_timings", {}).items()})
    doc.boards = _readiness(doc, v, sens, found)


def _readiness(doc, v, sens, found):
    """The hardware-readiness boxes of the index page, one per board this run simulated."""
    boards = []
    if "board" in v.data:
        swept = {name: "#sensitivity" for name, *_ in sens}
        boards.append(board_readiness("Ocellar board", "ocellar", PROJECT.directory, doc.checks, "board",
                                      ("board.", "board_"), "board", swept))
    if "accel" in found:
        boards.append(board_readiness("Accelerometer daughterboard", "daughterboard", ACCEL_PROJECT.directory,
                                      doc.checks, "accel_board", ("accel_board.",), "accel-board"))
    return boards
