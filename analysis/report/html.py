"""Building blocks of the HTML report: embedded images that open full size on a click,
tables of checks (one row per check, or one column per channel), matrices with
near-zero entries shown as 0, and the inconsistency paragraphs of docs/.

Everything is embedded (figures as PNG, KiCad's pictures as their own SVG or PNG), so
index.html stands alone: it can be mailed, archived as a CI artifact or opened from disk.
"""

import base64
import html
import io
import math
import re
from pathlib import Path

import numpy as np

__all__ = ["CSS", "SCRIPT", "board_facts_table", "output_images_html", "esc", "fmt", "figure_html", "image_html", "checks_table", "channel_table",
           "matrix_table", "rows_table", "verdict", "agreement_cell", "markdown_paragraphs", "inconsistency_notes"]

CSS = """body{font-family:system-ui,sans-serif;max-width:1180px;margin:auto;padding:1em;color:#222;line-height:1.4}
table{border-collapse:collapse;margin:.6em 0;font-size:13px}td,th{border:1px solid #ccc;padding:3px 7px;text-align:right;
vertical-align:top}th{background:#f3f3f3}td.l,th.l{text-align:left}.pass{color:#126b1e;font-weight:600}
.fail{color:#b00020;font-weight:700}.differs{color:#8a4b00;font-weight:600}.agrees{color:#126b1e}
.banner{padding:.6em 1em;border-radius:6px;margin:1em 0}.ok{background:#e5f5e8}.bad{background:#fde7ea}
.warn{background:#fff4e0}figure{margin:1em 0}figure img{max-width:100%;height:auto;border:1px solid #eee;cursor:zoom-in}
figure.wide img{width:100%}
img.inline{max-width:100%;cursor:zoom-in}code{background:#f5f5f5;padding:0 3px}.note{color:#555;font-size:13px}
td.note{min-width:22em;font-size:12px}td.l:first-child{word-break:break-word}
nav.toc ol{columns:2;font-size:14px}#lightbox{display:none;position:fixed;inset:0;background:rgba(0,0,0,.85);
overflow:auto;z-index:10;cursor:zoom-out}#lightbox img{display:block;margin:2em auto;max-width:none;background:#fff}
details{margin:.5em 0}summary{cursor:pointer}h1.part{border-top:3px solid #444;padding-top:.5em;margin-top:2em}
li.part{list-style:none;margin-top:.4em}"""

# a click on a figure shows it at its natural size on top of the page; another click closes it
SCRIPT = """<div id="lightbox" onclick="this.style.display='none'"><img alt="full size"></div>
<script>document.addEventListener('click',function(e){var t=e.target;if(t.tagName==='IMG'&&t.dataset.zoom){
var b=document.getElementById('lightbox');b.firstChild.src=t.src;b.style.display='block';}});</script>"""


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


def figure_html(fig, alt, caption=""):
    """A matplotlib figure as an embedded PNG at its own size (at most the page width)."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=130, metadata={"Software": None})
    try:
        import matplotlib.pyplot as plt
        if plt.fignum_exists(getattr(fig, "number", -1)):
            plt.close(fig)
    except ImportError:
        pass
    return _figure_tag(base64.b64encode(buf.getvalue()).decode(), "image/png", alt, caption)


def _figure_tag(data, mime, alt, caption, wide=False):
    cap = f"<figcaption class=note>{esc(caption)}</figcaption>" if caption else ""
    cls = ' class="wide"' if wide else ""
    return f'<figure{cls}><img alt="{esc(alt)}" data-zoom="1" src="data:{mime};base64,{data}">{cap}</figure>'



def image_html(path, alt, caption=""):
    """A picture file (SVG or PNG, e.g. what kicad-cli drew) embedded full width."""
    path = Path(path)
    mime = {".svg": "image/svg+xml", ".png": "image/png"}[path.suffix.lower()]
    return _figure_tag(base64.b64encode(path.read_bytes()).decode(), mime, alt, caption, wide=True)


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
    rows = ["<table><tr><th class=l>check</th><th class=l>tests</th><th>dissertation</th><th>agreement</th>"
            "<th>expected (independent)</th><th>measured</th><th>difference</th><th>tolerance</th><th>unit</th>"
            "<th>verdict</th><th class=l>note</th></tr>"]
    for c in checks:
        tiny = 1e-9 * max(abs(c.expected), abs(c.measured)) if math.isfinite(c.measured) else None
        shown_zero = tiny is not None and abs(c.difference) <= tiny
        diff = "—" if c.kind in ("bound", "floor") else fmt(c.difference, zero=tiny) + (
            f" ({100 * c.difference / c.expected:+.3g} %)" if c.kind == "relative" and c.expected and not shown_zero
            else "")
        rows.append(f"<tr><td class=l>{esc(c.name)}</td><td class=l>{esc(c.ref)}</td><td>{fmt(c.dissertation)}</td>"
                    f"<td>{agreement_cell(c)}</td><td>{_expected_cell(c)}</td><td>{fmt(c.measured)}</td>"
                    f"<td>{diff}</td><td>{_tolerance_cell(c)}</td><td>{esc(c.unit)}</td><td>{verdict(c.passed)}</td>"
                    f"<td class='l note'>{esc(c.note)}</td></tr>")
    return "\n".join(rows) + "</table>"


def channel_table(columns, checks):
    """Checks that repeat per channel as one table: a row per quantity, a column per place.

    ``columns`` is [(label, name prefix)], e.g. ("board, fwd", "board_bandpass_fwd.");
    each cell shows measured / expected and the verdict; the dissertation's value, where
    it gives one, sits in its own column with the agreement of each place.
    """
    by = {(prefix, c.name[len(prefix):]): c for _, prefix in columns for c in checks if c.name.startswith(prefix)}
    quantities = list(dict.fromkeys(q for (_, q) in by))
    head = "".join(f"<th>{esc(label)}</th>" for label, _ in columns)
    rows = [f"<table><tr><th class=l>quantity</th><th class=l>tests</th><th>unit</th><th>dissertation</th>{head}</tr>"]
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
            cells.append(f"<td>{shown} {verdict(c.passed)}{extra}</td>")
        rows.append(f"<tr><td class=l>{esc(q)}</td><td class=l>{esc(first.ref)}</td><td>{esc(first.unit)}</td>"
                    f"<td>{fmt(first.dissertation)}</td>{''.join(cells)}</tr>")
    note = ("<p class=note>Each cell: measured / expected (for a bound: measured and its limit) and the verdict; "
            "where the dissertation gives the quantity, whether the result agrees with it.</p>")
    return "\n".join(rows) + "</table>" + note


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
    ``items`` ((name, caption) pairs), each embedded with its caption."""
    return "".join(image_html(files[key], alt, alt) for key, alt in items
                   if key in files and Path(files[key]).exists())
