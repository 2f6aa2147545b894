"""KiCad s-expression files (.kicad_sch, .kicad_pcb, .kicad_sym) as nested lists.

Kept free of package imports so that the design-step scripts, which run under
Debian's Python for its pcbnew module, can load it by path.
"""

import re

__all__ = ["parse_sexpr", "balanced"]

_TOKEN = re.compile(r'"(?:[^"\\]|\\.)*"|\(|\)|[^\s()"]+')


def parse_sexpr(text):
    """KiCad s-expression text -> nested lists of strings (quotes removed)."""
    stack, cur = [], []
    for tok in _TOKEN.findall(text):
        if tok == "(":
            stack.append(cur)
            cur = []
        elif tok == ")":
            if not stack:
                raise ValueError("unbalanced ')' in s-expression")
            done, cur = cur, stack.pop()
            cur.append(done)
        elif tok.startswith('"'):
            cur.append(re.sub(r'\\(.)', r'\1', tok[1:-1]))
        else:
            cur.append(tok)
    if stack:
        raise ValueError("unbalanced '(' in s-expression")
    return cur[0] if len(cur) == 1 else cur


def balanced(text, start):
    """The s-expression that opens at ``text[start]`` (a '('), up to its matching ')'; brackets
    inside quoted strings (descriptions, text) do not count."""
    depth, quoted, escaped = 0, False, False
    for i in range(start, len(text)):
        ch = text[i]
        if quoted:
            if escaped:
                escaped = False
            elif ch == "\\":
                escaped = True
            elif ch == '"':
                quoted = False
        elif ch == '"':
            quoted = True
        elif ch == "(":
            depth += 1
        elif ch == ")":
            depth -= 1
            if depth == 0:
                return text[start:i + 1]
    raise ValueError("unbalanced '(' in s-expression")
