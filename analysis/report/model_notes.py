"""What a device model says about its own numbers: which figures it carries over from a
datasheet and which are assumed, read from the model's files so that the report's
hardware-readiness boxes follow the models instead of restating them.

Two sources, both maintained with the models: the header comment of each ``.lib`` in
``spice/models/`` (a "Carried over" block and an "Assumed" block of indented
``NAME value what`` lines) and the parameter tables of ``docs/models.md`` (a
``| parameter | value | source |`` table under a ``## PART (`spice/models/x.lib`)``
heading, an assumed row marked ``**assumed**``). Which models a board uses is read from
the ``Sim.Library`` fields of its schematic sheets.
"""

import re
from dataclasses import dataclass, field
from pathlib import Path

from bioflight.analysis.tools.paths import ROOT

__all__ = ["Assumption", "ModelNotes", "model_notes", "board_models"]

MODELS_DOC = ROOT / "docs" / "models.md"
_ITEM = re.compile(r"^\*\s{2,}([A-Z][A-Z0-9_]*(?:,\s*[A-Z][A-Z0-9_]*)*)\s+(\S.*)$")


@dataclass
class Assumption:
    """One assumed parameter: its name(s), what the model header says, and whether the
    number comes from a sibling part's datasheet."""
    name: str
    text: str

    @property
    def sibling(self):
        return "sibling" in self.text.lower()


@dataclass
class ModelNotes:
    """A model's part name, its library, the datasheet figures it carries and its assumptions."""
    part: str
    lib: Path
    carried: list = field(default_factory=list)       #: [(parameter or "", value and source)]
    assumed: list = field(default_factory=list)       #: [Assumption]


def _header(lib):
    """The comment lines above the first line of SPICE, without the leading '* '."""
    lines = []
    for raw in Path(lib).read_text(encoding="utf-8").splitlines():
        if not raw.startswith("*"):
            break
        lines.append(raw.rstrip())
    return lines


def _blocks(lines):
    """{'carried': [lines], 'assumed': [lines]}: each block from its heading line to the next
    heading or unindented paragraph."""
    blocks, current, items_started = {}, None, False
    for line in lines:
        body = line[1:]
        indented = body.startswith("  ")
        low = body.lower()
        heading = (not indented) and (("carried over" in low) or low.strip().startswith("assumed")
                                      or "assumed values" in low)
        if heading:
            current = "assumed" if "assumed" in low and "carried over" not in low else "carried"
            blocks.setdefault(current, []).append(body.strip())
            items_started = False
            continue
        if current is None:
            continue
        if not body.strip():
            current = None
        elif indented:
            items_started = True
            blocks[current].append(line)
        elif not items_started and current == "carried":
            blocks[current].append(body.strip())         # a heading's sentence that runs on
        elif not items_started and body.strip().startswith("("):
            continue                                     # a heading's parenthesis (where the values are discussed)
        else:
            current = None
    return blocks


def _assumptions(block):
    out = []
    for line in block[1:]:
        m = _ITEM.match(line)
        if m:
            out.append(Assumption(m.group(1), re.sub(r"\s+", " ", m.group(2)).strip()))
        elif out and line.startswith("*  "):
            out[-1].text += " " + line[1:].strip()      # the description runs on
    return out


def _doc_tables(path=MODELS_DOC):
    """{lib file name: [(parameter, value, source)]} from the tables of docs/models.md."""
    tables, lib = {}, None
    if not Path(path).exists():
        return tables
    for line in Path(path).read_text(encoding="utf-8").splitlines():
        head = re.match(r"^##\s+.*`spice/models/([^`]+)`", line)
        if head:
            lib = head.group(1)
            continue
        if line.startswith("#"):
            lib = None
        cells = [c.strip() for c in line.strip().strip("|").split("|")] if line.startswith("|") else []
        if lib and len(cells) == 3 and cells[0] not in ("parameter",) and not set(cells[0]) <= set("-: "):
            tables.setdefault(lib, []).append(tuple(cells))
    return tables


def model_notes(lib):
    """The :class:`ModelNotes` of the model in ``lib``, from its header and docs/models.md."""
    lib = Path(lib)
    header = _header(lib)
    part = header[0].lstrip("* ").split(" (")[0].split(":")[0].strip() if header else lib.stem
    blocks = _blocks(header)
    notes = ModelNotes(part, lib, assumed=_assumptions(blocks.get("assumed", [])))
    rows = _doc_tables().get(lib.name)
    if rows:                                             # the documented table, parameter by parameter
        notes.carried = [(p, f"{v}: {s}") for p, v, s in rows if "assumed" not in s.lower()]
    else:                                                # the header's own words
        block = blocks.get("carried", [])
        head = re.sub(r"^carried over\s*:?\s*", "", " ".join(ln for ln in block if not ln.startswith("*")),
                      flags=re.I)
        items = []
        for ln in block:
            if not ln.startswith("*"):
                continue
            line = re.sub(r"\s+", " ", ln[1:]).strip()
            if items and items[-1].count("(") > items[-1].count(")"):
                items[-1] += " " + line                  # a parenthesis that runs on to the next line
            else:
                items.append(line)
        text = "; ".join(x for x in [head.strip().rstrip(":")] + items if x)
        notes.carried = [("", text)] if text else []
    return notes


def board_models(project_dir):
    """The device libraries of ``spice/models/`` that a KiCad project's sheets name in their
    ``Sim.Library`` fields, in name order."""
    libs = set()
    for sheet in sorted(Path(project_dir).glob("*.kicad_sch")):
        for path in re.findall(r'"Sim\.Library"\s+"([^"]+)"', sheet.read_text(encoding="utf-8")):
            name = Path(path).name
            if (ROOT / "spice" / "models" / name).exists() and "spice/models" in path:
                libs.add(name)
    return [ROOT / "spice" / "models" / n for n in sorted(libs)]
