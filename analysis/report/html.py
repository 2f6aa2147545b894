"""Building blocks of the HTML report: figures that open full size on a click, tables of
checks (one row per check, or one column per channel), matrices with near-zero entries
shown as 0, and the inconsistency paragraphs of docs/.

A figure is a picture file beside the pages (``img/``), not embedded: the section HTML
carries a placeholder (``report.assets``) that the site writer (``report.site``) turns
into the file's relative path when it numbers the figures. A caption says what the reader
should see; a figure can name the checks that hold its claim (``checks=``), which the
caption then links with their verdicts, and say it compares a simulated frequency
response with an expectation (``bode=True``), which lists it on the index page.
"""

import html
import io
import math
import re
from pathlib import Path

import numpy as np
from markupsafe import Markup, escape

from bioflight.analysis.report import assets

__all__ = ["board_facts_table", "output_images_html", "esc", "fmt", "figure_html", "image_html", "checks_table",
           "channel_table", "matrix_table", "rows_table", "verdict", "agreement_cell", "markdown_paragraphs",
           "inconsistency_notes", "check_id", "Markup"]

#: Dots per inch of a figure's PNG: sharp at the page's width, some tens of kB a figure.
DPI = 110
#: Checks a caption names one by one; more are counted.
CAPTION_CHECKS = 6


def esc(text):
    return html.escape(str(text))


def fmt(x, digits=5, zero=None):
    """A number for a table: 5 significant figures; |x| <= ``zero`` shown as 0; None as a dash."""
    if x is None or (isinstance(x, str) and not x):
        return "—"
    if isinstance(x, (bool, np.bool_)):
        return "yes" if x else "no"
    if isinstance(x, (int, float, np.integer, np.floating)):
        x = float(x)
        if not math.isfinite(x):
            return "—" if math.isnan(x) else ("∞" if x > 0 else "−∞")
        if x == 0 or (zero is not None and abs(x) <= zero):
            return "0"
        return f"{x:.{digits}g}"
    return esc(x)


def check_id(name):
    """The anchor of a check's row in a checks table (check names are letters, digits, dots, underscores)."""
    return "c-" + re.sub(r"[^A-Za-z0-9_.-]", "-", str(name))


def _checks_note(checks):
    """The end of a caption: the checks that hold the figure's claim, linked, with their verdict."""
    if not checks:
        return ""
    failed = [c for c in checks if not c.passed]
    links = ", ".join(f'<a href="#{check_id(c.name)}">{esc(c.name)}</a>' for c in checks[:CAPTION_CHECKS])
    more = f" and {len(checks) - CAPTION_CHECKS} more" if len(checks) > CAPTION_CHECKS else ""
    state = ('<span class="pass">all pass</span>' if not failed else
             f'<span class="fail">{len(failed)} FAIL</span>: ' + ", ".join(esc(c.name) for c in failed))
    word = "check" if len(checks) == 1 else "checks"
    return f' <span class="fig-checks">Held by {len(checks)} {word} ({state}): {links}{more}.</span>'


def _figure_tag(src, alt, caption, checks=(), bode=False, wide=False, size=None):
    """``<figure>`` with the picture's placeholder ``src``; the site writer numbers it and fills the path.

    ``caption`` is escaped unless it is ``Markup`` (a caption that carries its own entities)."""
    checks = list(checks or ())
    body = str(escape(caption)) if caption else ""
    cap = f"<figcaption class=note>{body}{_checks_note(checks)}</figcaption>" if body or checks else ""
    attrs = (' class="wide"' if wide else "") + (' data-bode="1"' if bode else "")
    dims = f' width="{size[0]}" height="{size[1]}"' if size else ""
    return f'<figure{attrs}><img alt="{esc(alt)}" data-zoom="1" src="{src}"{dims}>{cap}</figure>'


def figure_html(fig, alt, caption="", *, checks=(), bode=False):
    """A matplotlib figure as a PNG file of the site, shown at its own size (at most the page width).

    ``caption``: what the reader should see in it; ``checks``: the checks whose verdicts
    hold that claim (linked from the caption); ``bode``: the figure compares a simulated
    frequency response with an expectation (listed on the index page)."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=DPI, metadata={"Software": None})
    width, height = (round(x * DPI) for x in fig.get_size_inches())
    try:
        import matplotlib.pyplot as plt
        if plt.fignum_exists(getattr(fig, "number", -1)):
            plt.close(fig)
    except ImportError:
        pass
    return _figure_tag(assets.register(buf.getvalue(), "png"), alt, caption, checks, bode, size=(width, height))


def image_html(path, alt, caption="", *, checks=()):
    """A picture file (SVG or PNG, e.g. what kicad-cli drew) shown full width, copied into the site."""
    path = Path(path)
    ext = {".svg": "svg", ".png": "png"}[path.suffix.lower()]
    return _figure_tag(assets.register(path.read_bytes(), ext), alt, caption, checks, wide=True)


def verdict(passed):
    return '<span class="pass">pass</span>' if passed else '<span class="fail">FAIL</span>'


def agreement_cell(check):
    """'agrees', 'differs' (linked to its explanation) or 'n/a'."""
    if check.agreement == "differs":
        if check.explained_by:
            anchor = check.explained_by.split("#", 1)[1]
            return f'<a class="differs" href="#why-{esc(anchor)}">differs</a>'
        return '<span class="fail">differs, unexplained</span>'
    return f'<span class="{check.agreement.replace("/", "")}">{esc(check.agreement)}</span>'


def _expected_cell(c):
    if c.kind == "bound":
        return ("&lt; " if c.strict else "≤ ") + fmt(c.tolerance)
    if c.kind == "floor":
        return "≥ " + fmt(c.tolerance)
    return fmt(c.expected)


def _tolerance_cell(c):
    if c.kind in ("bound", "floor"):
        return c.kind
    return f"{100 * c.tolerance:.3g} %" if c.kind == "relative" else f"± {c.tolerance:.3g}"


def checks_table(checks):
    """One row per check: what it tests, the dissertation's value and whether the result agrees
    with it, the independent expectation, the measured value, tolerance and verdict."""
    rows = ["<div class=scroll><table class=checks><tr><th class=l>check</th><th class=l>tests</th><th>dissertation</th><th>agreement</th>"
            "<th>expected (independent)</th><th>measured</th><th>difference</th><th>tolerance</th><th>unit</th>"
            "<th>verdict</th><th class=l>note</th></tr>"]
    for c in checks:
        tiny = 1e-9 * max(abs(c.expected), abs(c.measured)) if math.isfinite(c.measured) else None
        shown_zero = tiny is not None and abs(c.difference) <= tiny
        diff = "—" if c.kind in ("bound", "floor") else fmt(c.difference, zero=tiny) + (
            f" ({100 * c.difference / c.expected:+.3g} %)" if c.kind == "relative" and c.expected and not shown_zero
            else "")
        rows.append(f"<tr id=\"{check_id(c.name)}\"><td class=\"l name\">{esc(c.name)}</td><td class=l>{esc(c.ref)}</td><td>{fmt(c.dissertation)}</td>"
                    f"<td>{agreement_cell(c)}</td><td>{_expected_cell(c)}</td><td>{fmt(c.measured)}</td>"
                    f"<td>{diff}</td><td>{_tolerance_cell(c)}</td><td>{esc(c.unit)}</td><td>{verdict(c.passed)}</td>"
                    f"<td class='l note'>{esc(c.note)}</td></tr>")
    return "\n".join(rows) + "</table></div>"


def channel_table(columns, checks):
    """Checks that repeat per channel as one table: a row per quantity, a column per place.

    ``columns`` is [(label, name prefix)], e.g. ("board, fwd", "board_bandpass_fwd.");
    each cell shows measured / expected and the verdict; the dissertation's value, where
    it gives one, sits in its own column with the agreement of each place.
    """
    by = {(prefix, c.name[len(prefix):]): c for _, prefix in columns for c in checks if c.name.startswith(prefix)}
    quantities = list(dict.fromkeys(q for (_, q) in by))
    head = "".join(f"<th>{esc(label)}</th>" for label, _ in columns)
    rows = [f"<div class=scroll><table class=checks><tr><th class=l>quantity</th><th class=l>tests</th><th>unit</th><th>dissertation</th>{head}</tr>"]
    for q in quantities:
        cells, first = [], None
        for _, prefix in columns:
            c = by.get((prefix, q))
            if c is None:
                cells.append("<td>—</td>")
                continue
            first = first or c
            shown = (f"{fmt(c.measured)} {_expected_cell(c)}" if c.kind in ("bound", "floor")
                     else f"{fmt(c.measured)} / {fmt(c.expected)}")
            extra = f" · {agreement_cell(c)}" if c.dissertation is not None else ""
            cells.append(f'<td id="{check_id(c.name)}">{shown} {verdict(c.passed)}{extra}</td>')
        rows.append(f"<tr><td class=\"l name\">{esc(q)}</td><td class=l>{esc(first.ref)}</td><td>{esc(first.unit)}</td>"
                    f"<td>{fmt(first.dissertation)}</td>{''.join(cells)}</tr>")
    note = ("<p class=note>Each cell: measured / expected (for a bound: measured and its limit) and the verdict; "
            "where the dissertation gives the quantity, whether the result agrees with it.</p>")
    return "\n".join(rows) + "</table></div>" + note


def matrix_table(m, rows, cols, digits=4, bold=None):
    """A matrix as a table; entries below 1e-6 of its largest are shown as 0 (numerical
    residues of a superposition, not values)."""
    m = np.asarray(m)
    real = np.real(m) if not np.iscomplexobj(m) else m
    scale = float(np.nanmax(np.abs(real))) if np.size(real) and np.isfinite(np.nanmax(np.abs(real))) else 0.0
    zero = 1e-6 * scale if scale else None
    head = "<tr><th></th>" + "".join(f"<th>{esc(c)}</th>" for c in cols) + "</tr>"
    body = []
    for i, (r, row) in enumerate(zip(rows, real)):
        cells = []
        for j, v in enumerate(row):
            text = fmt(v, digits, zero)
            cells.append(f"<td><b>{text}</b></td>" if bold is not None and bold[i][j] else f"<td>{text}</td>")
        body.append(f"<tr><th>{esc(r)}</th>{''.join(cells)}</tr>")
    return f"<table>{head}{''.join(body)}</table>"


def rows_table(items, head, digits=4):
    out = "<table><tr>" + "".join(f"<th class=l>{esc(h)}</th>" for h in head) + "</tr>"
    for row in items:
        out += "<tr>" + "".join(f"<td class=l>{esc(c)}</td>" if isinstance(c, str) else f"<td>{fmt(c, digits)}</td>"
                                for c in row) + "</tr>"
    return out + "</table>"


def markdown_paragraphs(text):
    """The little Markdown docs/ uses (paragraphs, **bold**, `code`, lists) as HTML."""
    out = []
    for block in re.split(r"\n\s*\n", text.strip()):
        lines = [ln for ln in block.splitlines() if not ln.strip().startswith("<a id=")]
        if not lines:
            continue
        items = [ln for ln in lines if re.match(r"\s*[-*] ", ln)]
        inline = lambda s: re.sub(r"`([^`]+)`", r"<code>\1</code>", re.sub(r"\*\*(.+?)\*\*", r"<b>\1</b>", esc(s)))  # noqa: E731
        if items and len(items) == len(lines):
            bullets = [inline(re.sub(r"^\s*[-*] ", "", ln)) for ln in lines]
            out.append("<ul>" + "".join(f"<li>{b}</li>" for b in bullets) + "</ul>")
        else:
            text_block = " ".join(ln.strip() for ln in lines)
            text_block = re.sub(r"^#+\s*", "", text_block)
            out.append(f"<p>{inline(text_block)}</p>")
    return "\n".join(out)


def inconsistency_notes(path):
    """{anchor: (heading, html)} of the paragraphs of docs/inconsistencies.md, each introduced
    by ``<a id="anchor"></a>`` and a ``## heading``."""
    text = Path(path).read_text(encoding="utf-8")
    notes = {}
    parts = re.split(r'<a id="([a-z0-9-]+)"></a>\s*\n', text)
    for anchor, body in zip(parts[1::2], parts[2::2]):
        body = body.split('<a id="')[0]
        heading, _, rest = body.partition("\n")
        notes[anchor] = (re.sub(r"^#+\s*", "", heading).strip(), markdown_paragraphs(rest))
    return notes


def board_facts_table(summary):
    """A board's size, layers, routing, parts, rules and KiCad version (kicad.outputs.board_summary)."""
    rules = summary.get("rules", {})
    facts = [("size", f"{summary.get('width_mm', float('nan')):.1f} x {summary.get('height_mm', float('nan')):.1f} mm"),
             ("copper layers", f"{summary.get('layer_count', '?')} ({', '.join(summary.get('copper_layers', []))}), "
                               f"{summary.get('thickness_mm', '?')} mm"),
             ("routing", f"{summary.get('track_segments', '?')} track segments, {summary.get('vias', '?')} vias, "
                         f"widths {summary.get('track_widths_mm', '?')} mm, {summary.get('zones', '?')} zones"),
             ("parts on the board", str(summary.get("parts_on_board", "?"))),
             ("rules", ", ".join(f"{k} {x}" for k, x in rules.items()) if isinstance(rules, dict) else str(rules)),
             ("KiCad", str(summary.get("kicad", "")))]
    return "<table>" + "".join(f"<tr><th class=l>{esc(k)}</th><td class=l>{esc(x)}</td></tr>" for k, x in facts) \
        + "</table>"


def output_images_html(files, items):
    """The pictures among a board's outputs (``files``: name -> path) that exist, in the order of
    ``items`` ((name, alt) or (name, alt, caption)), each a figure with its caption (the alt text
    when none is given)."""
    return "".join(image_html(files[key], alt, rest[0] if rest else alt) for key, alt, *rest in items
                   if key in files and Path(files[key]).exists())
