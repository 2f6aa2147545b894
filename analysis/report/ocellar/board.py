"""Report section of the KiCad board: what it is, the values it carries (part by part),
its ERC/DRC checks, the pictures kicad-cli drew of it (embedded, full width) and the
chain checks run on its own exported netlist."""

from pathlib import Path

from bioflight.analysis.ocellar.copper_checks import QUIET_CLEARANCE_MM
from bioflight.analysis.report.html import (
    board_facts_table,
    checks_table,
    esc,
    fmt,
    image_html,
    output_images_html,
    rows_table,
)
from bioflight.analysis.report.ocellar.chain import of

__all__ = ["board_section", "values_table"]


def values_table(chain):
    """Every value the analysis uses: key, part, value, tolerance."""
    rows = [(key, chain.refs.get(key, "—"), f"{chain.values[key]:.6g}",
             f"{100 * chain.values[f'TOL_{key}']:g} %" if f"TOL_{key}" in chain.values else "—")
            for key in chain.values if not key.startswith("TOL_")]
    return rows_table(rows, ["key", "part", "value (SI units)", "BOM tolerance"])


def copper_html(copper, files):
    """The copper measurements: stack-up, jumpers and where the assembly files are."""
    if not copper:
        return ""
    m, req = copper["measured"], copper["request"]
    plane = m["plane"]
    jumpers = copper["jumpers"]
    rows = [(k, j["net"], f"{j['length_mm']:.2f}",
             "—" if j["clearance_to_quiet_mm"] is None else f"{j['clearance_to_quiet_mm']:.2f}")
            for k, j in enumerate(jumpers, 1)]
    jt = rows_table(rows, ["jumper", "net", "length (mm)", "clearance to a high-impedance node (mm)"]) if rows else ""
    links = []
    for key, what in (("assembly_pdf", "assembly drawing (PDF, designators on F.Fab)"),
                      ("ibom", "interactive HTML BOM")):
        if key in files:
            links.append(f"{what}: <code>{esc(Path(files[key]).name)}</code>")
    return f"""<h3>Copper: decoupling, inverting inputs and the ground plane</h3>
<p>Measured with pcbnew on the routed board (<code>analysis/kicad/copper.py</code>): the track path from each
decoupling capacitor ({len(req['decoupling'])}, Role DECOUPLING) to the supply pin it serves, the track length of each
op-amp inverting-input net ({len(req['inverting'])}), and the bottom layer. All signals are routed on the top layer; the
bottom layer is the {esc(plane['net'])} plane ({plane['area_mm2']:.0f} of {plane['board_mm2']:.0f} mm<sup>2</sup> filled,
{plane['pieces']} piece{'s' if plane['pieces'] != 1 else ''}). Each band-pass output goes to three places (the roll and
pitch amplifier, the common-mode amplifier and the connector), which no single layer can draw without crossings; the
connections the top layer could not make are {len(jumpers)} bottom-layer jumpers (together
{sum(j['length_mm'] for j in jumpers):.1f} mm, the longest {max((j['length_mm'] for j in jumpers), default=0):.1f} mm), each kept at least
{QUIET_CLEARANCE_MM:g} mm from the top-layer copper of the {len(req['quiet'])} high-impedance nodes, so the plane is
whole under every op-amp input and every Rs-Cs junction.</p>
{jt}
<p>{'; '.join(links)}.</p>"""


def board_section(v, summary, files):
    b = v.data["board"]
    chain = b["chain"]
    table = board_facts_table(summary)
    pictures = output_images_html(files, (
        ("render_iso_png", "3D render (kicad-cli pcb render)", "3D render (kicad-cli pcb render): the four TSL14S "
         "windows should look out over the four edges, FWD towards the arrow on the silkscreen."),
        ("board_svg", "top: copper, silkscreen and outline", "Top: copper, silkscreen and outline. The signals are "
         "routed on this layer; each band-pass's Rf, Cf and Cs sit against the op-amp pins they serve."),
        ("board_svg_bottom", "bottom (mirrored): the ground plane and its jumpers", "Bottom (mirrored): the ground "
         "plane should be whole under every op-amp input, broken only by the short jumpers the copper section "
         "measures.")))
    sheets = sorted(Path(files["schematic_svg"]).glob("*.svg")) if "schematic_svg" in files else []
    # one picture per sheet file: a sheet used several times (the band-pass) is drawn once
    file_of = {p.sheet_name: p.sheet_file.name for p in b["parts"]}
    seen, sheet_pics = set(), []
    for sheet in sheets:
        instance = sheet.stem.split("-", 1)[1] if "-" in sheet.stem else ""
        source = file_of.get(instance, sheet.stem)
        if source in seen:
            continue
        seen.add(source)
        label = f"sheet {instance or '/'} ({source})" if instance else f"root sheet ({sheet.stem}.kicad_sch)"
        sheet_pics.append(image_html(sheet, label, label))
    leaks = b["estimator"].get("leaks", {})
    copper = copper_html(b.get("copper"), files)
    return f"""<p>The netlist simulated here is exported by <code>kicad-cli sch export netlist --format spice</code> from the
schematic on every run, after ERC has passed; the expected values are computed from the values read from the same
schematic, part by part (each part's Role field, and for the band-pass parts the sheet instance they sit on), and
each of them is compared with the number kicad-cli wrote into the netlist for that part. The schematic PDF, Gerbers,
BOM and positions are in <code>build/{esc(Path(files.get('bom', 'build/x/y')).parent.name)}/</code>
(<code>make board-outputs</code>). Click a picture to see it at full size.</p>
{table}
{pictures}
<details><summary>The schematic, sheet by sheet</summary>{''.join(sheet_pics)}</details>
<details><summary>Every value the analysis uses, from the schematic</summary>{values_table(chain)}</details>
{checks_table(of(v.checks, "board."))}
{copper}
<h3>Estimator, end-to-end matrices and channel mismatch on the board</h3>
<p>Leaks at {b['estimator']['ac']['omega']:g} rad/s caused by any mismatch of the channels, as fractions of the wanted
axis' gain (expected from each channel's own band-pass): common mode into p_hat {fmt(leaks.get('cm_into_p'), 3)}, into
q_hat {fmt(leaks.get('cm_into_q'), 3)}; roll into q_hat {fmt(leaks.get('roll_into_q'), 3)}, pitch into p_hat
{fmt(leaks.get('pitch_into_p'), 3)}. The band-pass checks of every channel are in the band-pass section.</p>
{checks_table(of(v.checks, "board_estimator4."))}"""
