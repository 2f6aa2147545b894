"""Helpers shared by the tests of check families: the verdict of every check by name, and a
report section rendered into a one-section document."""

from bioflight.analysis.report.document import Document


def verdicts(checks):
    """{check name: passed} of a list of checks."""
    return {c.name: c.passed for c in checks}


def rendered_section(checks, html, tmp_path, title="section"):
    """The HTML of a document holding one section (``html``) and its ``checks``."""
    doc = Document(title, checks, {"control": "x"})
    doc.add(title, html)
    return doc.write(tmp_path / "r")[0].read_text()
