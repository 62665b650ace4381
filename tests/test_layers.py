"""The layers of docs/design.md are a contract that import-linter checks (pyproject.toml,
``[tool.importlinter]``): the project keeps it, and the contract is not vacuous (a copy of the
package with one forbidden import added is refused, naming the broken contract). The linter reads
the package as it installs: sloshval/viz is a link to viz/, so a bare ``lint-imports`` sees viz too."""

import os
import shutil
import subprocess
import sys

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
LINT = os.path.join(os.path.dirname(sys.executable), "lint-imports")


def _stage(dest) -> None:
    """A copy of the package to break: sloshval/, its link sloshval/viz copied as the files of viz/."""
    ignore = shutil.ignore_patterns("__pycache__", "*.so")
    shutil.copytree(os.path.join(ROOT, "sloshval"), dest / "sloshval", ignore=ignore)


def _lint(cwd):
    # the linter imports the root package from the folder it runs in (the staged copy, not the installed tree)
    env = dict(os.environ, PYTHONPATH=str(cwd))
    return subprocess.run([LINT, "--no-cache", os.path.join(ROOT, "pyproject.toml")], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=120)


def test_the_project_keeps_its_layer_contracts(tmp_path):
    _stage(tmp_path)
    out = _lint(tmp_path)
    assert out.returncode == 0, out.stdout + out.stderr
    assert ", 0 broken." in out.stdout, out.stdout


def test_the_bare_repository_keeps_every_contract_viz_included():
    # `lint-imports` as a user runs it, from the repository: sloshval.viz is in the graph through the link (a
    # missing layer would stop the linter), and every contract is kept
    assert os.path.islink(os.path.join(ROOT, "sloshval", "viz"))
    assert os.path.realpath(os.path.join(ROOT, "sloshval", "viz")) == os.path.realpath(os.path.join(ROOT, "viz"))
    out = _lint(ROOT)
    assert out.returncode == 0 and "Contracts: 4 kept, 0 broken." in out.stdout, out.stdout + out.stderr


@pytest.mark.parametrize("module, line, contract", [
    # a low layer reaching up: the core importing the command line
    ("sloshval/core/checks.py", "import sloshval.commands.run", "layers"),
    # the MuJoCo engine borrowing the equations of motion
    ("sloshval/engines/mujoco/model.py", "import sloshval.model.equations", "never the equations of motion"),
    # the Pinocchio engine borrowing them
    ("sloshval/engines/pinocchio.py", "import sloshval.model.equations", "never the equations of motion"),
    # rerun outside viz
    ("sloshval/model/params.py", "import rerun", "nothing but viz imports rerun"),
    # a numerics module importing viz (viz sits above every layer but the command line)
    ("sloshval/model/params.py", "from sloshval.viz.recording import record_run", "layers"),
    # viz importing the command line it serves
    ("sloshval/viz/recording.py", "import sloshval.commands.run", "layers"),
])
def test_a_forbidden_import_breaks_the_contract(tmp_path, module, line, contract):
    _stage(tmp_path)
    path = tmp_path / module
    path.write_text(path.read_text() + f"\n{line}  # the forbidden edge under test\n")
    out = _lint(str(tmp_path))
    assert out.returncode != 0, out.stdout
    broken = out.stdout.split("Broken contracts")[-1]
    assert contract in broken and module.replace("/", ".").removesuffix(".py") in broken, out.stdout
