"""The copper measurements (analysis/kicad/copper.py, with pcbnew) and the checks built on them.

The measurement is tested on a small board made here with pcbnew, whose track lengths
are known from its geometry; the checks are tested on measurements that break each rule.
"""

import json
import subprocess
import textwrap
from pathlib import Path

import pytest

from bioflight.analysis.kicad.runner import measure_copper
from bioflight.analysis.kicad.schematic import Schematic, SchematicPart
from bioflight.analysis.ocellar import copper_checks as cc

PCBNEW = "/usr/bin/python3"

# A 30 x 20 mm board: C1 (0603) at (5, 5) and U1 (MSOP-8) at (20, 5) on VCC; the link
# from C1 pad 1 to U1 pin 8 is an L of 3 mm down and then across; an inverting-input net
# (U1 pin 2 to R1) of two straight tracks; a GND pour on B.Cu that a bottom-layer VCC
# jumper cuts in two when SPLIT is set, 1.5 mm from R1's track.
_MAKE = textwrap.dedent('''
    import json, sys, pcbnew
    def make(out, split):
        b = pcbnew.NewBoard(out)
        mm = pcbnew.FromMM
        P = lambda x, y: pcbnew.VECTOR2I(mm(x), mm(y))
        nets = {}
        for name in ("VCC", "GND", "INM", "OUT"):
            n = pcbnew.NETINFO_ITEM(b, name); b.Add(n); nets[name] = n
        def fp(lib, name, ref, x, y):
            f = pcbnew.FootprintLoad(f"/usr/share/kicad/footprints/{lib}.pretty", name)
            f.SetReference(ref); f.SetPosition(P(x, y)); b.Add(f); return f
        c1 = fp("Capacitor_SMD", "C_0603_1608Metric", "C1", 5, 5)
        u1 = fp("Package_SO", "MSOP-8_3x3mm_P0.65mm", "U1", 20, 5)
        r1 = fp("Resistor_SMD", "R_0603_1608Metric", "R1", 14, 12)
        pad = lambda f, n: next(p for p in f.Pads() if p.GetNumber() == n)
        pad(c1, "1").SetNet(nets["VCC"]); pad(c1, "2").SetNet(nets["GND"])
        pad(u1, "8").SetNet(nets["VCC"]); pad(u1, "4").SetNet(nets["GND"])
        pad(u1, "2").SetNet(nets["INM"]); pad(r1, "1").SetNet(nets["INM"]); pad(r1, "2").SetNet(nets["OUT"])
        def track(a, b_, net, layer=pcbnew.F_Cu, w=0.25):
            t = pcbnew.PCB_TRACK(b); t.SetStart(a); t.SetEnd(b_); t.SetWidth(mm(w)); t.SetLayer(layer)
            t.SetNet(nets[net]); b.Add(t)
        c1p, u8 = pad(c1, "1").GetPosition(), pad(u1, "8").GetPosition()
        corner = pcbnew.VECTOR2I(c1p.x, c1p.y + mm(3))
        corner2 = pcbnew.VECTOR2I(u8.x, c1p.y + mm(3))
        track(c1p, corner, "VCC"); track(corner, corner2, "VCC"); track(corner2, u8, "VCC")
        u2, r11 = pad(u1, "2").GetPosition(), pad(r1, "1").GetPosition()
        mid = pcbnew.VECTOR2I(u2.x, r11.y)
        track(u2, mid, "INM"); track(mid, r11, "INM")
        z = pcbnew.ZONE(b); z.SetLayer(pcbnew.B_Cu); z.SetNet(nets["GND"])
        z.AddPolygon(pcbnew.VECTOR_VECTOR2I([P(0, 0), P(30, 0), P(30, 20), P(0, 20)])); b.Add(z)
        for (x0, y0), (x1, y1) in (((0, 0), (30, 0)), ((30, 0), (30, 20)), ((30, 20), (0, 20)), ((0, 20), (0, 0))):
            s = pcbnew.PCB_SHAPE(b); s.SetShape(pcbnew.SHAPE_T_SEGMENT); s.SetStart(P(x0, y0)); s.SetEnd(P(x1, y1))
            s.SetLayer(pcbnew.Edge_Cuts); s.SetWidth(mm(0.1)); b.Add(s)
        if split:
            # a VCC jumper on the bottom from top to bottom edge (inside the clearances) at x = 8
            track(P(8, 0.5), P(8, 19.5), "VCC", layer=pcbnew.B_Cu, w=0.3)
        pcbnew.SaveBoard(out, b)
        b = pcbnew.LoadBoard(out)
        pcbnew.ZONE_FILLER(b).Fill(b.Zones())
        pcbnew.SaveBoard(out, b)
        return {"l_path": pcbnew.ToMM((corner - c1p).EuclideanNorm() + (corner2 - corner).EuclideanNorm()
                                      + (u8 - corner2).EuclideanNorm()),
                "inm": pcbnew.ToMM((mid - u2).EuclideanNorm() + (r11 - mid).EuclideanNorm()),
                "r1_track_x": pcbnew.ToMM(u2.x)}
    # each (board file, "1" with the jumper or "0" without) pair of the arguments, in one process
    print(json.dumps({out: make(out, split == "1") for out, split in zip(sys.argv[1::2], sys.argv[2::2])}))
''')


@pytest.fixture(scope="module")
def pcbnew_python():
    """Debian's Python with KiCad's pcbnew module (the tests that need it skip without it)."""
    if not Path(PCBNEW).exists() or subprocess.run([PCBNEW, "-c", "import pcbnew"], capture_output=True).returncode:
        pytest.skip("KiCad's pcbnew module is not installed")
    return PCBNEW


@pytest.fixture(scope="module")
def boards(pcbnew_python, tmp_path_factory):
    """{split: (board file, its geometry)}: the board without and with the jumper, both made
    by one pcbnew run."""
    tmp = tmp_path_factory.mktemp("copper")
    paths = {split: tmp / f"b{int(split)}.kicad_pcb" for split in (False, True)}
    args = [str(x) for split, path in paths.items() for x in (path, int(split))]
    proc = subprocess.run([pcbnew_python, "-c", _MAKE, *args], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr[-800:]
    truth = json.loads(proc.stdout.strip().splitlines()[-1])
    return {split: (path, truth[str(path)]) for split, path in paths.items()}


def test_copper_measures_the_geometry_it_was_given(boards):
    pcb, truth = boards[False]
    m = measure_copper(pcb, {"decoupling": ["C1"], "inverting": ["INM"], "quiet": ["INM"], "ground": "GND",
                             "plane_layer": "B.Cu"})
    # the L-shaped link, pad centre to pad centre, is the path: 3 mm + across + up
    assert m["decoupling"]["C1"]["pin"] == "U1.8"
    assert m["decoupling"]["C1"]["path_mm"] == pytest.approx(truth["l_path"], abs=1e-3)
    assert m["inverting"]["INM"]["length_mm"] == pytest.approx(truth["inm"], abs=1e-3)
    assert m["plane"]["pieces"] == 1 and m["jumpers"] == []
    assert 0 < m["plane"]["area_mm2"] < m["plane"]["board_mm2"] == pytest.approx(600, rel=1e-6)


def test_a_bottom_track_splits_the_plane_and_is_reported_as_a_jumper(boards):
    pcb, truth = boards[True]
    m = measure_copper(pcb, {"decoupling": [], "inverting": [], "quiet": ["INM"], "ground": "GND",
                             "plane_layer": "B.Cu"})
    assert m["plane"]["pieces"] == 2
    (j,) = m["jumpers"]
    assert j["net"] == "VCC" and j["length_mm"] == pytest.approx(19.0, abs=1e-3)
    # the nearest quiet copper is INM: R1 pad 1 or the vertical INM track at U1 pin 2
    assert 0 < j["clearance_to_quiet_mm"] < truth["r1_track_x"] - 8


def _measured(path=2.0, inv=5.0, pieces=1, clearance=2.0, error=None):
    dec = {"C1": {"net": "VCC", "pin": "U1.8", "path_mm": path}}
    if error:
        dec = {"C1": {"net": "VCC", "error": error}}
    return {"decoupling": dec, "inverting": {"N": {"length_mm": inv, "vias": 0, "pads": 3}},
            "plane": {"net": "GND", "layer": "B.Cu", "zones": 1, "pieces": pieces, "area_mm2": 1.0, "board_mm2": 2.0},
            "jumpers": [{"net": "VCC", "length_mm": 3.0, "clearance_to_quiet_mm": clearance}]}


_REQ = {"decoupling": ["C1"], "inverting": ["N"], "quiet": [], "ground": "GND", "plane_layer": "B.Cu"}


def _verdicts(measured):
    checks, _ = cc.copper_checks(measured, _REQ)
    return {c.name.split(".")[1]: c.passed for c in checks}


def test_copper_checks_pass_a_board_within_the_rules():
    assert all(_verdicts(_measured()).values())


@pytest.mark.parametrize("broken, family", [
    (dict(path=cc.DECOUPLING_PATH_MM + 0.5), "decoupling_path"),
    (dict(error="no supply pin reached along copper"), "decoupling_path"),
    (dict(inv=cc.INVERTING_NET_MM + 0.5), "inverting_net_length"),
    (dict(pieces=2), "ground_plane_pieces"),
    (dict(pieces=0), "ground_plane_pieces"),
    (dict(clearance=cc.QUIET_CLEARANCE_MM / 2), "plane_jumper"),
])
def test_each_copper_rule_fails_when_broken(broken, family):
    verdicts = _verdicts(_measured(**broken))
    assert verdicts[family] is False
    assert all(v for k, v in verdicts.items() if k != family)


def test_an_unrouted_inverting_net_fails_instead_of_measuring_zero():
    m = _measured(inv=0.0)
    checks, _ = cc.copper_checks(m, _REQ)
    (inv,) = [c for c in checks if "inverting" in c.name]
    assert not inv.passed and "not routed" in inv.note


def test_the_schematic_decides_what_is_measured():
    parts = [SchematicPart("C1", "100n", Path("x.kicad_sch"), fields={"Role": "DECOUPLING"}),
             SchematicPart("C2", "10u", Path("x.kicad_sch"), fields={"Role": "BULK"})]
    nets = {"inm": [("U1", "2"), ("R1", "1")], "inp": [("U1", "3"), ("R2", "1")],
            "fb": [("U1", "6"), ("U1", "7")],                 # a follower: its input is its output's net
            "node": [("R3", "2"), ("C3", "1")], "VCC": [("C1", "1"), ("C2", "1"), ("U1", "8")]}
    pins = {("U1", "2"): ("-", "input"), ("U1", "3"): ("+", "input"), ("U1", "6"): ("-", "input"),
            ("U1", "7"): ("", "output"), ("U1", "8"): ("V+", "power_in")}
    req = cc.copper_request(Schematic(Path("x.kicad_sch"), parts, nets, pins))
    assert req["decoupling"] == ["C1"]
    assert req["inverting"] == ["inm"]
    assert set(req["quiet"]) == {"inm", "inp", "node"}


def test_a_missing_board_is_one_line(pcbnew_python, tmp_path):
    from bioflight.analysis.kicad.runner import KicadError
    with pytest.raises(KicadError) as err:
        measure_copper(tmp_path / "none.kicad_pcb", _REQ)
    assert "\n" not in str(err.value)
