"""The KiCad board (hardware/ocellar_pcb) as a simulable chain, its checks and its outputs.

Component values live in the schematic only. :func:`board_chain4` exports the
schematic's SPICE netlist with kicad-cli and reads the values the analytic
expectations need from the same schematic: every part that sets a value of the
chain carries a field ``Role`` naming its key in build/values.inc (RS, CS,
RF, CF, RC1..RC4, RP1..RP4, RCMI, RCMF, RREF1, RREF2, CREF). Parts sharing a role
(the four band-pass channels, the four RCMI) must agree. VSUP is the ``VSUP=``
parameter of the connector J1, which the simulation treats as the flight
controller's supply.

    python -m bioflight.analysis.board outputs [DIR]   # manufacturing files into build/
    python -m bioflight.analysis.board summary         # size, layers, rules, ERC/DRC counts
"""

import csv
import json
import math
import re
import sys
import tempfile
import xml.etree.ElementTree as ET
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

from .chain import Chain
from .errors import ValueFormatError
from .kicad import (KicadError, export_netlist, export_spice_netlist, kicad_version, parse_sexpr,
                    run_drc, run_erc, run_kicad_cli)
from .paths import BUILD_DIR, ROOT
from .spice_numbers import parse_spice_number

__all__ = ["PROJECT_DIR", "DEFAULT_SCHEMATIC", "DEFAULT_PCB", "VALUE_ROLES", "SchematicPart",
           "read_parts", "schematic_values", "schematic_tolerances", "write_values_file", "board_chain4",
           "board_parts", "netlist_elements", "outputs", "board_geometry", "board_summary"]

PROJECT_DIR = ROOT / "hardware" / "ocellar_pcb"
DEFAULT_SCHEMATIC = PROJECT_DIR / "ocellar.kicad_sch"
DEFAULT_PCB = PROJECT_DIR / "ocellar.kicad_pcb"
CHANNELS = ("fwd", "aft", "right", "left")
VALUE_ROLES = ("RS", "CS", "RF", "CF", "RC1", "RC2", "RC3", "RC4", "RP1", "RP2", "RP3", "RP4",
               "RCMI", "RCMF", "RREF1", "RREF2", "CREF")
SUPPLY_NET = "VCC"
_ANALYSIS = re.compile(r"^\s*\.(title|end|ac|dc|tran|op|noise|control|endc|probe|save|print|plot|meas)\b",
                       re.IGNORECASE)


@dataclass
class SchematicPart:
    """One symbol instance as the schematic has it."""
    ref: str
    value: str
    sheet_file: Path
    fields: dict = field(default_factory=dict)

    @property
    def role(self):
        return self.fields.get("Role", "")


def read_parts(schematic=DEFAULT_SCHEMATIC, workdir=None):
    """Every symbol of the schematic (all sheets and instances), from kicad-cli's XML netlist."""
    schematic = Path(schematic).resolve()
    with tempfile.TemporaryDirectory(prefix="bioflight-board-") as tmp:
        xml_path = export_netlist(schematic, Path(workdir or tmp) / "ocellar.xml", "kicadxml")
        root = ET.parse(xml_path).getroot()
    sources = {}
    for sheet in root.iter("sheet"):
        src = sheet.find("title_block/source")
        sources[sheet.get("name")] = schematic.parent / (src.text if src is not None and src.text else "")
    parts = []
    for comp in root.iter("comp"):
        fields = {f.get("name"): (f.text or "") for f in comp.iter("field")}
        path = comp.find("sheetpath")
        sheet_file = sources.get(path.get("names") if path is not None else "/", schematic)
        value = comp.findtext("value") or ""
        parts.append(SchematicPart(comp.get("ref"), value, sheet_file, fields))
    return parts


def schematic_values(parts, schematic=DEFAULT_SCHEMATIC):
    """{RS, CS, ..., VSUP: value} from the parts' Role fields and values.

    Raises ValueFormatError naming the schematic file and the reference for a value
    that is not a plain SPICE number, naming all references of a role whose values
    differ, and listing roles no part carries.
    """
    by_role = {}
    for part in parts:
        if part.role in VALUE_ROLES:
            number = parse_spice_number(part.value, f"{part.sheet_file}: {part.ref} (Role {part.role})")
            by_role.setdefault(part.role, []).append((part.ref, part.value, number))
    values = {}
    for role in VALUE_ROLES:
        entries = by_role.get(role)
        if not entries:
            continue
        numbers = {n for _, _, n in entries}
        if len(numbers) > 1:
            listed = ", ".join(f"{ref}={text}" for ref, text, _ in sorted(entries, key=_ref_key))
            raise ValueFormatError(f"{schematic}: parts with Role {role} disagree ({listed}); "
                                   "they must have one value")
        values[role] = numbers.pop()
    missing = [r for r in VALUE_ROLES if r not in values]
    if missing:
        raise ValueFormatError(f"{schematic}: no part carries Role {', '.join(missing)}")
    connector = [p for p in parts if p.role == "CONNECTOR"]
    if len(connector) != 1:
        raise ValueFormatError(f"{schematic}: expected one part with Role CONNECTOR, found {len(connector)}")
    params = connector[0].fields.get("Sim.Params", "")
    match = re.search(r"\bVSUP\s*=\s*(\S+)", params)
    if not match:
        raise ValueFormatError(f"{connector[0].sheet_file}: {connector[0].ref} Sim.Params has no VSUP=...")
    values["VSUP"] = parse_spice_number(match.group(1), f"{connector[0].sheet_file}: {connector[0].ref} VSUP")
    return values


_TOLERANCE = re.compile(r"(\d+(?:\.\d+)?)\s*%")


def schematic_tolerances(parts, schematic=DEFAULT_SCHEMATIC):
    """{role: tolerance as a fraction} from each valued part's Spec field (its BOM line).

    The Spec text must state the tolerance as ``N %`` (``0603 thick film 1 % 100 ppm/K``);
    parts sharing a role must agree.
    """
    found = {}
    for part in parts:
        if part.role not in VALUE_ROLES:
            continue
        match = _TOLERANCE.search(part.fields.get("Spec", ""))
        if not match:
            raise ValueFormatError(f"{part.sheet_file}: {part.ref} (Role {part.role}) has no tolerance in its "
                                   f"Spec field {part.fields.get('Spec', '')!r} (expected e.g. '1 %')")
        found.setdefault(part.role, set()).add(float(match.group(1)) / 100)
    for role, tols in found.items():
        if len(tols) > 1:
            raise ValueFormatError(f"{schematic}: parts with Role {role} state different tolerances {sorted(tols)}")
    return {role: tols.pop() for role, tols in found.items()}


def write_values_file(path=BUILD_DIR / "values.inc", schematic=DEFAULT_SCHEMATIC, workdir=None):
    """Write the schematic's values (and their BOM tolerances as TOL_<ROLE>) as ``.param``
    lines for the stage netlists of spice/stages; returns the path.

    The schematic stays the one place a value is written: this file is generated
    into build/ on every run and never edited.
    """
    schematic = Path(schematic).resolve()
    parts = read_parts(schematic, workdir)
    values = schematic_values(parts, schematic)
    tolerances = schematic_tolerances(parts, schematic)
    try:
        shown = schematic.relative_to(ROOT)
    except ValueError:
        shown = schematic
    lines = [f"* Component values generated from {shown} -- do not edit; change the schematic.",
             "* Values by the parts' Role field; TOL_<ROLE> is the tolerance stated in the BOM (Spec)."]
    lines += [f".param {key}={value:.9g}" for key, value in values.items()]
    lines += [f".param TOL_{key}={tol:.6g}" for key, tol in sorted(tolerances.items())]
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines) + "\n")
    return path


def board_elements(parts):
    """(ngspice alter target, role) of every valued R and C on the board, for the
    tolerance Monte Carlo on the exported netlist (KiCad's netlist is flat)."""
    out = []
    for part in sorted(parts, key=lambda p: _ref_key(p.ref)):
        if part.role in VALUE_ROLES and part.ref[0] in "RC":
            quantity = "resistance" if part.ref[0] == "R" else "capacitance"
            out.append((f"@{part.ref.lower()}[{quantity}]", part.role))
    return out


def board_labels(parts):
    """{ngspice device prefix: readable name} for noise contributions of the board."""
    labels = {}
    for part in parts:
        name = f"{part.ref} ({part.role or part.value})"
        prefix = part.ref.lower() if part.ref[0] in "RC" else "x" + part.ref.lower()
        labels[prefix] = name
    return labels


def _ref_key(entry):
    ref = entry[0] if isinstance(entry, tuple) else entry
    letters = ref.rstrip("0123456789")
    return letters, int(ref[len(letters):] or 0)


def netlist_elements(text):
    """{reference: line} of the elements in an exported SPICE netlist (X prefix removed)."""
    elements = {}
    for line in text.splitlines():
        word = line.split(maxsplit=1)[0] if line.strip() else ""
        if not word or word.startswith((".", "*", "+")):
            continue
        ref = word[1:] if word[0] in "Xx" and len(word) > 1 and word[1].isalpha() else word
        elements[ref] = line
    return elements


def board_chain4(schematic=DEFAULT_SCHEMATIC, workdir=None):
    """The 4-photodiode chain as drawn in the KiCad schematic (a :class:`Chain`).

    ``text`` is kicad-cli's SPICE export without its title, ``.end`` and analysis
    lines; ``values`` come from the same schematic. The connector's model supplies
    VCC, so ``has_supply`` is True. ``workdir`` keeps the exported files.
    """
    schematic = Path(schematic).resolve()
    with tempfile.TemporaryDirectory(prefix="bioflight-board-") as tmp:
        work = Path(workdir) if workdir else Path(tmp)
        parts = read_parts(schematic, work)
        values = schematic_values(parts, schematic)
        values.update({f"TOL_{k}": v for k, v in schematic_tolerances(parts, schematic).items()})
        netlist = export_spice_netlist(schematic, work / "ocellar.cir").read_text()
    lines = [ln for ln in netlist.splitlines() if ln.strip() and not _ANALYSIS.match(ln)]
    broken = [ln.split()[0] for ln in lines if re.match(r"^\S+\s+__\S+\s*$", ln)]
    if broken:
        raise KicadError(f"{schematic}: no simulation model for {', '.join(broken)} "
                         "(give the symbol Sim.Device/Sim.Library/Sim.Name fields)")
    labels = board_labels(parts)
    for line in lines:          # name each op-amp half after the net it drives
        words = line.split()
        if len(words) >= 10 and words[0][0] in "Xx" and words[9].upper() == "ISL28208":
            ref = words[0][1:]
            labels[f"x{ref.lower()}.xa"] = f"{ref}A (drives {words[1]})"
            labels[f"x{ref.lower()}.xb"] = f"{ref}B (drives {words[7]})"
    nodes = {"vcc": SUPPLY_NET, "vref": "vref", "p_hat": "p_hat", "q_hat": "q_hat", "cm": "cm"}
    for ch in CHANNELS:
        nodes[f"pd_{ch}"] = f"pd_{ch}"
        nodes[f"bp_{ch}"] = f"bp_{ch}"
    try:
        source = str(schematic.relative_to(ROOT))
    except ValueError:
        source = str(schematic)
    return Chain("KiCad schematic, 4 photodiodes", "\n".join(lines) + "\n", values, CHANNELS, nodes,
                 True, source, board_elements(parts), labels,
                 {p.role[3:].lower(): "x" + p.ref.lower() for p in parts if p.role.startswith("PD_")})


# --------------------------------------------------------------------------- the board file

def _children(node, tag):
    return [c for c in node if isinstance(c, list) and c and c[0] == tag]


def _child(node, tag):
    found = _children(node, tag)
    return found[0] if found else None


def board_parts(pcb=DEFAULT_PCB):
    """{reference: {'footprint', 'value', 'board_only'}} of the footprints on the board."""
    tree = parse_sexpr(Path(pcb).read_text())
    parts = {}
    for fp in _children(tree, "footprint"):
        props = {p[1]: p[2] for p in _children(fp, "property") if len(p) > 2}
        attr = _child(fp, "attr") or []
        parts[props.get("Reference", "?")] = {"footprint": fp[1], "value": props.get("Value", ""),
                                              "board_only": "board_only" in attr}
    return parts


def board_geometry(pcb=DEFAULT_PCB):
    """Outline size, copper layers and copper statistics read from the .kicad_pcb."""
    tree = parse_sexpr(Path(pcb).read_text())
    xs, ys = [], []
    for kind in ("gr_line", "gr_arc", "gr_rect"):
        for shape in _children(tree, kind):
            layer = _child(shape, "layer")
            if layer and layer[1] == "Edge.Cuts":
                for key in ("start", "mid", "end"):
                    pt = _child(shape, key)
                    if pt:
                        xs.append(float(pt[1]))
                        ys.append(float(pt[2]))
    layers = _child(tree, "layers") or []
    copper = [entry[1] for entry in layers[1:] if isinstance(entry, list) and entry[1].endswith(".Cu")]
    segments = _children(tree, "segment")
    widths = sorted({float(_child(s, "width")[1]) for s in segments})
    vias = _children(tree, "via")
    general = _child(tree, "general")
    thickness = _child(general, "thickness") if general else None
    fps = _children(tree, "footprint")
    return {"width_mm": round(max(xs) - min(xs), 3) if xs else math.nan,
            "height_mm": round(max(ys) - min(ys), 3) if ys else math.nan,
            "copper_layers": copper, "layer_count": len(copper),
            "thickness_mm": float(thickness[1]) if thickness else None,
            "footprints": len(fps), "track_segments": len(segments), "vias": len(vias),
            "track_widths_mm": widths, "zones": len(_children(tree, "zone"))}


def design_rules(project=PROJECT_DIR / "ocellar.kicad_pro"):
    """The board rules and net classes written in the project file."""
    pro = json.loads(Path(project).read_text())
    rules = pro.get("board", {}).get("design_settings", {}).get("rules", {})
    keep = ("min_clearance", "min_track_width", "min_via_diameter", "min_through_hole_diameter",
            "min_via_annular_width", "min_hole_clearance", "min_copper_edge_clearance", "min_text_height")
    classes = [{k: c.get(k) for k in ("name", "clearance", "track_width", "via_diameter", "via_drill")}
               for c in pro.get("net_settings", {}).get("classes", [])]
    return {"rules": {k: rules.get(k) for k in keep}, "netclasses": classes,
            "netclass_patterns": pro.get("net_settings", {}).get("netclass_patterns", [])}


# --------------------------------------------------------------------------- outputs

ERC_JSON, DRC_JSON = "ocellar_pcb-erc.json", "ocellar_pcb-drc.json"
GERBER_LAYERS = "F.Cu,B.Cu,F.Paste,B.Paste,F.SilkS,B.SilkS,F.Mask,B.Mask,Edge.Cuts"
BOM_FIELDS = "Reference,Value,Footprint,Spec,${QUANTITY}"
BOM_LABELS = "References,Value,Footprint,Specification,Quantity"


def outputs(out_dir=BUILD_DIR / "ocellar_pcb", project_dir=PROJECT_DIR, render=True, checks=True):
    """Write the manufacturing and documentation files; returns {name: path}.

    Gerbers + Excellon drill (and a zip of both for ordering), BOM (CSV), pick-and-
    place positions (CSV), schematic PDF and per-sheet SVG, board SVG (top and
    bottom), 3D renders (PNG), ERC and DRC reports (JSON; ``checks=False`` leaves them to
    the caller, as the report does, whose board step runs ERC and DRC anyway).
    """
    out = Path(out_dir).resolve()
    project_dir = Path(project_dir).resolve()
    sch, pcb = project_dir / "ocellar.kicad_sch", project_dir / "ocellar.kicad_pcb"
    gerbers = out / "gerbers"
    for sub in (out, gerbers, out / "schematic_svg"):
        sub.mkdir(parents=True, exist_ok=True)
    files = {}
    run_kicad_cli(["pcb", "export", "gerbers", "-o", f"{gerbers}/", "--layers", GERBER_LAYERS,
                   "--subtract-soldermask", pcb], "Gerber export")
    run_kicad_cli(["pcb", "export", "drill", "-o", f"{gerbers}/", "--format", "excellon",
                   "--excellon-units", "mm", "--generate-map", "--map-format", "pdf", pcb], "drill export")
    zip_path = out / "ocellar_pcb-gerbers.zip"
    with zipfile.ZipFile(zip_path, "w", zipfile.ZIP_DEFLATED) as zf:
        for item in sorted(gerbers.iterdir()):
            if item.suffix.lower() != ".pdf":
                zf.write(item, item.name)
    files["gerbers"] = gerbers
    files["gerber_zip"] = zip_path
    files["bom"] = out / "ocellar_pcb-bom.csv"
    run_kicad_cli(["sch", "export", "bom", "-o", files["bom"], "--fields", BOM_FIELDS, "--labels", BOM_LABELS,
                   "--group-by", "Value,Footprint,Spec", "--sort-field", "Reference", sch], "BOM export")
    files["positions"] = out / "ocellar_pcb-pos.csv"
    run_kicad_cli(["pcb", "export", "pos", "-o", files["positions"], "--format", "csv", "--units", "mm",
                   "--side", "both", pcb], "position export")
    files["schematic_pdf"] = out / "ocellar_pcb-schematic.pdf"
    run_kicad_cli(["sch", "export", "pdf", "-o", files["schematic_pdf"], sch], "schematic PDF export")
    run_kicad_cli(["sch", "export", "svg", "-o", out / "schematic_svg", sch], "schematic SVG export")
    files["schematic_svg"] = out / "schematic_svg"
    files["board_svg"] = out / "ocellar_pcb-top.svg"
    run_kicad_cli(["pcb", "export", "svg", "-o", files["board_svg"], "--layers",
                   "F.Cu,F.SilkS,F.Mask,Edge.Cuts", "--mode-single", "--exclude-drawing-sheet",
                   "--fit-page-to-board", "--drill-shape-opt", "2", pcb], "board SVG export")
    files["board_svg_bottom"] = out / "ocellar_pcb-bottom.svg"
    run_kicad_cli(["pcb", "export", "svg", "-o", files["board_svg_bottom"], "--layers",
                   "B.Cu,B.SilkS,B.Mask,Edge.Cuts", "--mode-single", "--exclude-drawing-sheet",
                   "--fit-page-to-board", "--mirror", "--drill-shape-opt", "2", pcb], "board SVG export")
    if render:
        files["render_png"] = out / "ocellar_pcb-render-top.png"
        run_kicad_cli(["pcb", "render", "-o", files["render_png"], "--side", "top", "--width", "1200",
                       "--height", "1200", "--background", "opaque", "--quality", "high", pcb], "3D render")
        files["render_iso_png"] = out / "ocellar_pcb-render-iso.png"
        run_kicad_cli(["pcb", "render", "-o", files["render_iso_png"], "--side", "top", "--width", "1600",
                       "--height", "1000", "--background", "opaque", "--rotate", "-40,0,30",
                       "--perspective", "--zoom", "0.9", pcb], "3D render")
    if checks:
        files["erc_json"] = out / ERC_JSON
        run_erc(sch, files["erc_json"])
        files["drc_json"] = out / DRC_JSON
        run_drc(pcb, files["drc_json"])
    return files


def board_summary(pcb=DEFAULT_PCB, schematic=DEFAULT_SCHEMATIC, out_dir=BUILD_DIR / "ocellar_pcb",
                  run_checks=True):
    """What the report says about the board: size, layers, rules, ERC/DRC counts, pictures."""
    pcb, schematic = Path(pcb), Path(schematic)
    summary = {"kicad": kicad_version(), "schematic": str(schematic), "pcb": str(pcb)}
    summary.update(board_geometry(pcb))
    summary.update(design_rules(pcb.with_suffix(".kicad_pro")))
    parts = board_parts(pcb)
    summary["parts_on_board"] = sum(1 for p in parts.values() if not p["board_only"])
    summary["board_only"] = sorted(r for r, p in parts.items() if p["board_only"])
    if run_checks:
        erc = run_erc(schematic)
        drc = run_drc(pcb)
        summary["erc"] = {k: erc[k] for k in ("errors", "warnings", "exclusions")}
        summary["drc"] = {k: drc[k] for k in ("violations", "unconnected", "parity", "errors", "warnings",
                                              "exclusions")}
    out = Path(out_dir)
    pictures = {"schematic_pdf": out / "ocellar_pcb-schematic.pdf", "schematic_svg": out / "schematic_svg",
                "board_svg": out / "ocellar_pcb-top.svg", "board_svg_bottom": out / "ocellar_pcb-bottom.svg",
                "render_png": out / "ocellar_pcb-render-top.png",
                "render_iso_png": out / "ocellar_pcb-render-iso.png"}
    summary["pictures"] = {k: str(v) for k, v in pictures.items() if v.exists()}
    bom = out / "ocellar_pcb-bom.csv"
    if bom.exists():
        with bom.open(newline="") as fh:
            summary["bom_lines"] = sum(1 for _ in csv.DictReader(fh))
    return summary


def main(argv=None):
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] not in ("outputs", "summary"):
        print(__doc__.strip().splitlines()[-2].strip() + "\n" + __doc__.strip().splitlines()[-1].strip())
        return 2
    try:
        if argv[0] == "outputs":
            files = outputs(Path(argv[1]) if len(argv) > 1 else BUILD_DIR / "ocellar_pcb")
            for name, path in files.items():
                print(f"{name:18s} {path}")
            drc = json.loads(Path(files["drc_json"]).read_text())
            print(f"DRC: {len(drc['violations'])} violations, {len(drc['unconnected_items'])} unconnected, "
                  f"{len(drc['schematic_parity'])} parity issues")
        else:
            print(json.dumps(board_summary(), indent=2))
    except (KicadError, ValueFormatError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
