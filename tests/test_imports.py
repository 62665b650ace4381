"""Imports run one way: no cycle among sloshval's modules, lazy (in-function) imports included."""

import ast
import pathlib

ROOT = pathlib.Path(__file__).resolve().parents[1] / "sloshval"


def _module_name(path: pathlib.Path) -> str:
    rel = path.relative_to(ROOT.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _edges() -> dict[str, set[str]]:
    modules = {_module_name(p): p for p in ROOT.rglob("*.py")}
    graph = {name: set() for name in modules}
    for name, path in modules.items():
        package = name if path.name == "__init__.py" else name.rpartition(".")[0]
        for node in ast.walk(ast.parse(path.read_text())):
            targets = []
            if isinstance(node, ast.ImportFrom):
                if node.level:
                    base = package.split(".")
                    base = base[: len(base) - (node.level - 1)]
                    mod = ".".join(base + ([node.module] if node.module else []))
                else:
                    mod = node.module or ""
                targets.append(mod)
                targets += [f"{mod}.{a.name}" for a in node.names]
            elif isinstance(node, ast.Import):
                targets += [a.name for a in node.names]
            for t in targets:
                if t in modules and t != name and not name.startswith(t + "."):
                    graph[name].add(t)
    return graph


def _cycle(graph):
    state, stack = {}, []

    def visit(n):
        state[n] = 1
        stack.append(n)
        for m in sorted(graph[n]):
            if state.get(m) == 1:
                return stack[stack.index(m):] + [m]
            if m not in state:
                found = visit(m)
                if found:
                    return found
        stack.pop()
        state[n] = 2
        return None

    for n in sorted(graph):
        if n not in state:
            found = visit(n)
            if found:
                return found
    return None


def test_no_import_cycle():
    # the package's __init__ re-exports everything and is imported by nobody inside the package
    graph = {k: {m for m in v if m != "sloshval"} for k, v in _edges().items()}
    cycle = _cycle(graph)
    assert cycle is None, " -> ".join(cycle)


def test_the_series_does_not_import_its_engine():
    graph = _edges()
    assert "sloshval.engines.sttt" not in graph["sloshval.theory.sttt.free"] | graph["sloshval.theory.orbits.periodic"] | graph["sloshval.theory.orbits.forced"]
    assert "sloshval.theory.orbits.periodic" not in graph["sloshval.theory.sttt.free"]


def test_help_and_excitations_load_neither_scipy_nor_mujoco():
    # start-up cost: `sloshval --help` and `sloshval excitations` must not pay for scipy (0.4 s) or MuJoCo
    import subprocess
    import sys

    code = ("import sys, contextlib, io\n"
            "from sloshval import cli\n"
            "with contextlib.redirect_stdout(io.StringIO()):\n"
            "    cli.main(['excitations'])\n"
            "    try:\n"
            "        cli.main(['--help'])\n"
            "    except SystemExit:\n"
            "        pass\n"
            "print(sorted(m for m in ('scipy', 'mujoco', 'matplotlib', 'rerun') if m in sys.modules))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]", out.stdout + out.stderr
