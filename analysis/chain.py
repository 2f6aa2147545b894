"""A simulable ocellar chain: netlist text, its component values and its node names.

Every board-level or stage-level check takes a :class:`Chain`, so the same checks
run on the stage netlists of ``spice/stages`` and on the netlist exported from the
KiCad schematic. A chain's text is a top-level netlist fragment without analyses;
the benches add light sources, the supply if the chain has none, and the analyses.
"""

from dataclasses import dataclass, field

from .paths import STAGES_DIR
from .values import ensure_values_file, read_values

__all__ = ["Chain", "stage_chain4", "stage_chain3", "LIGHT_NODES", "STAGE_ELEMENTS4", "STAGE_LABELS"]

LIGHT_NODES = {"fwd": "light_fwd", "aft": "light_aft", "right": "light_right",
               "left": "light_left", "median": "light_fwd"}


@dataclass
class Chain:
    """One ocellar circuit ready to be wrapped in a bench.

    Attributes
    ----------
    name : str
        Short name for decks and the report (``"stage netlists, 4 diodes"``).
    text : str
        Netlist lines (includes and elements) defining the circuit at top level.
    values : dict
        Component values {RS, CS, RF, CF, RC1.., RP1.., RC5, RC6, RCMI, RCMF, VSUP}
        the analytic expectations are computed from.
    channels : tuple
        Photodiode directions in row order: ("fwd", "aft", "right", "left") or
        ("median", "right", "left").
    nodes : dict
        Node names: 'vcc', 'vref', 'p_hat', 'q_hat', optionally 'cm', and per
        channel 'pd_<dir>' (TSL14S output) and 'bp_<dir>' (band-pass output).
    has_supply : bool
        True if the text already contains the supply source.
    source : str
        Where the text and values came from, for the report.
    elements : list
        (ngspice alter target, value key) of each valued R and C, for the tolerance
        Monte Carlo; the tolerance of a key K is ``values['TOL_K']``.
    labels : dict
        {ngspice device prefix: readable name} for the noise contributions.
    sensors : dict
        {channel: ngspice instance name of its TSL14S} (``xpdr``, ``xu7``).
    """
    name: str
    text: str
    values: dict
    channels: tuple
    nodes: dict = field(default_factory=dict)
    has_supply: bool = False
    source: str = ""
    elements: list = field(default_factory=list)
    labels: dict = field(default_factory=dict)
    sensors: dict = field(default_factory=dict)

    def node(self, key):
        """Node name for a role such as ``'bp_fwd'``, quoted for ngspice if needed."""
        name = self.nodes[key]
        return f'"{name}"' if "/" in name else name

    def supply_lines(self):
        """Lines that power the circuit when it has no supply of its own."""
        return [] if self.has_supply else [f"VCC {self.nodes['vcc']} 0 DC {self.values['VSUP']:.6g}"]


_INSTANCE = {"fwd": "xbpf", "aft": "xbpa", "right": "xbpr", "left": "xbpl"}
# (ngspice alter target, value key) of the valued parts of ocellar4.cir
STAGE_ELEMENTS4 = (
    [(f"@r.{x}.rs[resistance]", "RS") for x in _INSTANCE.values()]
    + [(f"@c.{x}.cs[capacitance]", "CS") for x in _INSTANCE.values()]
    + [(f"@r.{x}.rf[resistance]", "RF") for x in _INSTANCE.values()]
    + [(f"@c.{x}.cf[capacitance]", "CF") for x in _INSTANCE.values()]
    + [(f"@r.xest.xroll.r{k}[resistance]", f"RC{k}") for k in range(1, 5)]
    + [(f"@r.xest.xpitch.r{k}[resistance]", f"RP{k}") for k in range(1, 5)]
    + [(f"@r.xest.xcm.r{k}[resistance]", "RCMI") for k in "abcd"]
    + [("@r.xest.xcm.rf[resistance]", "RCMF")])
STAGE_LABELS = {"xbpf": "band-pass fwd", "xbpa": "band-pass aft", "xbpr": "band-pass right",
                "xbpl": "band-pass left", "xbpm": "band-pass median", "xref": "reference",
                "xpdf": "TSL14S fwd", "xpda": "TSL14S aft", "xpdr": "TSL14S right", "xpdl": "TSL14S left",
                "xpdm": "TSL14S median", "xest.xroll": "roll difference amplifier",
                "xest.xpitch": "pitch difference amplifier", "xest.xcm": "common-mode summer"}


def _stage_chain(netlist, channels, name, values_file, extra=None):
    values_file = ensure_values_file(values_file)
    values = read_values(values_file)
    if extra is not None:
        values.update(read_values(extra))
    text = f".include {values_file.resolve()}\n.include {(STAGES_DIR / netlist).resolve()}\n"
    nodes = {"vcc": "vcc", "vref": "vref", "p_hat": "p_hat", "q_hat": "q_hat"}
    if "fwd" in channels:
        nodes["cm"] = "cm"
    for ch in channels:
        nodes[f"pd_{ch}"] = f"pd_{ch}"
        nodes[f"bp_{ch}"] = f"bp_{ch}"
    four = "fwd" in channels
    sensors = {ch: "xpd" + ch[0] for ch in channels}
    return Chain(name, text, values, tuple(channels), nodes, False, f"spice/stages/{netlist}",
                 STAGE_ELEMENTS4 if four else [], STAGE_LABELS, sensors)


def stage_chain4(values_file=None):
    """The 4-photodiode chain of fig. 3.5 from spice/stages/ocellar4.cir."""
    return _stage_chain("ocellar4.cir", ("fwd", "aft", "right", "left"),
                        "stage netlists, 4 photodiodes", values_file)


def stage_chain3(values_file=None):
    """The 3-photodiode chain of fig. 3.1 from spice/stages/ocellar3.cir."""
    return _stage_chain("ocellar3.cir", ("median", "right", "left"),
                        "stage netlists, 3 photodiodes", values_file, STAGES_DIR / "breadboard3.inc")
