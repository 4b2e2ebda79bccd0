"""A stage's keys carry the digest of the code it uses, its ``ertchd`` import closure (issue 23,
item 2): an edit reruns only the stages whose code it touches.

The edits are made in a copy of the package (``flows._closure.package_root`` pointed at it),
never in the real tree.
"""

from __future__ import annotations

import importlib
import shutil

import pytest

import flows._closure as closure
from flows._closure import function_imports, import_closure

HUMAN = ("demonstrations", "user-demonstrations", "feature", "experiences", "rrtc-experiences")


@pytest.fixture
def package_copy(tmp_path, monkeypatch):
    """A copy of the ``ertchd`` package that the closures are computed over (caches cleared
    before and after, so no other test sees its digests)."""
    import flows._stages  # noqa: F401  (registers the stages' imports)
    import flows._trials  # noqa: F401

    copy = tmp_path / "ertchd"
    shutil.copytree(closure.package_root(), copy, ignore=shutil.ignore_patterns("__pycache__"))
    monkeypatch.setattr(closure, "package_root", lambda: copy)
    closure.closure_digest.cache_clear()
    yield copy
    closure.closure_digest.cache_clear()


def _keys() -> dict[str, str]:
    """Each stage's store key for the same inputs, as :func:`flows._stage_tasks._stage_dir`
    composes it."""
    from flows._refs import stage_key
    from flows._stage_tasks import _IMPORTS, _SOURCES, stage_code

    closure.closure_digest.cache_clear()  # the edit is new to this process's cache
    return {s: stage_key(s, stage_code(s), source=_SOURCES.get(s, ""), task="box_place") for s in _IMPORTS}


def _edit(copy, rel: str) -> None:
    f = copy / rel
    f.write_text(f.read_text() + "\n# an edit\n")


def test_an_edit_under_bench_leaves_the_human_stages_cached(package_copy):
    before = _keys()
    _edit(package_copy, "bench/_markdown.py")
    after = _keys()
    for stage in HUMAN:
        assert after[stage] == before[stage], stage
    assert after["report"] != before["report"]
    assert after["trials"] == before["trials"]  # the report's markdown is not the trials' code
    _edit(package_copy, "bench/_execute.py")
    assert _keys()["trials"] != after["trials"]


def test_an_edit_in_the_demonstrations_code_reruns_them(package_copy):
    before = _keys()
    _edit(package_copy, "demo/synthetic/_stage.py")
    after = _keys()
    assert after["demonstrations"] != before["demonstrations"]
    assert after["report"] == before["report"]  # the report reads the trials, not the demo code


def test_a_data_file_of_the_package_counts(package_copy):
    before = _keys()
    _edit(package_copy, "robot/elfin5.urdf")
    after = _keys()
    assert all(after[s] != before[s] for s in ("demonstrations", "trials", "plans"))


def test_reexports_are_followed_for_the_names_asked_only():
    one = import_closure((("ertchd.bench", ("summary",)),))
    assert {"ertchd", "ertchd.bench", "ertchd.bench._stats"} <= set(one)
    assert "ertchd.bench._markdown" not in one and "ertchd.bench._execute" not in one
    whole = import_closure((("ertchd.bench", None),))  # `import ertchd.bench`: any attribute
    assert {"ertchd.bench._markdown", "ertchd.bench._execute"} <= set(whole)
    # a name that is a submodule follows the submodule
    assert "ertchd.tasks.box_place" in import_closure((("ertchd.tasks", ("box_place",)),))
    # an ertchd module not among the files: the whole library, to be safe
    assert import_closure((("ertchd.no_such_module", None),)) == ("*",)


def test_function_local_imports_and_the_module_imports_count():
    def uses_the_report():
        from ertchd.bench import write_report

        return write_report

    found = dict(function_imports(uses_the_report))
    assert found["ertchd.bench"] == ("write_report",)
    assert "ertchd.bench._markdown" in import_closure(function_imports(uses_the_report))
    # this module's own ertchd-free imports add nothing else
    assert set(found) == {"ertchd.bench"}


@pytest.mark.parametrize("stage", ["demonstrations", "experiences", "report", "plans", "trials"])
def test_the_closure_has_the_module_of_every_name_it_imports(stage):
    """Against Python's own answer: for every ``from ertchd.X import name`` of every module in a
    stage's closure, the module that defines ``name`` (its ``__module__``, or the submodule)
    is in the closure too."""
    import ast

    import flows._stages  # noqa: F401
    import flows._trials  # noqa: F401
    from flows._stage_tasks import stage_modules

    modules = set(stage_modules(stage))
    assert modules != {"*"}
    for name in modules:
        mod = importlib.import_module(name)
        is_package = mod.__file__.endswith("__init__.py")
        tree = ast.parse(open(mod.__file__).read())
        for stmt, (src, names) in closure._requests(tree, name if is_package else name.rpartition(".")[0]):
            if is_package and stmt in tree.body:
                continue  # a package's re-exports: followed only for the names asked of it
            for n in names or ():
                obj = getattr(importlib.import_module(src), n)
                where = obj.__name__ if hasattr(obj, "__path__") or type(obj).__name__ == "module" \
                    else getattr(obj, "__module__", src)
                if where and where.startswith("ertchd"):
                    assert where in modules, f"{stage}: {name} imports {n} from {src} ({where})"
