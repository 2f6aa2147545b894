"""The report's pictures, kept apart from its HTML until the site is written.

A section is built as an HTML string long before the site's layout is known (which page
it lands on, which number its figures get), so a figure cannot name its file yet. It is
registered here instead, by the digest of its bytes, and the HTML carries a placeholder
``src="asset:<digest>.<ext>"``; ``report.site`` writes each picture a page uses into
``img/`` beside the pages and puts the relative path in its place. The same bytes
registered twice are one picture. The store lives as long as the process (a report's
pictures are some megabytes), so a document can be written more than once.
"""

import hashlib
import re
import threading

__all__ = ["register", "content", "PLACEHOLDER"]

#: A placeholder as it appears in a ``src`` attribute: the digest and the file type.
PLACEHOLDER = re.compile(r"asset:([0-9a-f]{24})\.(png|svg)")

_STORE = {}
_LOCK = threading.Lock()


def register(data, ext):
    """Keep ``data`` (bytes of a PNG or SVG) and return its placeholder ``asset:<digest>.<ext>``."""
    if ext not in ("png", "svg"):
        raise ValueError(f"a report picture is PNG or SVG, not {ext!r}")
    key = hashlib.sha256(data).hexdigest()[:24]
    with _LOCK:
        _STORE.setdefault(key, bytes(data))
    return f"asset:{key}.{ext}"


def content(key):
    """The bytes registered under ``key`` (the digest of a placeholder)."""
    with _LOCK:
        try:
            return _STORE[key]
        except KeyError:
            raise KeyError(f"report picture {key} was never registered in this process") from None
