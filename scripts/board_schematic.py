#!/usr/bin/env python3
"""Design step: write the KiCad 9 project of the ocellar board (hardware/ocellar_pcb).

Writes the project file, the library tables, the local symbol library (TSL14S,
ISL28208) and the hierarchical schematic: root, photoreceptors, band-pass channel
(one file, four instances), estimator, reference and power, connector.

The committed files are the source of truth; this script is how they were first
made. Rerunning it overwrites them with the same bytes (UUIDs come from names), so
edit values in KiCad *or* here, not both. Run with any Python 3.11:

    python3 scripts/board_schematic.py
"""

import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from board_sexpr import find_symbol_block, fmt, stable_uuid, symbol_pins, transform  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
PROJ = ROOT / "hardware" / "ocellar_pcb"
NAME = "ocellar"
STOCK_SYM = Path("/usr/share/kicad/symbols")
REV = "A"
DATE = "2025-01-01"
ROOT_UUID = stable_uuid("sheet", "root")
GRID = 1.27

ISL_LIB = "${KIPRJMOD}/../../spice/models/isl28208.lib"
TSL_LIB = "${KIPRJMOD}/../../spice/models/tsl14s.lib"
FC_LIB = "${KIPRJMOD}/sim/flight_controller.lib"

FP_R = "Resistor_SMD:R_0603_1608Metric"
FP_C = "Capacitor_SMD:C_0603_1608Metric"
FP_CBP = "Capacitor_SMD:C_1206_3216Metric"
FP_U = "Package_SO:MSOP-8_3x3mm_P0.65mm"
FP_PD = "ocellar:TSL14S_Sidelooker_P2.54mm"
FP_J = "Connector_PinHeader_2.54mm:PinHeader_2x05_P2.54mm_Vertical"

SPEC_R = "0603 thick film 1 % 100 ppm/K"
SPEC_R_EST = "0603 thin film 0.1 % 25 ppm/K (matching sets the CMRR of the difference amplifiers)"
SPEC_C_DEC = "0603 X7R 25 V 10 %"
SPEC_C_BP = "1206 C0G/NP0 25 V 5 % (class 1: no DC-bias, ageing or piezo effect; see README)"


def font(size=1.27):
    return f"(font (size {fmt(size)} {fmt(size)}))"


# --------------------------------------------------------------------------- symbols

def effects(hide=False, justify=""):
    j = f" (justify {justify})" if justify else ""
    h = " (hide yes)" if hide else ""
    return f"(effects {font()}{j}{h})"


def lib_prop(name, value, x=0, y=0, rot=0, hide=False, justify=""):
    return (f'\t\t(property "{name}" "{value}"\n\t\t\t(at {fmt(x)} {fmt(y)} {rot})\n'
            f"\t\t\t{effects(hide, justify)}\n\t\t)\n")


def lib_pin(kind, x, y, rot, length, name, number):
    return (f"\t\t\t(pin {kind} line\n\t\t\t\t(at {fmt(x)} {fmt(y)} {rot})\n\t\t\t\t(length {fmt(length)})\n"
            f'\t\t\t\t(name "{name}" {effects()})\n\t\t\t\t(number "{number}" {effects()})\n\t\t\t)\n')


def stroke(width=0.254):
    return f"(stroke (width {fmt(width)}) (type default))"


def opamp_unit(unit, out, inn, inp):
    body = ("\t\t\t(polyline\n\t\t\t\t(pts (xy -5.08 5.08) (xy 5.08 0) (xy -5.08 -5.08) (xy -5.08 5.08))\n"
            f"\t\t\t\t{stroke()}\n\t\t\t\t(fill (type background))\n\t\t\t)\n")
    return (f'\t\t(symbol "ISL28208_{unit}_1"\n' + body
            + lib_pin("output", 7.62, 0, 180, 2.54, "~", out)
            + lib_pin("input", -7.62, 2.54, 0, 2.54, "-", inn)
            + lib_pin("input", -7.62, -2.54, 0, 2.54, "+", inp) + "\t\t)\n")


def isl28208_symbol():
    text = ('\t(symbol "ISL28208"\n\t\t(pin_names (offset 0.127))\n'
            "\t\t(exclude_from_sim no)\n\t\t(in_bom yes)\n\t\t(on_board yes)\n")
    text += lib_prop("Reference", "U", 0, 6.35, justify="left")
    text += lib_prop("Value", "ISL28208", 0, -6.35, justify="left")
    text += lib_prop("Footprint", FP_U, hide=True)
    text += lib_prop("Datasheet", "~", hide=True)
    text += lib_prop("Description", "Dual precision 40 V rail-to-rail-output op-amp, Intersil/Renesas "
                     "ISL28208 (MSOP-8 ISL28208FUZ), standard dual pinout 1 OUTA 2 INA- 3 INA+ 4 V- "
                     "5 INB+ 6 INB- 7 OUTB 8 V+", hide=True)
    text += lib_prop("Sim.Device", "SUBCKT", hide=True)
    text += lib_prop("Sim.Library", ISL_LIB, hide=True)
    text += lib_prop("Sim.Name", "ISL28208", hide=True)
    text += lib_prop("Sim.Pins", "1=outa 2=ina_n 3=ina_p 4=vee 5=inb_p 6=inb_n 7=outb 8=vcc", hide=True)
    text += lib_prop("ki_keywords", "dual opamp rail-to-rail output precision", hide=True)
    text += lib_prop("ki_fp_filters", "MSOP*3x3mm*P0.65mm* SOIC*3.9x4.9mm*P1.27mm*", hide=True)
    text += opamp_unit(1, "1", "2", "3")
    text += opamp_unit(2, "7", "6", "5")
    text += ('\t\t(symbol "ISL28208_3_1"\n'
             "\t\t\t(rectangle (start -3.81 -3.81) (end 1.27 3.81) " + stroke() + " (fill (type background)))\n"
             + lib_pin("power_in", -2.54, 7.62, 270, 3.81, "V+", "8")
             + lib_pin("power_in", -2.54, -7.62, 90, 3.81, "V-", "4") + "\t\t)\n")
    return text + "\t\t(embedded_fonts no)\n\t)\n"


def tsl14s_symbol():
    text = ('\t(symbol "TSL14S"\n\t\t(pin_names (offset 1.016))\n'
            "\t\t(exclude_from_sim no)\n\t\t(in_bom yes)\n\t\t(on_board yes)\n")
    text += lib_prop("Reference", "U", -5.08, 6.35, justify="left")
    text += lib_prop("Value", "TSL14S", -5.08, -6.35, justify="left")
    text += lib_prop("Footprint", FP_PD, hide=True)
    text += lib_prop("Datasheet", "~", hide=True)
    text += lib_prop("Description", "TAOS/ams TSL14S light-to-voltage converter, 3-lead sidelooker "
                     "(front view 1 GND, 2 VDD, 3 OUT); 5 MOhm on-chip feedback resistor", hide=True)
    text += lib_prop("Sim.Device", "SUBCKT", hide=True)
    text += lib_prop("Sim.Library", TSL_LIB, hide=True)
    text += lib_prop("Sim.Name", "TSL14S_FWD", hide=True)
    text += lib_prop("Sim.Pins", "1=gnd 2=vdd 3=out", hide=True)
    text += lib_prop("ki_keywords", "light sensor photodiode transimpedance TAOS ams", hide=True)
    text += lib_prop("ki_fp_filters", "TSL14S*", hide=True)
    arrow = ""
    for dy in (0.0, -1.778):
        arrow += (f"\t\t\t(polyline (pts (xy -8.89 {fmt(4.318 + dy)}) (xy -6.096 {fmt(2.286 + dy)})) "
                  f"{stroke(0.2)} (fill (type none)))\n"
                  f"\t\t\t(polyline (pts (xy -6.096 {fmt(2.286 + dy)}) (xy -6.858 {fmt(2.286 + dy)}) "
                  f"(xy -6.35 {fmt(2.921 + dy)}) (xy -6.096 {fmt(2.286 + dy)})) {stroke(0.2)} "
                  "(fill (type outline)))\n")
    text += ('\t\t(symbol "TSL14S_0_1"\n'
             f"\t\t\t(rectangle (start -5.08 3.81) (end 5.08 -3.81) {stroke()} (fill (type background)))\n"
             + arrow + "\t\t)\n")
    text += ('\t\t(symbol "TSL14S_1_1"\n'
             + lib_pin("power_in", 0, -7.62, 90, 3.81, "GND", "1")
             + lib_pin("power_in", 0, 7.62, 270, 3.81, "VDD", "2")
             + lib_pin("output", 7.62, 0, 180, 2.54, "OUT", "3") + "\t\t)\n")
    return text + "\t\t(embedded_fonts no)\n\t)\n"


LOCAL_SYMBOLS = {"ISL28208": isl28208_symbol(), "TSL14S": tsl14s_symbol()}


def write_symbol_library():
    body = "".join(LOCAL_SYMBOLS[k] for k in sorted(LOCAL_SYMBOLS))
    text = ("(kicad_symbol_lib\n\t(version 20241209)\n\t(generator \"kicad_symbol_editor\")\n"
            "\t(generator_version \"9.0\")\n" + body + ")\n")
    (PROJ / f"{NAME}.kicad_sym").write_text(text)


_STOCK_CACHE = {}


def library_block(lib_id):
    """Text of a symbol as stored in its library (local or stock)."""
    lib, name = lib_id.split(":")
    if lib == "ocellar":
        return LOCAL_SYMBOLS[name]
    if lib not in _STOCK_CACHE:
        _STOCK_CACHE[lib] = (STOCK_SYM / f"{lib}.kicad_sym").read_text()
    return find_symbol_block(_STOCK_CACHE[lib], name)


def embedded_block(lib_id):
    block = library_block(lib_id).strip("\t\n")
    name = lib_id.split(":")[1]
    block = block.replace(f'(symbol "{name}"', f'(symbol "{lib_id}"', 1)
    return "\n".join("\t\t" + line for line in block.splitlines()) + "\n"


# --------------------------------------------------------------------------- footprint

# TSL14S "S" sidelooker: the available datasheet pages (TAOS051E pp. 1-2) give the
# pinout but NOT the lead pitch, lead section or body depth. ASSUMED here, change
# them in one place and rerun (then reload footprints on the board):
TSL_PITCH = 2.54        # mm, lead pitch (assumption; 1.27 would mean a TO-92-like inline)
TSL_DRILL = 0.9         # mm, for leads of about 0.5 mm (assumption)
TSL_PAD = 1.6           # mm, pad diameter
TSL_BODY_W = 4.6        # mm, body width (student measurement on a TSL13S, secondary source)
TSL_BODY_D = 2.0        # mm, body depth front to back (assumption)
TSL_BODY_H = 4.6        # mm, body height (same source as the width)
TSL_STANDOFF = 1.0      # mm, body bottom above the board in the 3D model (assumption)
FP_TSL_NAME = "TSL14S_Sidelooker_P2.54mm"


def fp_line(x1, y1, x2, y2, layer, width, key):
    return (f"\t(fp_line\n\t\t(start {fmt(x1)} {fmt(y1)})\n\t\t(end {fmt(x2)} {fmt(y2)})\n"
            f"\t\t(stroke (width {fmt(width)}) (type solid))\n\t\t(layer \"{layer}\")\n"
            f"\t\t(uuid \"{stable_uuid('fp', key)}\")\n\t)\n")


def fp_rect(x1, y1, x2, y2, layer, width, key):
    return (fp_line(x1, y1, x2, y1, layer, width, key + "t") + fp_line(x2, y1, x2, y2, layer, width, key + "r")
            + fp_line(x2, y2, x1, y2, layer, width, key + "b") + fp_line(x1, y2, x1, y1, layer, width, key + "l"))


def fp_text_prop(name, value, x, y, layer, hide=False, size=1.0):
    h = "\t\t(hide yes)\n" if hide else ""
    return (f"\t(property \"{name}\" \"{value}\"\n\t\t(at {fmt(x)} {fmt(y)} 0)\n\t\t(layer \"{layer}\")\n{h}"
            f"\t\t(uuid \"{stable_uuid('fp', name)}\")\n"
            f"\t\t(effects (font (size {fmt(size)} {fmt(size)}) (thickness 0.15)))\n\t)\n")


def tsl_footprint():
    """Footprint text: origin at pin 2, the window (front face) towards -y.

    Seen from the front (looking at the window) the pins read 1 GND, 2 VDD, 3 OUT
    from left to right; from above, with the window up, that puts pin 1 at +x.
    """
    p, w2, d2 = TSL_PITCH, TSL_BODY_W / 2, TSL_BODY_D / 2
    descr = (f"TAOS/ams TSL14S (also TSL12S/TSL13S) 3-lead sidelooker, window towards -y. "
             f"ASSUMED lead pitch {TSL_PITCH} mm, drill {TSL_DRILL} mm, body depth {TSL_BODY_D} mm: "
             "the mechanical page of TAOS051E was not available; check before ordering")
    text = (f"(footprint \"{FP_TSL_NAME}\"\n\t(version 20241229)\n\t(generator \"pcbnew\")\n"
            "\t(generator_version \"9.0\")\n\t(layer \"F.Cu\")\n"
            f"\t(descr \"{descr}\")\n\t(tags \"TSL14S TSL13S TSL12S TAOS ams light sensor sidelooker\")\n")
    text += fp_text_prop("Reference", "REF**", 0, d2 + 1.9, "F.SilkS")
    text += fp_text_prop("Value", FP_TSL_NAME, 0, d2 + 3.2, "F.Fab")
    text += fp_text_prop("Datasheet", "", 0, 0, "F.Fab", hide=True)
    text += fp_text_prop("Description", "", 0, 0, "F.Fab", hide=True)
    text += "\t(attr through_hole)\n"
    # fabrication outline, window and pin 1 mark
    text += fp_rect(-w2, -d2, w2, d2, "F.Fab", 0.1, "fab")
    text += fp_line(-1.0, -d2 - 0.3, 1.0, -d2 - 0.3, "F.Fab", 0.1, "fabwin")
    # silkscreen: the front (window) and back faces of the body; the sides would cross pads 1 and 3
    text += fp_line(-w2 - 0.12, -d2 - 0.12, w2 + 0.12, -d2 - 0.12, "F.SilkS", 0.12, "silkf")
    text += fp_line(-w2 - 0.12, d2 + 0.12, w2 + 0.12, d2 + 0.12, "F.SilkS", 0.12, "silkb")
    text += fp_line(p + 0.2, d2 + 0.5, p + 1.2, d2 + 0.5, "F.SilkS", 0.12, "pin1")
    cx = max(w2, p + TSL_PAD / 2) + 0.25
    text += fp_rect(-cx, -d2 - 0.55, cx, max(d2, TSL_PAD / 2) + 0.25, "F.CrtYd", 0.05, "crt")
    for num, x in (("1", p), ("2", 0.0), ("3", -p)):
        shape = "roundrect" if num == "1" else "circle"
        rr = "\t\t(roundrect_rratio 0.25)\n" if num == "1" else ""
        text += (f"\t(pad \"{num}\" thru_hole {shape}\n\t\t(at {fmt(x)} 0)\n\t\t(size {fmt(TSL_PAD)} {fmt(TSL_PAD)})\n"
                 f"\t\t(drill {fmt(TSL_DRILL)})\n\t\t(layers \"*.Cu\" \"*.Mask\")\n{rr}"
                 "\t\t(remove_unused_layers no)\n"
                 f"\t\t(uuid \"{stable_uuid('fp', 'pad', num)}\")\n\t)\n")
    text += ("\t(embedded_fonts no)\n"
             f"\t(model \"${{KIPRJMOD}}/ocellar.3dshapes/{FP_TSL_NAME}.wrl\"\n"
             "\t\t(offset (xyz 0 0 0))\n\t\t(scale (xyz 1 1 1))\n\t\t(rotate (xyz 0 0 0))\n\t)\n)\n")
    return text


def vrml_box(x1, y1, z1, x2, y2, z2, color):
    """A VRML 2 box (KiCad reads VRML in units of 0.1 inch); corners in mm, y up on the board."""
    u = 2.54
    cx, cy, cz = (x1 + x2) / 2 / u, (y1 + y2) / 2 / u, (z1 + z2) / 2 / u
    sx, sy, sz = abs(x2 - x1) / u, abs(y2 - y1) / u, abs(z2 - z1) / u
    r, g, b, t = color
    return (f"Transform {{ translation {cx:.4f} {cy:.4f} {cz:.4f} children [ Shape {{\n"
            f"  appearance Appearance {{ material Material {{ diffuseColor {r} {g} {b} transparency {t} }} }}\n"
            f"  geometry Box {{ size {sx:.4f} {sy:.4f} {sz:.4f} }} }} ] }}\n")


def tsl_vrml():
    """Stand-in 3D body: clear package, a dark die, leads, the lens on the window side (-y in the
    footprint is +y in the model, whose y axis points up the screen)."""
    w2, d, h, z0, p = TSL_BODY_W / 2, TSL_BODY_D, TSL_BODY_H, TSL_STANDOFF, TSL_PITCH
    parts = [vrml_box(-w2, -d / 2, z0, w2, d / 2, z0 + h, (0.75, 0.82, 0.9, 0.35)),
             vrml_box(-0.4, -0.2, z0 + h / 2 - 0.4, 0.4, 0.2, z0 + h / 2 + 0.4, (0.1, 0.1, 0.1, 0)),
             vrml_box(-1.0, d / 2, z0 + h / 2 - 1.0, 1.0, d / 2 + 0.5, z0 + h / 2 + 1.0, (0.85, 0.9, 1.0, 0.2))]
    for x in (-p, 0.0, p):
        parts.append(vrml_box(x - 0.25, -0.25, -1.5, x + 0.25, 0.25, z0, (0.8, 0.8, 0.8, 0)))
    return "#VRML V2.0 utf8\n# TSL14S stand-in model written by scripts/board_schematic.py (dimensions assumed)\n" + "".join(parts)


def write_footprint_library():
    pretty = PROJ / "ocellar.pretty"
    pretty.mkdir(exist_ok=True)
    (pretty / f"{FP_TSL_NAME}.kicad_mod").write_text(tsl_footprint())
    shapes = PROJ / "ocellar.3dshapes"
    shapes.mkdir(exist_ok=True)
    (shapes / f"{FP_TSL_NAME}.wrl").write_text(tsl_vrml())


# --------------------------------------------------------------------------- sheets

OUTWARD = {0: (-1, 0), 90: (0, -1), 180: (1, 0), 270: (0, 1)}   # from pin angle (lib, y up)


class Sheet:
    """One .kicad_sch file and the instance paths it is used at."""

    def __init__(self, file, title, paths, comment=""):
        self.file, self.title, self.paths, self.comment = file, title, paths, comment
        self.lib_ids, self.items = [], []
        self.count = 0

    def uid(self, *key):
        self.count += 1
        return stable_uuid(self.file, *key, self.count)

    def use(self, lib_id):
        if lib_id not in self.lib_ids:
            self.lib_ids.append(lib_id)

    # -- primitives
    def wire(self, x1, y1, x2, y2):
        self.items.append(f"\t(wire\n\t\t(pts (xy {fmt(x1)} {fmt(y1)}) (xy {fmt(x2)} {fmt(y2)}))\n"
                          f"\t\t(stroke (width 0) (type default))\n\t\t(uuid \"{self.uid('w')}\")\n\t)\n")

    def path(self, *points):
        """Wires through ``points`` (one segment per pair)."""
        for (x1, y1), (x2, y2) in zip(points, points[1:]):
            self.wire(x1, y1, x2, y2)

    def junction(self, x, y):
        self.items.append(f"\t(junction\n\t\t(at {fmt(x)} {fmt(y)})\n\t\t(diameter 0)\n"
                          f"\t\t(color 0 0 0 0)\n\t\t(uuid \"{self.uid('j')}\")\n\t)\n")

    def text(self, x, y, body, size=1.27):
        body = body.replace('"', '\\"').replace("\n", "\\n")
        self.items.append(f'\t(text "{body}"\n\t\t(exclude_from_sim yes)\n\t\t(at {fmt(x)} {fmt(y)} 0)\n'
                          f"\t\t(effects {font(size)} (justify left top))\n\t\t(uuid \"{self.uid('t')}\")\n\t)\n")

    def label(self, kind, name, x, y, direction):
        """A label whose anchor is (x, y), its text running ``direction`` (dx, dy)."""
        rot = {(1, 0): 0, (0, -1): 90, (-1, 0): 180, (0, 1): 270}[direction]
        if kind == "L":
            just = "left bottom" if rot in (0, 90) else "right bottom"
            self.items.append(f'\t(label "{name}"\n\t\t(at {fmt(x)} {fmt(y)} {rot})\n'
                              f"\t\t(effects {font()} (justify {just}))\n\t\t(uuid \"{self.uid('l', name)}\")\n\t)\n")
        elif kind in ("G", "H"):
            just = "left" if rot in (0, 90) else "right"
            tag = "global_label" if kind == "G" else "hierarchical_label"
            shape = "passive" if kind == "G" else ("input" if name == "in" else "output")
            extra = ""
            if kind == "G":
                extra = (f'\t\t(property "Intersheetrefs" "${{INTERSHEET_REFS}}"\n\t\t\t(at {fmt(x)} {fmt(y)} 0)\n'
                         f"\t\t\t{effects(True)}\n\t\t)\n")
            self.items.append(f'\t({tag} "{name}"\n\t\t(shape {shape})\n\t\t(at {fmt(x)} {fmt(y)} {rot})\n'
                              f"\t\t(effects {font()} (justify {just}))\n\t\t(uuid \"{self.uid('g', name)}\")\n"
                              + extra + "\t)\n")
        else:
            raise ValueError(kind)

    def power(self, net, x, y, direction):
        lib_id = "power:GND" if net == "GND" else f"power:{net}"
        up = {(0, -1): 0, (-1, 0): 90, (0, 1): 180, (1, 0): 270}[direction]
        rot = up if net != "GND" else (up + 180) % 360
        refs = [(next_power_ref(), 1) for _ in self.paths]
        self.part(lib_id, refs, net, x, y, rot, power=True,
                  value_at=(x + 5.08 * direction[0], y + 5.08 * direction[1]))

    # -- a placed symbol, with a stub and a label or power symbol on each pin given in nets
    def part(self, lib_id, refs, value, x, y, rot=0, footprint="", fields=None, nets=None,
             power=False, stub=2.54, value_at=None, show_value=True, fields_at="split"):
        self.use(lib_id)
        block = library_block(lib_id)
        pins = symbol_pins(block)
        unit = refs[0][1]
        my_pins = {num: p for (u, num), p in pins.items() if u in (0, unit)}
        all_units = sorted({u for (u, _) in pins if u})
        uid = self.uid("sym", refs[0][0])
        ref0 = refs[0][0]
        props = []

        def prop(name, val, px, py, hide=False, justify="", angle=0):
            val = val.replace('"', '\\"')
            props.append(f'\t\t(property "{name}" "{val}"\n\t\t\t(at {fmt(px)} {fmt(py)} {angle})\n'
                         f"\t\t\t{effects(hide, justify)}\n\t\t)\n")

        vertical = rot in (90, 270)
        if power:
            prop("Reference", ref0, x, y, hide=True)
            vx, vy = value_at or (x, y - 3.81)
            prop("Value", value, vx, vy, hide=lib_id == "power:PWR_FLAG")
        elif lib_id.startswith("ocellar:ISL"):
            prop("Reference", ref0, x + 1.27, y - 6.35, justify="left")
            prop("Value", value, x + 1.27, y + 6.35, justify="left")
        elif lib_id.startswith("ocellar:TSL"):
            prop("Reference", ref0, x + 6.35, y - 5.08, justify="left")
            prop("Value", value, x + 6.35, y + 5.08, justify="left")
        elif lib_id.startswith("Connector"):
            prop("Reference", ref0, x + 1.27, y - 8.89)
            prop("Value", value, x + 1.27, y + 8.89)
        elif vertical:
            # a field's angle is stored in the symbol's frame: rot keeps the text horizontal
            ry, vy = {"split": (-2.54, 2.54), "above": (-3.81, -2.16), "below": (2.16, 3.81)}[fields_at]
            prop("Reference", ref0, x, y + ry, angle=rot)
            prop("Value", value, x, y + vy, hide=not show_value, angle=rot)
        else:
            prop("Reference", ref0, x + 2.54, y - 1.27, justify="left")
            prop("Value", value, x + 2.54, y + 1.27, justify="left", hide=not show_value)
        prop("Footprint", footprint, x, y, hide=True)
        prop("Datasheet", "~", x, y, hide=True)
        for name, val in (fields or {}).items():
            prop(name, val, x, y, hide=True)
        pin_lines = "".join(f'\t\t(pin "{num}"\n\t\t\t(uuid "{stable_uuid(uid, "pin", num)}")\n\t\t)\n'
                            for num in sorted(my_pins, key=lambda n: int(n)))
        inst = "".join(f'\t\t\t\t(path "{path}"\n\t\t\t\t\t(reference "{ref}")\n\t\t\t\t\t(unit {u})\n\t\t\t\t)\n'
                       for path, (ref, u) in zip(self.paths, refs))
        flags = "(in_bom no)\n\t\t(on_board no)" if power else "(in_bom yes)\n\t\t(on_board yes)"
        self.items.append(f'\t(symbol\n\t\t(lib_id "{lib_id}")\n\t\t(at {fmt(x)} {fmt(y)} {rot})\n'
                          f"\t\t(unit {unit})\n\t\t(exclude_from_sim no)\n\t\t{flags}\n\t\t(dnp no)\n"
                          f'\t\t(uuid "{uid}")\n' + "".join(props) + pin_lines
                          + f'\t\t(instances\n\t\t\t(project "{NAME}"\n{inst}\t\t\t)\n\t\t)\n\t)\n')
        SYMBOLS.append((self, lib_id, refs, value, uid, all_units))
        ends = {}
        for num, (px, py, pa) in my_pins.items():
            ex, ey = transform(px, py, x, y, rot)
            ends[num] = (ex, ey)
            spec = (nets or {}).get(num)
            if not spec:
                continue
            odx, ody = OUTWARD[int(pa) % 360]
            # rotate the outward direction with the symbol, then flip y for the sheet
            wx, wy = transform(odx, ody, 0, 0, rot)
            d = (int(round(wx)), int(round(wy)))
            sx, sy = ex + stub * d[0], ey + stub * d[1]
            self.wire(ex, ey, sx, sy)
            kind, name = spec.split(":", 1)
            if kind == "P":
                self.power(name, sx, sy, d)
            else:
                self.label(kind, name, sx, sy, d)
        return ends

    def sheet(self, name, file, x, y, w, h, pins, page):
        """A sheet symbol; pins = [(name, 'input'|'output', side 'L'|'R', dy, label spec)]."""
        uid = SHEET_UUIDS[name]
        lines = [f"\t(sheet\n\t\t(at {fmt(x)} {fmt(y)})\n\t\t(size {fmt(w)} {fmt(h)})\n"
                 "\t\t(exclude_from_sim no)\n\t\t(in_bom yes)\n\t\t(on_board yes)\n\t\t(dnp no)\n"
                 "\t\t(fields_autoplaced yes)\n\t\t(stroke (width 0.1524) (type solid))\n"
                 "\t\t(fill (color 0 0 0 0.0000))\n"
                 f'\t\t(uuid "{uid}")\n'
                 f'\t\t(property "Sheetname" "{name}"\n\t\t\t(at {fmt(x)} {fmt(y - 0.7116)} 0)\n'
                 f"\t\t\t{effects(False, 'left bottom')}\n\t\t)\n"
                 f'\t\t(property "Sheetfile" "{file}"\n\t\t\t(at {fmt(x)} {fmt(y + h + 0.5846)} 0)\n'
                 f"\t\t\t{effects(False, 'left top')}\n\t\t)\n"]
        for pname, ptype, side, dy, spec in pins:
            px = x if side == "L" else x + w
            prot = 180 if side == "L" else 0
            just = "left" if side == "L" else "right"
            lines.append(f'\t\t(pin "{pname}" {ptype}\n\t\t\t(at {fmt(px)} {fmt(y + dy)} {prot})\n'
                         f"\t\t\t{effects(False, just)}\n\t\t\t(uuid \"{stable_uuid(uid, 'pin', pname)}\")\n\t\t)\n")
            d = (-1, 0) if side == "L" else (1, 0)
            sx = px + 5.08 * d[0]
            self.wire(px, y + dy, sx, y + dy)
            kind, lname = spec.split(":", 1)
            self.label(kind, lname, sx, y + dy, d)
        lines.append(f'\t\t(instances\n\t\t\t(project "{NAME}"\n\t\t\t\t(path "/{ROOT_UUID}"\n'
                     f'\t\t\t\t\t(page "{page}")\n\t\t\t\t)\n\t\t\t)\n\t\t)\n\t)\n')
        self.items.append("".join(lines))

    def render(self, page, is_root=False):
        libs = "".join(embedded_block(lib_id) for lib_id in sorted(self.lib_ids))
        tb = (f'\t(title_block\n\t\t(title "{self.title}")\n\t\t(date "{DATE}")\n\t\t(rev "{REV}")\n'
              '\t\t(company "bioflight")\n'
              '\t\t(comment 1 "Ocellar rate sensor, 4 TSL14S, single 5 V supply, mid-rail reference")\n'
              f'\t\t(comment 2 "{self.comment}")\n\t)\n')
        head = (f"(kicad_sch\n\t(version 20250114)\n\t(generator \"eeschema\")\n\t(generator_version \"9.0\")\n"
                f"\t(uuid \"{ROOT_UUID if is_root else stable_uuid('file', self.file)}\")\n"
                f"\t(paper \"A4\")\n" + tb + "\t(lib_symbols\n" + libs + "\t)\n")
        tail = ""
        if is_root:
            tail = '\t(sheet_instances\n\t\t(path "/"\n\t\t\t(page "1")\n\t\t)\n\t)\n'
        return head + "".join(self.items) + tail + "\t(embedded_fonts no)\n)\n"


SYMBOLS = []
_power_count = [0]


def next_power_ref():
    _power_count[0] += 1
    return f"#PWR{_power_count[0]:03d}"


SHEET_NAMES = ["photoreceptors", "bandpass_fwd", "bandpass_aft", "bandpass_right", "bandpass_left",
               "estimator", "reference_power", "connector"]
SHEET_UUIDS = {n: stable_uuid("sheet", n) for n in SHEET_NAMES}
CHANNELS = ("fwd", "aft", "right", "left")
# band-pass op-amp of each channel: (reference, unit); U1 serves fwd + right, U2 aft + left
BP_AMP = {"fwd": ("U1", 1), "right": ("U1", 2), "aft": ("U2", 1), "left": ("U2", 2)}
BP_REFS = {"fwd": ("R1", "R2", "C5", "C6"), "aft": ("R3", "R4", "C7", "C8"),
           "right": ("R5", "R6", "C9", "C10"), "left": ("R7", "R8", "C11", "C12")}


PINS = {1: {"out": "1", "inn": "2", "inp": "3"}, 2: {"out": "7", "inn": "6", "inp": "5"}}


def path_of(sheet_name):
    return f"/{ROOT_UUID}/{SHEET_UUIDS[sheet_name]}"


def u_fields(role):
    return {"Sim.Device": "SUBCKT", "Sim.Library": ISL_LIB, "Sim.Name": "ISL28208",
            "Sim.Pins": "1=outa 2=ina_n 3=ina_p 4=vee 5=inb_p 6=inb_n 7=outb 8=vcc",
            "Role": role, "Spec": "ISL28208FUZ (MSOP-8)"}


def r_fields(role, spec=SPEC_R):
    return {"Role": role, "Spec": spec}


def build_photoreceptors():
    sh = Sheet("photoreceptors.kicad_sch", "Photoreceptors: 4 TSL14S",
               [path_of("photoreceptors")], "Light enters the SPICE models through nodes light_fwd .. light_left")
    for k, ch in enumerate(CHANNELS):
        x = 45.72 + 55.88 * k
        y = 88.9
        ref = f"U{5 + k}"
        sh.part("ocellar:TSL14S", [(ref, 1)], "TSL14S", x, y, 0, FP_PD,
                {"Sim.Device": "SUBCKT", "Sim.Library": TSL_LIB, "Sim.Name": f"TSL14S_{ch.upper()}",
                 "Sim.Pins": "1=gnd 2=vdd 3=out", "Role": f"PD_{ch.upper()}",
                 "Spec": f"TSL14S (Pb-free: TSL14SLF), sidelooker, window looking {ch.upper()}"},
                {"1": "P:GND", "2": "P:VCC", "3": f"G:pd_{ch}"})
        sh.part("Device:C", [(f"C{1 + k}", 1)], "100n", x - 17.78, y, 0, FP_C,
                {"Role": "DECOUPLING", "Spec": SPEC_C_DEC}, {"1": "P:VCC", "2": "P:GND"})
        sh.text(x - 17.78, y + 20.32, f"{ch.upper()}: window at the\n{ch} board edge")
    sh.text(25.4, 30.48,
            "TSL14S light-to-voltage converters (photodiode + 5 MOhm transimpedance amplifier).\n"
            "Output = dark voltage + about 16 mV per uW/cm^2 at 640 nm.  Each has its own 100 nF decoupling.\n"
            "SPICE: Sim.Name TSL14S_FWD/AFT/RIGHT/LEFT (spice/models/tsl14s.lib) read the irradiance\n"
            "from the simulation-only nodes light_fwd .. light_left, which a test bench drives.", 1.5)
    return sh


def build_bandpass():
    paths = [path_of(f"bandpass_{ch}") for ch in CHANNELS]
    sh = Sheet("bandpass.kicad_sch", "Band-pass channel (3.3), used 4 times", paths,
               "wL = 1/(Rf Cf), wH = 1/(Rs Cs), wo = 1/(Rf Cs)")
    y = 99.06
    rs = sh.part("Device:R", [(BP_REFS[c][0], 1) for c in CHANNELS], "1.1k", 113.03, y, 90, FP_R,
                 r_fields("RS"))
    cs = sh.part("Device:C", [(BP_REFS[c][2], 1) for c in CHANNELS], "1u", 125.73, y, 90, FP_CBP,
                 {"Role": "CS", "Spec": SPEC_C_BP})
    rf = sh.part("Device:R", [(BP_REFS[c][1], 1) for c in CHANNELS], "20k", 152.4, 88.9, 90, FP_R,
                 r_fields("RF"))
    cf = sh.part("Device:C", [(BP_REFS[c][3], 1) for c in CHANNELS], "0.47u", 152.4, 78.74, 90, FP_CBP,
                 {"Role": "CF", "Spec": SPEC_C_BP})
    amp = sh.part("ocellar:ISL28208", [BP_AMP[c] for c in CHANNELS], "ISL28208", 152.4, 101.6, 0, FP_U,
                  u_fields("BP_AMP"), {"3": "G:vref"})
    # the unit placed varies with the instance (U1A, U1B, U2A, U2B); units 1 and 2 share
    # the pin geometry, so the wiring below holds for both.
    xin, xnode, xout, xlab = 101.6, 137.16, 167.64, 177.8
    sh.label("H", "in", xin, y, (-1, 0))
    sh.wire(xin, y, *rs["1"])
    sh.wire(*rs["2"], *cs["1"])
    sh.wire(*cs["2"], xnode, y)
    sh.wire(xnode, y, *amp["2"])
    sh.junction(xnode, y)
    sh.wire(xnode, y, xnode, 88.9)
    sh.wire(xnode, 88.9, xnode, 78.74)
    sh.junction(xnode, 88.9)
    sh.wire(xnode, 88.9, *rf["1"])
    sh.wire(xnode, 78.74, *cf["1"])
    sh.wire(*rf["2"], xout, 88.9)
    sh.wire(*cf["2"], xout, 78.74)
    sh.wire(xout, 78.74, xout, 88.9)
    sh.wire(xout, 88.9, xout, 101.6)
    sh.junction(xout, 88.9)
    sh.wire(*amp["1"], xout, 101.6)
    sh.wire(xout, 101.6, xlab, 101.6)
    sh.junction(xout, 101.6)
    sh.label("H", "out", xlab, 101.6, (1, 0))
    sh.text(101.6, 121.92,
            "Inverting band-pass (3.3):  Vo/Vi = -s Cs Rf / (s^2 Cf Rf Cs Rs + s (Cf Rf + Cs Rs) + 1)\n"
            "Table 3.1: Rs = Rb1 = 1.1k, Rf = Rb2 = 20k, Cs = Cb1 = 1u, Cf = Cb2 = 0.47u:\n"
            "wL = 106 rad/s, wH = 909 rad/s, wo = 50 rad/s.  Outputs are referred to vref (2.5 V).\n"
            "Cs and Cf are C0G/NP0 (class 1): the poles move with the capacitance, and X7R would\n"
            "add DC-bias loss on Cs, temperature drift, ageing and vibration pick-up (piezo effect).\n"
            "Field Role (RS, CS, RF, CF) maps each part to the analysis keys of spice/stages/values.inc.",
            1.5)
    return sh


def diff_amp(sh, x, y, name, amp, unit, v1, v2, out, refs, role):
    """Difference amplifier (3.5) drawn with wires; op-amp at (x, y)."""
    est = SPEC_R_EST
    pins = sh.part("ocellar:ISL28208", [(amp, unit)], "ISL28208", x, y, 0, FP_U, u_fields(f"{name.upper()}_AMP"))
    inn, inp, o = pins[PINS[unit]["inn"]], pins[PINS[unit]["inp"]], pins[PINS[unit]["out"]]
    r1 = sh.part("Device:R", [(refs[0], 1)], "1k", x - 20.32, y - 2.54, 90, FP_R, r_fields(f"{role}1", est),
                 {"1": f"G:{v1}"}, fields_at="above")
    r2 = sh.part("Device:R", [(refs[1], 1)], "1k", x, y - 10.16, 90, FP_R, r_fields(f"{role}2", est))
    r3 = sh.part("Device:R", [(refs[2], 1)], "1k", x - 20.32, y + 2.54, 90, FP_R, r_fields(f"{role}3", est),
                 {"1": f"G:{v2}"}, fields_at="below")
    r4 = sh.part("Device:R", [(refs[3], 1)], "1k", x - 12.7, y + 8.89, 0, FP_R, r_fields(f"{role}4", est),
                 {"2": "G:vref"})
    xn, xo = x - 12.7, x + 12.7
    sh.path(r1["2"], (xn, y - 2.54))
    sh.path((xn, y - 2.54), inn)
    sh.path((xn, y - 2.54), (xn, y - 10.16), r2["1"])
    sh.junction(xn, y - 2.54)
    sh.label("L", f"{name}_n", xn, y - 2.54, (1, 0))
    sh.path(r3["2"], (xn, y + 2.54))
    sh.path((xn, y + 2.54), inp)
    sh.path((xn, y + 2.54), r4["1"])
    sh.junction(xn, y + 2.54)
    sh.label("L", f"{name}_p", xn, y + 2.54, (1, 0))
    sh.path(r2["2"], (xo, y - 10.16), (xo, y))
    sh.path(o, (xo, y))
    sh.path((xo, y), (xo + 5.08, y))
    sh.junction(xo, y)
    sh.label("G", out, xo + 5.08, y, (1, 0))


def build_estimator():
    sh = Sheet("estimator.kicad_sch", "Estimator: roll, pitch, common mode",
               [path_of("estimator")], "p_hat - vref = bp_right - bp_left;  q_hat - vref = bp_aft - bp_fwd")
    blocks = [("roll", "U3", 1, "bp_left", "bp_right", "p_hat", ("R9", "R10", "R11", "R12"), "RC", 53.34),
              ("pitch", "U3", 2, "bp_fwd", "bp_aft", "q_hat", ("R13", "R14", "R15", "R16"), "RP", 99.06)]
    for name, uref, unit, v1, v2, out, refs, role, y in blocks:
        diff_amp(sh, 76.2, y, name, uref, unit, v1, v2, out, refs, role)
        sh.text(119.38, y - 10.16,
                f"{name}: R1 = {refs[0]} from V1 = {v1}, R2 = {refs[1]} feedback,\n"
                f"R3 = {refs[2]} from V2 = {v2}, R4 = {refs[3]} to vref (Role {role}1..{role}4).\n"
                f"{out} - vref = (R2+R1) R4/((R3+R4) R1) (V2 - vref) - R2/R1 (V1 - vref)   (3.5)\n"
                "equal weights when R3/R4 = R1/R2 (3.6).", 1.27)
    # spare amplifier: inverting summer of the four channels = common mode
    x, y = 76.2, 165.1
    pins = sh.part("ocellar:ISL28208", [("U4", 1)], "ISL28208", x, y, 0, FP_U, u_fields("CM_AMP"), {"3": "G:vref"})
    xb, xn, xo = x - 15.24, x - 12.7, x + 12.7
    rows = [y - 2.54 - 7.62 * k for k in range(4)]
    for k, ch in enumerate(CHANNELS):
        r = sh.part("Device:R", [(f"R{17 + k}", 1)], "10k", x - 27.94, rows[k], 90, FP_R, r_fields("RCMI"),
                    {"1": f"G:bp_{ch}"})
        sh.path(r["2"], (xb, rows[k]))
        if k:
            sh.path((xb, rows[k]), (xb, rows[k - 1]))
        if 0 < k < 3:
            sh.junction(xb, rows[k])
    sh.junction(xb, rows[0])
    sh.path((xb, rows[0]), (xn, rows[0]))
    sh.path((xn, rows[0]), pins["2"])
    sh.junction(xn, rows[0])
    sh.label("L", "cm_sum", xn, rows[0], (1, 0))
    rf = sh.part("Device:R", [("R21", 1)], "2.49k", x, y - 12.7, 90, FP_R, r_fields("RCMF"))
    sh.path((xn, rows[0]), (xn, y - 12.7), rf["1"])
    sh.path(rf["2"], (xo, y - 12.7), (xo, y))
    sh.path(pins["1"], (xo, y))
    sh.path((xo, y), (xo + 5.08, y))
    sh.junction(xo, y)
    sh.label("G", "cm", xo + 5.08, y, (1, 0))
    sh.text(119.38, y - 10.16,
            "Spare amplifier (U4A): inverting summer of the four band-pass outputs,\n"
            "cm - vref = -(RCMF/RCMI) sum(bp_i - vref) = -0.249 sum(bp_i - vref).\n"
            "Carries what the difference amplifiers reject: heave and whole-scene flicker.\n"
            "RCMF = 2.49k (E96) instead of 2.5k: the analysis reads the value from here.", 1.27)
    return sh


def build_reference_power():
    sh = Sheet("reference_power.kicad_sch", "Mid-rail reference and op-amp supplies",
               [path_of("reference_power")], "vref = V(VCC) RREF2/(RREF1+RREF2), buffered by U4B")
    r1 = sh.part("Device:R", [("R22", 1)], "100k", 50.8, 55.88, 0, FP_R, r_fields("RREF1"), {"1": "P:VCC"})
    r2 = sh.part("Device:R", [("R23", 1)], "100k", 50.8, 71.12, 0, FP_R, r_fields("RREF2"), {"2": "P:GND"})
    c = sh.part("Device:C", [("C13", 1)], "1u", 63.5, 71.12, 0, FP_C,
                {"Role": "CREF", "Spec": "0603 X7R 25 V 10 % (sets only the reference noise corner)"},
                {"2": "P:GND"})
    amp = sh.part("ocellar:ISL28208", [("U4", 2)], "ISL28208", 88.9, 60.96, 0, FP_U, u_fields("VREF_AMP"))
    node = (50.8, 63.5)
    sh.path(r1["2"], node)
    sh.path(node, r2["1"])
    sh.junction(*node)
    sh.path(node, (63.5, 63.5))
    sh.path((63.5, 63.5), c["1"])
    sh.path((63.5, 63.5), amp["5"])
    sh.junction(63.5, 63.5)
    sh.label("L", "vdiv", 63.5, 63.5, (1, 0))
    sh.path(amp["6"], (78.74, 58.42), (78.74, 53.34), (99.06, 53.34), (99.06, 60.96))
    sh.path(amp["7"], (99.06, 60.96))
    sh.path((99.06, 60.96), (104.14, 60.96))
    sh.junction(99.06, 60.96)
    sh.label("G", "vref", 104.14, 60.96, (1, 0))
    sh.text(129.54, 55.88,
            "Single 5 V supply: the signals swing about vref = 2.5 V.\n"
            "RREF1/RREF2 halve the supply, CREF filters the divider\n"
            "(tau = 50 ms), U4B buffers it.  vref feeds every non-inverting\n"
            "input of the band-pass channels and the R4 of both difference\n"
            "amplifiers, and goes to the connector for the ADC.", 1.27)
    for k in range(4):
        x = 40.64 + 50.8 * k
        sh.part("ocellar:ISL28208", [(f"U{k + 1}", 3)], "ISL28208", x, 134.62, 0, FP_U,
                u_fields("SUPPLY_UNIT"), {"8": "P:VCC", "4": "P:GND"})
        sh.part("Device:C", [(f"C{14 + k}", 1)], "100n", x + 15.24, 134.62, 0, FP_C,
                {"Role": "DECOUPLING", "Spec": SPEC_C_DEC}, {"1": "P:VCC", "2": "P:GND"})
    sh.text(30.48, 154.94, "100 nF on the V+ pin of each ISL28208, placed next to pin 8.", 1.27)
    return sh


def build_connector():
    sh = Sheet("connector.kicad_sch", "Connector to the flight controller",
               [path_of("connector")], "Simulated as the flight controller: a 5 V source, ADC inputs open")
    sh.part("Connector_Generic:Conn_02x05_Odd_Even", [("J1", 1)], "FC", 101.6, 88.9, 0, FP_J,
            {"Sim.Device": "SUBCKT", "Sim.Library": FC_LIB, "Sim.Name": "OCELLAR_FC",
             "Sim.Pins": "1=vcc 2=gnd 3=p_hat 4=q_hat 5=vref 6=cm 7=bp_fwd 8=bp_aft 9=bp_right 10=bp_left",
             "Sim.Params": "VSUP=5", "Role": "CONNECTOR",
             "Spec": "2x5 pin header 2.54 mm, vertical"},
            {"1": "P:VCC", "2": "P:GND", "3": "G:p_hat", "4": "G:q_hat", "5": "G:vref", "6": "G:cm",
             "7": "G:bp_fwd", "8": "G:bp_aft", "9": "G:bp_right", "10": "G:bp_left"})
    sh.part("Device:C", [("C18", 1)], "10u", 71.12, 88.9, 0, FP_C,
            {"Role": "BULK", "Spec": "0603 X5R 10 V 20 %"}, {"1": "P:VCC", "2": "P:GND"})
    sh.part("power:PWR_FLAG", [("#FLG01", 1)], "PWR_FLAG", 55.88, 81.28, 180, "", {},
            {"1": "P:VCC"}, power=True)
    sh.part("power:PWR_FLAG", [("#FLG02", 1)], "PWR_FLAG", 55.88, 96.52, 0, "", {},
            {"1": "P:GND"}, power=True)
    sh.text(127, 71.12,
            "J1 pinout (odd pins left column):\n"
            "1 VCC (+5 V) in     2 GND\n"
            "3 p_hat (roll)      4 q_hat (pitch)\n"
            "5 vref (2.5 V)      6 cm (common mode)\n"
            "7 bp_fwd            8 bp_aft\n"
            "9 bp_right         10 bp_left\n"
            "Rates are read as p_hat - vref and q_hat - vref.\n"
            "In SPICE, J1 is the flight controller (hardware/ocellar_pcb/sim/\n"
            "flight_controller.lib): VSUP = 5 V between pins 1 and 2; the\n"
            "ADC inputs on the other pins are taken as open.", 1.27)
    return sh


def build_root():
    sh = Sheet(f"{NAME}.kicad_sch", "Ocellar rate sensor (4 TSL14S, ISL28208)", ["/" + ROOT_UUID],
               "Signal flow: photoreceptors -> band-pass x4 -> estimator -> connector")
    sh.sheet("photoreceptors", "photoreceptors.kicad_sch", 25.4, 50.8, 35.56, 20.32, [], 2)
    for k, ch in enumerate(CHANNELS):
        sh.sheet(f"bandpass_{ch}", "bandpass.kicad_sch", 101.6, 40.64 + 25.4 * k, 30.48, 12.7,
                 [("in", "input", "L", 6.35, f"G:pd_{ch}"), ("out", "output", "R", 6.35, f"G:bp_{ch}")],
                 3 + k)
    sh.sheet("estimator", "estimator.kicad_sch", 182.88, 50.8, 35.56, 20.32, [], 7)
    sh.sheet("reference_power", "reference_power.kicad_sch", 25.4, 101.6, 35.56, 20.32, [], 8)
    sh.sheet("connector", "connector.kicad_sch", 182.88, 101.6, 35.56, 20.32, [], 9)
    sh.text(25.4, 147.32,
            "Ocellar rate sensor, rev. " + REV + ": an analog estimate of roll rate p and pitch rate q from four\n"
            "light sensors (Gremillion 2015, section 3.1, fig. 3.5).  Body axes: x forward, y right, z down;\n"
            "p > 0 right side down, q > 0 nose up.  The band-pass sheet is used four times (fwd, aft, right, left).\n"
            "Nets between sheets are global labels: pd_* (photoreceptor outputs), bp_* (band-pass outputs),\n"
            "vref, p_hat, q_hat, cm and the supply VCC (+5 V).  Component values live only in this schematic;\n"
            "bioflight.analysis.board exports the SPICE netlist with kicad-cli and checks it.", 1.5)
    return sh


def project_file():
    pro = {
        "board": {"design_settings": {
            "defaults": {"board_outline_line_width": 0.1, "copper_line_width": 0.2,
                         "copper_text_size_h": 1.5, "copper_text_size_v": 1.5, "copper_text_thickness": 0.3,
                         "silk_line_width": 0.12, "silk_text_size_h": 0.8, "silk_text_size_v": 0.8,
                         "silk_text_thickness": 0.12, "fab_line_width": 0.1, "fab_text_size_h": 1.0,
                         "fab_text_size_v": 1.0, "fab_text_thickness": 0.15, "other_line_width": 0.1},
            "rules": {"min_clearance": 0.2, "min_track_width": 0.2, "min_via_diameter": 0.6,
                      "min_through_hole_diameter": 0.3, "min_via_annular_width": 0.13,
                      "min_hole_clearance": 0.25, "min_hole_to_hole": 0.25,
                      "min_copper_edge_clearance": 0.3, "min_silk_clearance": 0.0,
                      "min_text_height": 0.8, "min_text_thickness": 0.08, "solder_mask_to_copper_clearance": 0.0},
            "track_widths": [0.0, 0.25, 0.4], "via_dimensions": [{"diameter": 0.0, "drill": 0.0},
                                                                {"diameter": 0.6, "drill": 0.3}],
        }},
        "erc": {"erc_exclusions": [], "rule_severities": {}},
        "meta": {"filename": f"{NAME}.kicad_pro", "version": 3},
        "net_settings": {"classes": [
            {"name": "Default", "clearance": 0.2, "track_width": 0.25, "via_diameter": 0.6,
             "via_drill": 0.3, "microvia_diameter": 0.3, "microvia_drill": 0.1,
             "diff_pair_gap": 0.25, "diff_pair_width": 0.2, "diff_pair_via_gap": 0.25,
             "line_style": 0, "wire_width": 6, "bus_width": 12, "pcb_color": "rgba(0, 0, 0, 0.000)",
             "schematic_color": "rgba(0, 0, 0, 0.000)", "priority": 2147483647},
            {"name": "Power", "clearance": 0.2, "track_width": 0.4, "via_diameter": 0.6,
             "via_drill": 0.3, "microvia_diameter": 0.3, "microvia_drill": 0.1,
             "diff_pair_gap": 0.25, "diff_pair_width": 0.2, "diff_pair_via_gap": 0.25,
             "line_style": 0, "wire_width": 6, "bus_width": 12, "pcb_color": "rgba(0, 0, 0, 0.000)",
             "schematic_color": "rgba(0, 0, 0, 0.000)", "priority": 0}],
            "meta": {"version": 4},
            "netclass_assignments": None,
            "netclass_patterns": [{"netclass": "Power", "pattern": "VCC"},
                                  {"netclass": "Power", "pattern": "GND"}]},
        "pcbnew": {"page_layout_descr_file": ""},
        "schematic": {"drawing": {"default_line_thickness": 6.0, "default_text_size": 50.0},
                      "meta": {"version": 1}, "page_layout_descr_file": "",
                      "subpart_first_id": 65, "subpart_id_separator": 0},
        "sheets": [[ROOT_UUID, "Root"]] + [[SHEET_UUIDS[n], n] for n in SHEET_NAMES],
        "text_variables": {"PROJECT_REV": REV},
    }
    return json.dumps(pro, indent=2) + "\n"


def merge(into, new):
    for key, value in new.items():
        if isinstance(value, dict) and isinstance(into.get(key), dict):
            merge(into[key], value)
        else:
            into[key] = value


def write_project_file():
    """Write the settings this script owns into the .kicad_pro, keeping what pcbnew added."""
    path = PROJ / f"{NAME}.kicad_pro"
    ours = json.loads(project_file())
    if path.exists():
        pro = json.loads(path.read_text())
        merge(pro, ours)
    else:
        pro = ours
    path.write_text(json.dumps(pro, indent=2, sort_keys=True) + "\n")


def tables():
    sym = ("(sym_lib_table\n\t(version 7)\n"
           '\t(lib (name "ocellar")(type "KiCad")(uri "${KIPRJMOD}/ocellar.kicad_sym")'
           '(options "")(descr "Parts KiCad does not ship: TSL14S, ISL28208"))\n')
    for lib in ("Device", "power", "Connector_Generic"):
        sym += (f'\t(lib (name "{lib}")(type "KiCad")(uri "${{KICAD9_SYMBOL_DIR}}/{lib}.kicad_sym")'
                f'(options "")(descr "KiCad stock library"))\n')
    sym += ")\n"
    fp = ("(fp_lib_table\n\t(version 7)\n"
          '\t(lib (name "ocellar")(type "KiCad")(uri "${KIPRJMOD}/ocellar.pretty")'
          '(options "")(descr "TSL14S sidelooker footprint"))\n')
    for lib in ("Resistor_SMD", "Capacitor_SMD", "Package_SO", "Connector_PinHeader_2.54mm", "MountingHole"):
        fp += (f'\t(lib (name "{lib}")(type "KiCad")(uri "${{KICAD9_FOOTPRINT_DIR}}/{lib}.pretty")'
               f'(options "")(descr "KiCad stock library"))\n')
    fp += ")\n"
    return sym, fp


def main():
    PROJ.mkdir(parents=True, exist_ok=True)
    write_symbol_library()
    write_footprint_library()
    sheets = [(build_root(), 1, True), (build_photoreceptors(), 2, False), (build_bandpass(), 3, False),
              (build_estimator(), 7, False), (build_reference_power(), 8, False), (build_connector(), 9, False)]
    for sh, page, is_root in sheets:
        (PROJ / sh.file).write_text(sh.render(page, is_root))
    write_project_file()
    sym, fp = tables()
    (PROJ / "sym-lib-table").write_text(sym)
    (PROJ / "fp-lib-table").write_text(fp)
    print(f"wrote {len(sheets)} sheets, {sum(1 for s in SYMBOLS if not s[1].startswith('power:'))} symbols "
          f"to {PROJ.relative_to(ROOT)}")


if __name__ == "__main__":
    main()
