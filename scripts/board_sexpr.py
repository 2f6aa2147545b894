"""Small helpers for KiCad's s-expression files, shared by the board_* design scripts.

Only what the generators need: find a top-level ``(symbol "NAME" ...)`` block in a
``.kicad_sym`` library as text, read the pins of such a block, and make stable
UUIDs from names so that regenerating a file gives the same bytes.
"""

import math
import re
import uuid

__all__ = ["block_at", "find_symbol_block", "parse", "symbol_pins", "stable_uuid", "fmt", "transform"]

_NAMESPACE = uuid.UUID("6f1c3c52-0f5e-4e52-9d3c-0ca11a7b0a4d")


def stable_uuid(*parts):
    """A UUID that depends only on ``parts`` (uuid5 in the project's namespace)."""
    return str(uuid.uuid5(_NAMESPACE, "/".join(str(p) for p in parts)))


def fmt(x):
    """A coordinate as KiCad writes it: up to 4 decimals, no trailing zeros."""
    text = f"{x:.4f}".rstrip("0").rstrip(".")
    return "0" if text in ("-0", "") else text


def block_at(text, start):
    """The balanced ``( ... )`` starting at ``text[start]`` (strings respected)."""
    depth, i, in_str = 0, start, False
    while i < len(text):
        ch = text[i]
        if in_str:
            if ch == "\\":
                i += 1
            elif ch == '"':
                in_str = False
        elif ch == '"':
            in_str = True
        elif ch == "(":
            depth += 1
        elif ch == ")":
            depth -= 1
            if depth == 0:
                return text[start:i + 1]
        i += 1
    raise ValueError("unbalanced parentheses")


def find_symbol_block(lib_text, name):
    """Text of the top-level symbol ``name`` in a .kicad_sym file."""
    match = re.search(r'^\t\(symbol "%s"\s*$' % re.escape(name), lib_text, re.MULTILINE)
    if not match:
        raise KeyError(f"symbol {name!r} not in library")
    return block_at(lib_text, match.start() + 1)


def parse(text):
    """Parse s-expression text into nested lists of str (strings unquoted)."""
    tokens = re.findall(r'"(?:[^"\\]|\\.)*"|\(|\)|[^\s()"]+', text)
    stack, cur = [], []
    for tok in tokens:
        if tok == "(":
            stack.append(cur)
            cur = []
        elif tok == ")":
            done = cur
            cur = stack.pop()
            cur.append(done)
        elif tok.startswith('"'):
            cur.append(tok[1:-1].replace('\\"', '"'))
        else:
            cur.append(tok)
    return cur[0] if len(cur) == 1 else cur


def symbol_pins(block_text):
    """{(unit, number): (x, y, angle)} for every pin of a library symbol block.

    Unit 0 means "common to all units". x, y are the pin's connection point in
    library coordinates (y up), angle its direction from that point to the body.
    """
    tree = parse(block_text)
    pins = {}
    for sub in tree:
        if isinstance(sub, list) and sub and sub[0] == "symbol":
            unit = int(sub[1].rsplit("_", 2)[-2])
            for item in sub:
                if isinstance(item, list) and item and item[0] == "pin":
                    at = next(x for x in item if isinstance(x, list) and x[0] == "at")
                    num = next(x for x in item if isinstance(x, list) and x[0] == "number")
                    pins[(unit, num[1])] = (float(at[1]), float(at[2]), float(at[3]))
    return pins


def transform(px, py, x, y, rot):
    """Library point (px, py) of a symbol placed at (x, y) rotated ``rot`` degrees."""
    c, s = round(math.cos(math.radians(rot))), round(math.sin(math.radians(rot)))
    rx, ry = px * c - py * s, px * s + py * c
    return round(x + rx, 4), round(y - ry, 4)
