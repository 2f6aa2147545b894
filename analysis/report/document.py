"""The report as a document: sections in order, each on a page (the index, or a subsystem's
page), a summary that gives both verdicts (how many checks pass; how many results differ
from the dissertation, each with its explanation), and an all-or-nothing write.

Writing: ``checks.json`` and the site (``index.html``, a page per subsystem, ``img/``,
``site.css``; ``report.site``) go into a fresh folder beside the target and are moved into
place only when complete, so a failed or interrupted run never leaves a half-written
report; a target that holds anything an earlier report did not write is refused before
any work (``tools.outdir``), since the swap would delete it. :func:`mark_stale` is called
before any work: if a previous report (a folder with the report's marker) is there, its
``checks.json`` becomes ``checks.stale.json`` and every one of its pages gets a banner
saying it no longer describes the sources; a run that fails says why in that banner.
Nothing that reads checks.json can take an old verdict for a current one.
"""

import datetime as _dt
import os
import re
from dataclasses import dataclass, field
from pathlib import Path

from bioflight.analysis.report import site
from bioflight.analysis.report.html import esc, inconsistency_notes
from bioflight.analysis.tools import outdir
from bioflight.analysis.tools.checks import INCONSISTENCIES, records_json, role_counts
from bioflight.analysis.tools.paths import ROOT

__all__ = ["Document", "check_writable", "mark_stale", "STALE_JSON"]

STALE_JSON = "checks.stale.json"
#: The report's folder: what it writes (a folder from before the marker is known by these names).
REPORT_WRITER = outdir.Writer("report", "report")
_STALE_ID = 'id="stale-banner"'


@dataclass
class Section:
    """One section: its anchor, title, HTML body, the part heading it sits under and its page ('' = index)."""
    anchor: str
    title: str
    body: str
    part: str = ""
    page: str = ""


@dataclass
class Document:
    """A report being assembled: ``page`` (a subsystem's page), ``part`` (a heading within
    the page), ``add`` sections in order, then ``write``. Sections added before any
    ``page`` call sit on the index page."""
    title: str
    checks: list
    versions: dict
    intro: str = ""
    sections: list = field(default_factory=list)
    current_part: str = ""
    current_page: str = ""
    pages: list = field(default_factory=list)     #: [(slug, title, short title)] in order
    timings: dict = field(default_factory=dict)   #: seconds per step; checks.json carries them
    cached: dict = field(default_factory=dict)    #: {study title: True when it came from the cache}
    boards: list = field(default_factory=list)    #: ``report.readiness.Readiness`` boxes for the index

    def page(self, slug, title, short=None):
        """Start a subsystem's page (``<slug>.html``): the sections added after it go there."""
        if not re.fullmatch(r"[a-z0-9][a-z0-9-]*", slug) or slug == "index":
            raise ValueError(f"a page name is lower-case letters, digits and dashes, not {slug!r}")
        if slug not in [p[0] for p in self.pages]:
            self.pages.append((slug, title, short or title))
        self.current_page, self.current_part = slug, ""

    def part(self, title):
        """Start a part of the current page: the sections added after it are listed under its heading."""
        self.current_part = title

    def add(self, title, body, anchor=None):
        """Append a section to the current page; it is numbered in the order added. Returns its anchor."""
        anchor = anchor or f"s{len(self.sections) + 1}"
        self.sections.append(Section(anchor, title, body, self.current_part, self.current_page))
        return anchor

    # ------------------------------------------------------------------ summary
    def differing(self):
        return [c for c in self.checks if c.agreement == "differs"]

    def summary_html(self):
        n = role_counts(self.checks)
        failed = [c for c in self.checks if not c.passed]
        ok, total = n["check"]
        verdict = (f"<b>{ok} of {total} checks pass</b>"
                   + (f", <b class=fail>{len(failed)} FAIL</b>: " + ", ".join(esc(c.name) for c in failed)
                      if failed else ""))
        apart = [f"{n[role][0]} of {n[role][1]} {word} hold" for role, word in
                 (("identity", "identities"), ("record", "records")) if n[role][1]]
        if apart:
            verdict += (" (counted apart: " + ", ".join(apart) + "; an identity reads back the formula that built "
                        "its number, a record states a number against a design limit, neither tests the physics)")
        text = (f"{n['differs']} of the {n['compared']} results that the dissertation also states differ from it, "
                + ("each explained below." if not n["unexplained"] else
                   f"<b class=fail>{n['unexplained']} without an explanation</b>."))
        cls = "ok" if not failed and not n["unexplained"] else "bad"
        return (f'<div class="banner {cls}">{verdict}. {text} A check passes when the simulation agrees with this '
                "project's independent expectation (an equation of the dissertation evaluated with the board's "
                "values, a datasheet figure, a second method); agreement with the dissertation is a separate "
                "verdict.</div>")

    def differs_html(self):
        """The table of results that differ from the dissertation, with the explanations."""
        differs = self.differing()
        if not differs:
            return "<p>No result differs from a number the dissertation states.</p>"
        notes = inconsistency_notes(ROOT / INCONSISTENCIES)
        rows = ["<table><tr><th class=l>checks</th><th class=l>tests</th><th>dissertation</th><th>this project</th>"
                "<th>unit</th><th>check verdict</th><th class=l>why they differ</th></tr>"]
        groups = {}                     # the same result in several places (every channel) is one row
        for c in differs:
            groups.setdefault((c.explained_by, repr(c.dissertation), c.unit, f"{c.measured:.3g}"), []).append(c)
        used = []
        for group in groups.values():
            c = group[0]
            anchor = c.explained_by.split("#", 1)[1] if c.explained_by else None
            heading = notes.get(anchor, ("", ""))[0] if anchor else ""
            why = (f'<a href="#why-{esc(anchor)}">{esc(heading or anchor)}</a>' if anchor and anchor in notes
                   else '<span class="fail">no explanation found</span>')
            if anchor and anchor not in used:
                used.append(anchor)
            names = ", ".join(esc(g.name) for g in group)
            verdicts = "all pass" if all(g.passed for g in group) else "<b class=fail>FAIL</b>"
            rows.append(f"<tr><td class=l>{names}</td><td class=l>{esc(c.ref)}</td><td>{esc(c.dissertation)}</td>"
                        f"<td>{c.measured:.4g}</td><td>{esc(c.unit)}</td><td>{verdicts}</td><td class=l>{why}</td></tr>")
        paragraphs = "".join(f'<h3 id="why-{esc(a)}">{esc(notes[a][0])}</h3>{notes[a][1]}' for a in used if a in notes)
        return "\n".join(rows) + "</table>" + f"<details open><summary>The explanations ({esc(INCONSISTENCIES)})</summary>" \
            + paragraphs + "</details>"

    def record(self, stamp):
        failed = [c for c in self.checks if not c.passed]
        n = role_counts(self.checks)
        return {"generated": stamp, "versions": self.versions, "passed": not failed,
                "counts": {"total": len(self.checks), "failed": len(failed),
                           "checks": n["check"][1], "checks_failed": n["check"][1] - n["check"][0],
                           "identities": n["identity"][1], "identities_failed": n["identity"][1] - n["identity"][0],
                           "records": n["record"][1], "records_failed": n["record"][1] - n["record"][0],
                           "compared_with_dissertation": n["compared"],
                           "differ_from_dissertation": n["differs"],
                           "differ_unexplained": n["unexplained"]},
                "timings": self.timings, "cached": self.cached, "checks": [c.as_record() for c in self.checks]}

    def write(self, out_dir):
        """Write checks.json and the site into ``out_dir`` all at once; returns the paths of
        index.html and checks.json.

        The folder is replaced whole (``tools.outdir``): only when it is absent, empty or
        an earlier report's."""
        stamp = _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%d %H:%M UTC")

        def fill(fresh):
            (fresh / "checks.json").write_text(records_json(self.record(stamp)))
            pages = site.write_site(self, fresh, stamp)
            return pages[0], fresh / "checks.json"
        return outdir.replace_folder(Path(out_dir), REPORT_WRITER, fill)


def check_writable(out_dir):
    """Refuse an output folder that cannot be written, or that holds files an earlier
    report did not write (they would be lost), before any work is done."""
    outdir.check_folder(Path(out_dir), REPORT_WRITER)


def mark_stale(out_dir, reason):
    """Mark a previous report in ``out_dir`` as not describing the current sources: its
    verdicts become checks.stale.json and every page gets the banner. A folder without the
    report's marker is left alone (it is not a report)."""
    out = Path(out_dir)
    if not outdir.carries_marker(out, REPORT_WRITER):
        return
    record = out / "checks.json"
    if record.exists():
        os.replace(record, out / STALE_JSON)
    banner = (f'<div class="banner bad" {_STALE_ID}><b>Out of date.</b> {esc(reason)} This page is an earlier '
              f"run's and does not describe the current sources; its verdicts were moved to {STALE_JSON}.</div>")
    for page in sorted(out.glob("*.html")):
        _put_banner(page, banner)


def _put_banner(page, banner):
    text = page.read_text(encoding="utf-8", errors="replace")
    if _STALE_ID in text:
        start = text.index('<div class="banner bad" ' + _STALE_ID)
        end = text.index("</div>", start) + len("</div>")
        text = text[:start] + banner + text[end:]
    else:
        at = text.find("<body>")
        text = text[:at + 6] + banner + text[at + 6:] if at >= 0 else banner + text
    page.write_text(text, encoding="utf-8")
