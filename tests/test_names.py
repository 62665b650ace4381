"""Names that cannot trap: ``import sloshval.a.b as m`` always gives the module, and ``sloshval.x`` means
one thing whatever was imported before it.

* no module defines a function or class of its own name (``sloshval.precision.study`` was the module and,
  through the package's re-export, the function);
* no package's ``__init__`` binds a submodule's name to anything but that submodule;
* no top-level export shares its name with a subpackage or module of sloshval (``import sloshval.fit``
  once rebound the function ``sloshval.fit`` to the package);
* the error family is importable from the top level.

Read from the source (ast), viz/ as sloshval.viz, nothing imported but ``sloshval`` itself.
"""

import ast
import pathlib

import pytest

import sloshval

ROOT = pathlib.Path(__file__).resolve().parents[1]
TREES = {"sloshval": ROOT / "sloshval", "sloshval.viz": ROOT / "viz"}


def _modules() -> dict[str, pathlib.Path]:
    out = {}
    for prefix, tree in TREES.items():
        for path in tree.rglob("*.py"):
            parts = list(path.relative_to(tree).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts.pop()
            out[".".join([prefix, *parts])] = path
    return out


MODULES = _modules()


def _bindings(path: pathlib.Path):
    """(name, kind, source) of each top-level binding: kind "def", "assign" or "import" (source: the module
    imported from, absolute)."""
    for node in ast.parse(path.read_text()).body:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            yield node.name, "def", None
        elif isinstance(node, ast.Assign):
            for t in node.targets:
                if isinstance(t, ast.Name):
                    yield t.id, "assign", None
        elif isinstance(node, ast.ImportFrom) and not node.level:
            for a in node.names:
                yield a.asname or a.name, "import", f"{node.module}.{a.name}"


def test_no_module_defines_its_own_name():
    same = [name for name, path in MODULES.items() if path.name != "__init__.py"
            for bound, kind, _ in _bindings(path) if kind == "def" and bound == name.rpartition(".")[2]]
    assert not same, same


def test_no_package_shadows_its_submodules():
    bad = []
    for name, path in MODULES.items():
        if path.name != "__init__.py":
            continue
        subs = {m.rpartition(".")[2] for m in MODULES if m.rpartition(".")[0] == name}
        for bound, kind, source in _bindings(path):
            if bound in subs and source != f"{name}.{bound}":
                bad.append(f"{name}.{bound} ({kind} {source or ''})")
    assert not bad, bad


def test_no_top_level_export_is_a_subpackage_name():
    subs = {m.split(".")[1] for m in MODULES if m.count(".") >= 1}
    assert subs >= {"fitting", "precision", "sweeps", "viz"}, subs
    assert not subs & set(sloshval.__all__), subs & set(sloshval.__all__)


@pytest.mark.parametrize("name", ["SloshvalError", "InputError", "OutputError", "EngineError",
                                  "EngineUnavailable", "AccuracyWarning"])
def test_the_error_family_is_exported_at_the_top_level(name):
    from sloshval.core import errors

    assert name in errors.__all__ and name in sloshval.__all__ and getattr(sloshval, name) is getattr(errors, name)
