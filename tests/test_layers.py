"""The layers of docs/design.md are a contract that import-linter checks (pyproject.toml,
``[tool.importlinter]``): the project keeps it, and the contract is not vacuous (a copy of the
package with one forbidden import added is refused, naming the broken contract)."""

import os
import shutil
import subprocess
import sys

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
LINT = os.path.join(os.path.dirname(sys.executable), "lint-imports")


def _lint(cwd):
    # the linter imports the root packages from the folder it runs in (the copy, not the installed tree)
    env = dict(os.environ, PYTHONPATH=cwd)
    return subprocess.run([LINT, "--no-cache"], cwd=cwd, env=env, capture_output=True, text=True, timeout=120)


def test_the_project_keeps_its_layer_contracts():
    out = _lint(ROOT)
    assert out.returncode == 0, out.stdout + out.stderr
    assert ", 0 broken." in out.stdout, out.stdout


@pytest.mark.parametrize("module, line, contract", [
    # a low layer reaching up: the core importing the command line
    ("sloshval/core/checks.py", "import sloshval.commands.run", "layers"),
    # the MuJoCo engine borrowing the equations of motion
    ("sloshval/engines/mujoco/model.py", "import sloshval.model.equations", "never the equations of motion"),
    # the Pinocchio engine borrowing them
    ("sloshval/engines/pinocchio.py", "import sloshval.model.equations", "never the equations of motion"),
    # rerun outside viz
    ("sloshval/model/params.py", "import rerun", "nothing but viz imports rerun"),
])
def test_a_forbidden_import_breaks_the_contract(tmp_path, module, line, contract):
    for name in ("sloshval", "viz"):
        shutil.copytree(os.path.join(ROOT, name), tmp_path / name, ignore=shutil.ignore_patterns("__pycache__", "*.so"))
    shutil.copy(os.path.join(ROOT, "pyproject.toml"), tmp_path / "pyproject.toml")
    path = tmp_path / module
    path.write_text(path.read_text() + f"\n{line}  # the forbidden edge under test\n")
    out = _lint(str(tmp_path))
    assert out.returncode != 0, out.stdout
    broken = out.stdout.split("Broken contracts")[-1]
    assert contract in broken and module.replace("/", ".").removesuffix(".py") in broken, out.stdout
