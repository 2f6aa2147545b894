"""A cache for results that do not depend on the circuit (scene renders, the Monte Carlo
identification, 3D board renders), keyed by a digest of everything they do depend on.

A key is the SHA-256 of the inputs given to :func:`digest`: settings (their repr), the
text of the source files that compute the result, and input files. Change any of them
and the key changes, so a stale entry is never read; nothing is ever invalidated by
hand. Entries live in ``build/cache/<kind>/<key>.<ext>``; ``make clean`` removes them,
and ``BIOFLIGHT_NO_CACHE=1`` turns reading off (entries are still written).
"""

import ast
import hashlib
import os
import pickle
import tempfile
from pathlib import Path

from bioflight.analysis.tools import pickling as _pickling  # noqa: F401  (registers StateSpace)
from bioflight.analysis.tools.paths import BUILD_DIR, ROOT

__all__ = ["digest", "cache_path", "load", "store", "cached", "cached_file", "store_file", "source_closure",
           "CACHE_DIR"]

CACHE_DIR = BUILD_DIR / "cache"


def digest(*items):
    """Hex SHA-256 of ``items``: a Path is read (a folder file by file, sorted), anything
    else is taken by its repr."""
    h = hashlib.sha256()
    for item in items:
        if isinstance(item, Path):
            files = sorted(p for p in item.rglob("*") if p.is_file()) if item.is_dir() else [item]
            for f in files:
                h.update(f.name.encode())
                h.update(f.read_bytes() if f.exists() else b"<missing>")
        else:
            h.update(repr(item).encode())
        h.update(b"\0")
    return h.hexdigest()


def cache_path(kind, key, ext="pickle"):
    return CACHE_DIR / kind / f"{key}.{ext}"


def _enabled():
    return os.environ.get("BIOFLIGHT_NO_CACHE", "") in ("", "0")


def load(kind, key):
    """The stored object, or None when there is none (or reading is off)."""
    path = cache_path(kind, key)
    if not _enabled() or not path.exists():
        return None
    try:
        with path.open("rb") as fh:
            return pickle.load(fh)
    except (OSError, pickle.UnpicklingError, EOFError, AttributeError, ImportError):
        return None            # a damaged or foreign entry is recomputed, never trusted


def store(kind, key, obj):
    """Write ``obj`` atomically (a partial entry is never visible); returns the path."""
    path = cache_path(kind, key)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=path.parent, prefix=".tmp-", delete=False) as fh:
            pickle.dump(obj, fh, protocol=pickle.HIGHEST_PROTOCOL)
        os.replace(fh.name, path)
    except OSError:
        return None            # a read-only build folder only costs speed
    return path


def cached(kind, key, compute):
    """``compute()`` unless an entry for ``key`` exists; returns (object, was_cached)."""
    hit = load(kind, key)
    if hit is not None:
        return hit, True
    obj = compute()
    store(kind, key, obj)
    return obj, False


def cached_file(kind, key, ext):
    """Path of a stored file entry, or None."""
    path = cache_path(kind, key, ext)
    return path if _enabled() and path.exists() else None


def store_file(kind, key, source, ext):
    """Copy the file ``source`` into the cache atomically; returns the entry's path or None."""
    path = cache_path(kind, key, ext)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=path.parent, prefix=".tmp-", delete=False) as fh:
            fh.write(Path(source).read_bytes())
        os.replace(fh.name, path)
    except OSError:
        return None
    return path


def _module_file(name):
    """The source file of the bioflight module ``name`` (dotted), or None when it is not one."""
    parts = name.split(".")
    if parts[0] != "bioflight":
        return None
    base = ROOT.joinpath(*parts[1:])
    for candidate in (base.with_suffix(".py"), base / "__init__.py"):
        if candidate.is_file():
            return candidate
    return None


def _imports(path, name):
    """Dotted names of the bioflight modules ``path`` (module ``name``) imports, at any depth of
    its code (imports inside functions count), plus the packages on their way."""
    tree = ast.parse(path.read_text(), filename=str(path))
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[:len(base) - node.level + 1]
                module = ".".join(base + ([node.module] if node.module else []))
            else:
                module = node.module or ""
            found.add(module)
            found.update(f"{module}.{alias.name}" for alias in node.names)   # names that are submodules
    out = set()
    for dotted in found:
        parts = dotted.split(".")
        out.update(".".join(parts[:k]) for k in range(1, len(parts) + 1))
    return {m for m in out if _module_file(m) is not None}


def source_closure(*modules):
    """The source files of ``modules`` (dotted bioflight names) and of every bioflight module they
    import, directly or not, sorted: what a result computed by them can depend on in code.

    Read from the files' import statements (not from ``sys.modules``), so it is the same in every
    process and does not depend on what happened to be imported before."""
    todo, seen = list(modules), {}
    while todo:
        name = todo.pop()
        path = _module_file(name)
        if path is None:
            raise ValueError(f"source_closure: {name!r} is not a module of the bioflight package")
        if name in seen:
            continue
        seen[name] = path
        parents = {name.rsplit(".", k)[0] for k in range(1, name.count("."))}     # imported on the way
        todo.extend((_imports(path, name) | {p for p in parents if _module_file(p)}) - seen.keys())
    return sorted(set(seen.values()))
