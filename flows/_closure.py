"""The code a stage uses: the ``ertchd`` import closure of its task, and the digest of its files.

A stage's store key and cache key carry :func:`closure_digest` of the ``ertchd`` modules its
task imports (:func:`function_imports`) instead of a digest of the whole library, so an edit
reruns only the stages whose code it touches: an edit under ``ertchd/bench/`` leaves the
demonstrations, the feature and the experiences cached, while an edit in
``ertchd/demo/synthetic/_stage.py`` reruns the demonstrations (and everything after them, whose inputs
then change).

How the closure is computed (statically, from the source text; nothing is imported)
    Every ``import`` and ``from … import`` of a module's text counts, at module level and inside
    functions alike (a function-local import runs when the stage calls that function), and
    ``if TYPE_CHECKING:`` blocks too (when in doubt, include).  Only modules of the ``ertchd``
    package are followed; a relative import is resolved against its module's package.

    Importing ``ertchd.a.b`` runs ``ertchd/__init__.py`` and ``ertchd/a/__init__.py`` first, so
    each parent package's ``__init__.py`` is part of the closure.  But a package ``__init__``
    mostly *re-exports* names of its submodules (``from ertchd.bench._stats import summary``),
    and following all of them would make any ``from ertchd.bench import X`` depend on all of
    ``ertchd/bench/`` (the report's markdown would rerun the trials).  So a package's
    ``__init__`` is read as two kinds of statements:

    - its re-exports, the module-level ``from … import name`` statements, are followed only for
      the names a stage actually asks the package for: ``from ertchd.bench import summary``
      follows ``ertchd.bench._stats``; a name that is a submodule
      (``from ertchd.tasks import box_place``) follows that submodule;
    - everything else (``import x``, ``from x import *``, imports inside functions) is followed
      whenever the ``__init__`` is in the closure, as Python runs it.

    Conservative fall-backs: a name the ``__init__`` neither re-exports nor has as a submodule
    (defined in the ``__init__`` itself), a plain ``import ertchd.pkg`` (any attribute may be
    used) and ``from ertchd.pkg import *`` follow all of the package's re-exports; an ``ertchd``
    module that is not found among the files makes the closure the whole library.

    The one assumption: a module the closure leaves out (a submodule that a package ``__init__``
    imports only to re-export names the stage does not use) changes nothing else when it is
    imported.  ``ertchd``'s modules define functions, classes and constants at import and have
    no import-time effects on other modules.

    Data files (not ``.py``) of a package whose ``__init__`` is in the closure are counted too
    (``ertchd/robot/elfin5.urdf``).

What a stage's closure starts from (:func:`function_imports`)
    The ``ertchd`` imports in the source of the task's function, and the module-level ``ertchd``
    imports of the module that defines it (helpers such as ``ertchd._progress`` that the task
    may use without importing them itself).  The flows' own code is keyed as before: by the
    task's source (:func:`flows._cache.source_digest`), not by the closure.

The digest of a closure is computed once per process (:func:`closure_digest` is cached), as
:func:`flows._refs.library_digest` is.  The whole-library digest stays where the question is
"the same ertchd?": the Dask workers' check (:func:`flows._checks.probe_worker`) and the
report's "code" line.
"""

from __future__ import annotations

import ast
import inspect
import textwrap
import threading
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path
from typing import Any

from ertchd._io import files_digest

PACKAGE = "ertchd"

Request = tuple[str, "tuple[str, ...] | None"]
"""An import: the module, and the names asked of it (None: the module as a whole)."""


def package_root() -> Path:
    """The folder of the installed ``ertchd`` package (read, not imported beyond its ``__init__``)."""
    import ertchd

    return Path(ertchd.__file__).parent


def _ours(module: str | None) -> bool:
    return module is not None and (module == PACKAGE or module.startswith(PACKAGE + "."))


def _absolute(module: str | None, level: int, package: str) -> str | None:
    """The absolute name of ``from <level dots><module> import …`` in (a module of) ``package``."""
    if level == 0:
        return module
    base = package.split(".")
    if level > 1:
        base = base[: len(base) - (level - 1)]
    return ".".join([*base, module] if module else base)


def _requests(tree: ast.AST, package: str) -> Iterable[tuple[ast.stmt, Request]]:
    """Every ``ertchd`` import of ``tree`` with the statement it is in."""
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                if _ours(alias.name):
                    yield node, (alias.name, None)
        elif isinstance(node, ast.ImportFrom):
            module = _absolute(node.module, node.level, package)
            if _ours(module):
                names = tuple(a.name for a in node.names)
                yield node, (module, None if "*" in names else names)


@dataclass(frozen=True)
class _Parsed:
    """A module's imports: ``eager`` followed whenever it is in the closure, ``reexports``
    (a package ``__init__``'s module-level ``from … import name``) only for the names asked."""

    eager: tuple[Request, ...]
    reexports: dict[str, Request] = field(default_factory=dict)


def _parse(path: Path, module: str, is_package: bool) -> _Parsed:
    """The imports of one file (parsed once per process and version of the file)."""
    st = path.stat()
    return _parse_file(path, st.st_mtime_ns, st.st_size, module, is_package)


_AST_LOCK = threading.Lock()
"""One ``ast.parse`` at a time in a process: CPython 3.11's AST converter keeps its recursion
depth in interpreter state, so two threads parsing at once (two runs' chains hashing their code)
can fail with "SystemError: AST constructor recursion depth mismatch"."""


@cache
def _parse_file(path: Path, mtime_ns: int, size: int, module: str, is_package: bool) -> _Parsed:
    with _AST_LOCK:
        tree = ast.parse(path.read_bytes(), filename=str(path))
    package = module if is_package else module.rpartition(".")[0]
    top = set(map(id, tree.body)) if is_package else set()
    eager: list[Request] = []
    reexports: dict[str, Request] = {}
    for stmt, (mod, names) in _requests(tree, package):
        if id(stmt) in top and isinstance(stmt, ast.ImportFrom) and names is not None:
            for alias in stmt.names:
                reexports[alias.asname or alias.name] = (mod, (alias.name,))
        else:
            eager.append((mod, names))
    return _Parsed(tuple(eager), reexports)


@dataclass
class _Walk:
    """One closure computation below ``root`` (the ``ertchd`` package folder)."""

    root: Path
    modules: set[str] = field(default_factory=set)
    done: set[Request] = field(default_factory=set)
    whole_library: bool = False

    def file(self, module: str) -> tuple[Path, bool] | None:
        """``(file, is_package)`` of an ``ertchd`` module, or None."""
        rel = Path(*module.split(".")[1:])
        if (self.root / rel / "__init__.py").is_file():
            return self.root / rel / "__init__.py", True
        if module != PACKAGE and (self.root / rel.with_suffix(".py")).is_file():
            return self.root / rel.with_suffix(".py"), False
        return None

    def parsed(self, module: str) -> tuple[_Parsed, bool] | None:
        found = self.file(module)
        if found is None:
            self.whole_library = True  # not among the files: when in doubt, everything
            return None
        path, is_package = found
        self.modules.add(module)
        return _parse(path, module, is_package), is_package

    def follow(self, request: Request) -> None:
        stack = [request]
        while stack:
            req = stack.pop()
            if req in self.done:
                continue
            self.done.add(req)
            module, names = req
            parts = module.split(".")
            # Importing a.b.c runs a's and a.b's __init__ first: their eager imports count.
            stack += [(".".join(parts[:i]), ()) for i in range(1, len(parts))]
            got = self.parsed(module)
            if got is None:
                continue
            info, is_package = got
            stack += info.eager
            if not is_package:
                continue  # a module: all its imports are eager
            for name in (() if names is None else names):
                if self.file(f"{module}.{name}") is not None:
                    stack.append((f"{module}.{name}", None))
                elif name in info.reexports:
                    stack.append(info.reexports[name])
                else:  # defined in the __init__ itself: it may use any of its re-exports
                    names = None
                    break
            if names is None:
                stack += info.reexports.values()

    def files(self) -> list[Path]:
        """The source files of the closure and the data files of its packages."""
        if self.whole_library:
            return sorted(f for f in self.root.rglob("*") if f.is_file() and _counted(f))
        out = set()
        for module in self.modules:
            path, is_package = self.file(module)  # type: ignore[misc]
            out.add(path)
            if is_package:
                out.update(f for f in path.parent.iterdir()
                           if f.is_file() and f.suffix != ".py" and _counted(f))
        return sorted(out)


def _counted(f: Path) -> bool:
    """A file of the package whose content the code depends on (the set that
    :func:`flows._refs.library_digest` counts)."""
    return f.suffix in {".py", ".urdf", ".json"} and "__pycache__" not in f.parts


def function_imports(*fns: Callable[..., Any]) -> tuple[Request, ...]:
    """The ``ertchd`` imports a stage's functions start from: those in each function's source
    and the module-level ones of the module that defines it (sorted, without repeats)."""
    found: set[Request] = set()
    for fn in fns:
        fn = inspect.unwrap(fn)
        module = inspect.getmodule(fn)
        package = module.__name__.rpartition(".")[0] if module is not None else ""
        with _AST_LOCK:
            tree = ast.parse(textwrap.dedent(inspect.getsource(fn)))
        found.update(req for _, req in _requests(tree, package))
        if module is not None:
            with _AST_LOCK:
                top = ast.parse(inspect.getsource(module)).body
            found.update(req for stmt in top if isinstance(stmt, (ast.Import, ast.ImportFrom))
                         for _, req in _requests(stmt, package))
    return tuple(sorted(found, key=lambda r: (r[0], r[1] or ())))


def _walk(requests: tuple[Request, ...], root: Path | None) -> _Walk:
    walk = _Walk(Path(root) if root is not None else package_root())
    for req in requests:
        walk.follow(req)
    return walk


def import_closure(requests: tuple[Request, ...], root: str | Path | None = None) -> tuple[str, ...]:
    """The ``ertchd`` modules reached from ``requests`` (sorted; ``("*",)`` when an import was
    not found among the files and the closure is the whole library).

    Parameters
    ----------
    requests : tuple of (str, tuple of str or None)
        Imports as :func:`function_imports` returns them.
    root : path, optional
        The ``ertchd`` package folder to read (default: the installed one; the tests pass a copy).
    """
    walk = _walk(tuple(requests), Path(root) if root is not None else None)
    return ("*",) if walk.whole_library else tuple(sorted(walk.modules))


@cache
def closure_digest(requests: tuple[Request, ...], root: str | Path | None = None) -> str:
    """SHA-256 (16 hex digits) over the files of the import closure of ``requests``: each
    file's path below the package and its bytes (once per process and set of imports).

    Parameters
    ----------
    requests, root
        As for :func:`import_closure`.
    """
    walk = _walk(tuple(requests), Path(root) if root is not None else None)
    return files_digest(walk.root, walk.files())[:16]
