"""The report's site in headless Chromium: every page loads, every picture resolves
(naturalWidth > 0), every link of the contents lands on an anchor that exists, no page is
over 2 MB of HTML, and a screenshot of the index and of each subsystem page is a real
picture (the window's size, more than a few colours, not one colour over almost all of it).

A small site is built through the same writer from a few made-up sections, checks and
figures (seconds, not the report's minutes); a copy of it with a picture removed and a
link broken must be caught. The written report in build/report is checked the same way
when it exists (``make report``). Chromium comes from scripts/setup.sh (Debian's
``chromium``); its flags and scratch folders are those of the toolchain notes.
"""

import html
import json
import os
import re
import shutil
import subprocess
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import matplotlib
import pytest
from PIL import Image

from bioflight.analysis.ocellar.board import PROJECT
from bioflight.analysis.report.document import Document
from bioflight.analysis.report.html import checks_table, figure_html, image_html
from bioflight.analysis.report.readiness import board_readiness
from bioflight.analysis.tools.checks import bound_check, relative_check
from bioflight.analysis.tools.paths import ROOT

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

MAX_PAGE_BYTES = 2_000_000
WINDOW = (1200, 900)
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")

# Loads each page in turn into an iframe (same origin for file:// with --allow-file-access-from-files),
# waits for its load event (every picture fetched or failed) and writes what it found into <pre id=out>.
HARNESS = """<!doctype html><html><head><meta charset="utf-8"></head><body><pre id="out">pending</pre><script>
var pages = %s, found = {};
function next(i) {
  if (i >= pages.length) { document.getElementById('out').textContent = JSON.stringify(found); return; }
  var f = document.createElement('iframe');
  f.style.width = '1200px'; f.style.height = '900px';
  f.onload = function () {
    var d = f.contentDocument, all = function (q) { return Array.prototype.slice.call(d.querySelectorAll(q)); };
    found[pages[i].name] = {
      title: d.title, text: d.body ? d.body.innerText.length : 0,
      ids: all('[id]').map(function (e) { return e.id; }),
      images: all('img').filter(function (m) { return m.getAttribute('src'); }).map(function (m) {
        return {src: m.getAttribute('src'), ok: m.complete && m.naturalWidth > 0}; }),
      contents: all('nav.toc a[href]').map(function (a) { return a.getAttribute('href'); }),
      links: all('a[href]').map(function (a) { return a.getAttribute('href'); })};
    f.remove(); next(i + 1);
  };
  f.src = pages[i].url; document.body.appendChild(f);
}
next(0);
</script></body></html>"""


def _chromium(args, scratch, timeout=180):
    if CHROMIUM is None:
        pytest.fail("chromium is not installed: run scripts/setup.sh (it installs Debian's chromium)")
    scratch.mkdir(parents=True, exist_ok=True)
    env = dict(os.environ, XDG_CONFIG_HOME=str(scratch / "config"), XDG_CACHE_HOME=str(scratch / "cache"))
    cmd = [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
           "--disable-component-update", "--no-first-run", f"--user-data-dir={scratch / 'profile'}", *args]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, env=env)


def _pages(site):
    """index.html first, then the subsystem pages in name order."""
    names = sorted(p.name for p in site.glob("*.html"))
    return sorted(names, key=lambda n: n != "index.html")


def dom_facts(site, scratch):
    """{page: {title, text, ids, images, contents, links}} as Chromium saw them, all pages in one run."""
    scratch.mkdir(parents=True, exist_ok=True)
    pages = [{"name": n, "url": (site / n).resolve().as_uri()} for n in _pages(site)]
    harness = scratch / "harness.html"
    harness.write_text(HARNESS % json.dumps(pages), encoding="utf-8")
    run = _chromium(["--allow-file-access-from-files", "--virtual-time-budget=60000", "--dump-dom",
                     harness.as_uri()], scratch / "dom")
    m = re.search(r'<pre id="out">(.*?)</pre>', run.stdout, re.S)
    assert m and m.group(1) != "pending", f"the harness did not finish: {run.stderr[-800:]}"
    return json.loads(html.unescape(m.group(1)))


def site_problems(site, scratch):
    """Every problem Chromium finds in the site at ``site``, as sentences ([] when none)."""
    facts = dom_facts(site, scratch)
    problems = []
    for name in _pages(site):
        size = (site / name).stat().st_size
        if size > MAX_PAGE_BYTES:
            problems.append(f"{name}: {size} bytes of HTML, over {MAX_PAGE_BYTES}")
        page = facts.get(name)
        if not page or not page["title"] or page["text"] < 100:
            problems.append(f"{name}: did not load")
            continue
        problems += [f"{name}: picture {img['src']} does not load" for img in page["images"] if not img["ok"]]
        for link in page["links"]:
            if re.match(r"[a-z]+:", link):
                problems.append(f"{name}: link {link} leaves the site")
                continue
            target, _, anchor = link.partition("#")
            target = target or name
            if target not in facts:
                if not (site / target).is_file():
                    problems.append(f"{name}: link {link} names no file of the site")
            elif anchor and anchor not in facts[target]["ids"]:
                kind = "contents link" if link in page["contents"] else "link"
                problems.append(f"{name}: {kind} {link} lands on no anchor")
    index = facts.get("index.html", {})
    if not index.get("contents"):
        problems.append("index.html: no contents")
    else:                                    # the contents reach every section of every page
        for name in _pages(site):
            sections = [i for i in facts.get(name, {}).get("ids", []) if f"{name}#{i}" in index["contents"]]
            if name != "index.html" and not sections:
                problems.append(f"index.html: the contents list no section of {name}")
    return problems


def screenshot(site, name, scratch):
    shot = scratch / f"{Path(name).stem}.png"
    run = _chromium([f"--window-size={WINDOW[0]},{WINDOW[1]}", f"--screenshot={shot}", "--hide-scrollbars",
                     (site / name).resolve().as_uri()], scratch / f"shot-{Path(name).stem}")
    assert shot.exists(), f"{name}: no screenshot ({run.stderr[-500:]})"
    return shot


def screenshot_problems(site, scratch, names=None):
    """Screenshot the index and each subsystem page (or ``names``; two at a time); a problem when one is blank."""
    names = names or _pages(site)
    with ThreadPoolExecutor(max_workers=min(2, os.cpu_count() or 1)) as pool:
        shots = list(pool.map(lambda n: screenshot(site, n, scratch), names))
    problems = []
    for name, shot in zip(names, shots):
        with Image.open(shot) as im:
            rgb = im.convert("RGB")
            colours = rgb.getcolors(maxcolors=1 << 20) or []
            top = max((count for count, _ in colours), default=0)
            if rgb.size != WINDOW or len(colours) < 16 or top > 0.97 * WINDOW[0] * WINDOW[1]:
                problems.append(f"{name}: a blank screenshot ({rgb.size}, {len(colours)} colours)")
    return problems


# ------------------------------------------------------------------ the small site
_SVG = """<svg xmlns="http://www.w3.org/2000/svg" width="400" height="120" viewBox="0 0 400 120">
<rect x="10" y="10" width="380" height="100" fill="none" stroke="#840000" stroke-width="3"/>
<text x="40" y="70" font-size="28" fill="#005">R1 1M</text></svg>"""


def _figure(slope, bode=False, checks=()):
    fig, ax = plt.subplots(figsize=(5, 3))
    ax.plot([0, 1, 2], [0, slope, 2 * slope], label="simulated")
    ax.plot([0, 2], [0, 2 * slope], "--", label="expected")
    ax.legend()
    return figure_html(fig, f"line {slope:g}", f"The simulated line should lie on the expected one (slope {slope:g}).",
                       checks=checks, bode=bode)


def small_document(scratch):
    """A document of a few made-up sections on two subsystem pages and the index, with figures,
    a KiCad-like SVG picture, check tables and one board's readiness box."""
    checks = [relative_check("bandpass.peak_gain", "(3.3)", 1.9, 1.9, 0.01, "V/V"),
              relative_check("bandpass.phase_10", "(3.3)", -80.0, -80.1, 0.01, "deg"),
              bound_check("board.erc_errors", "kicad-cli sch erc", 0, 0, "count"),
              bound_check("board.drc_violations", "kicad-cli pcb drc", 0, 0, "count"),
              relative_check("accel.crb.pdot", "(2.50)", 1.0, 1.0, 0.05, "")]
    doc = Document("A small site", checks, {"numpy": "x"})
    doc.page("ocellar", "The ocellar part", "Ocellar")
    doc.add("Band-pass", _figure(1.0, True, checks[:2]) + checks_table(checks[:2]), "bandpass")
    svg = Path(scratch) / "schematic.svg"
    svg.write_text(_SVG)
    doc.add("The board", image_html(svg, "schematic", "The schematic as kicad-cli draws it.")
            + checks_table(checks[2:4]), "board")
    doc.page("accelerometers", "The accelerometer part", "Accelerometers")
    doc.add("Bound", _figure(2.0, checks=checks[4:]) + checks_table(checks[4:])
            + '<p>As the <a href="#bandpass">band-pass</a> section shows.</p>', "accel-bound")
    doc.timings = {"a step": 1.5, "study: a study": 2.0, "accel: a part of it": 0.5}
    doc.cached = {"a study": True}
    doc.boards = [board_readiness("Ocellar board", "ocellar", PROJECT.directory, checks, "board", ("board.",), "board")]
    return doc


@pytest.fixture(scope="module")
def small_site(tmp_path_factory):
    scratch = tmp_path_factory.mktemp("site")
    out = scratch / "report"
    small_document(scratch).write(out)
    return out


def test_small_site_in_chromium(small_site, tmp_path):
    assert site_problems(small_site, tmp_path / "dom") == []
    assert screenshot_problems(small_site, tmp_path / "shots") == []
    assert sorted(_pages(small_site)) == ["accelerometers.html", "index.html", "ocellar.html"]
    index = (small_site / "index.html").read_text()
    assert "from the cache" in index and 'id="readiness-ocellar"' in index and "ocellar.html#fig-1-1" in index
    assert "accelerometers.html" in index and (small_site / "img" / "ocellar" / "fig-1-1.png").is_file()


def test_a_broken_picture_and_link_are_caught(small_site, tmp_path):
    broken = tmp_path / "broken"
    shutil.copytree(small_site, broken)
    (broken / "img" / "ocellar" / "fig-1-1.png").unlink()
    index = (broken / "index.html").read_text()
    assert 'href="ocellar.html#bandpass"' in index
    (broken / "index.html").write_text(index.replace('href="ocellar.html#bandpass"', 'href="ocellar.html#no-such"'))
    problems = site_problems(broken, tmp_path / "dom")
    assert "ocellar.html: picture img/ocellar/fig-1-1.png does not load" in problems
    assert "index.html: contents link ocellar.html#no-such lands on no anchor" in problems


def test_a_blank_page_is_caught(small_site, tmp_path):
    blank = tmp_path / "blank"
    shutil.copytree(small_site, blank)
    (blank / "ocellar.html").write_text("<!doctype html><html><head><title>x</title></head><body></body></html>")
    assert "ocellar.html: did not load" in site_problems(blank, tmp_path / "dom")
    assert [p.split(" (")[0] for p in screenshot_problems(blank, tmp_path / "s", ["ocellar.html"])] == [
        "ocellar.html: a blank screenshot"]


# ------------------------------------------------------------------ the written report
REPORT = ROOT / "build" / "report"


@pytest.mark.skipif(not (REPORT / "index.html").exists(), reason="no report in build/report (make report)")
def test_written_report_in_chromium(tmp_path):
    if not (REPORT / "site.css").exists():
        pytest.skip("build/report was written by a version before the site (one page); make report rewrites it")
    copy = tmp_path / "report"                         # a run may replace the folder while the browser reads it
    shutil.copytree(REPORT, copy)
    assert site_problems(copy, tmp_path / "dom") == []
    assert screenshot_problems(copy, tmp_path / "shots") == []
    assert {"index.html", "ocellar.html"} <= set(_pages(copy))
