"""The package installs anywhere: a wheel built from the project's files carries its models (the package
data ``sloshval.models``), and, installed in a fresh virtual environment, runs ``sloshval validate
--quick`` from a folder outside the repository (``make wheel-check``).

The fresh environment has no site-packages of the system's; it borrows the dependencies (MuJoCo,
Pinocchio, scipy, Dask ...: 1.9 GB) from the environment running the tests, through a ``.pth`` file that
adds that environment's site-packages and replays its ``.pth`` hooks, all but the editable install's
(``__editable__*``), so that nothing of the repository is importable: the test checks that ``sloshval``
and its models are the wheel's, and that no entry of ``sys.path`` lies in the repository outside that
environment.
"""

import os
import re
import shutil
import subprocess
import sys
import sysconfig

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
#: what the wheel is built from: the files pyproject.toml and setup.py name (a copy, so that the build's own
#: build/ and egg-info stay out of the repository and no earlier build's files can slip into the wheel)
SOURCES = ("pyproject.toml", "setup.py", "README.md", "sloshval", "viz", "models", "native")
IGNORE = shutil.ignore_patterns("__pycache__", "*.pyc", "*.so", "*.egg-info", "build")


def _run(argv, **kw):
    out = subprocess.run(argv, capture_output=True, text=True, **kw)
    assert out.returncode == 0, f"{argv}: exit {out.returncode}\n{out.stdout[-4000:]}\n{out.stderr[-4000:]}"
    return out


def _deps_pth(site_packages: str) -> str:
    """A .pth that makes this environment's dependencies importable, without its editable sloshval."""
    lines = [site_packages]
    for name in sorted(os.listdir(site_packages)):
        if not name.endswith(".pth") or name.startswith("__editable__"):
            continue
        with open(os.path.join(site_packages, name)) as f:
            for line in f:
                line = line.rstrip("\n")
                if not line.strip() or line.startswith("#"):
                    continue
                lines.append(line if line.startswith(("import ", "import\t"))
                             else os.path.join(site_packages, line))
    return "\n".join(lines) + "\n"


@pytest.mark.slow
def test_a_wheel_installed_elsewhere_runs_the_quick_validation(tmp_path):
    src = tmp_path / "src"
    src.mkdir()
    for name in SOURCES:
        path = os.path.join(ROOT, name)
        if os.path.isdir(path):
            shutil.copytree(path, src / name, ignore=IGNORE)
        else:
            shutil.copy(path, src / name)
    dist = tmp_path / "dist"
    _run([sys.executable, "-m", "pip", "wheel", str(src), "--no-deps", "--quiet", "-w", str(dist)])
    (wheel,) = dist.glob("sloshval-*.whl")

    venv = tmp_path / "venv"
    _run([sys._base_executable, "-m", "venv", "--without-pip", str(venv)])
    python = str(venv / "bin" / "python")
    _run([sys.executable, "-m", "pip", "--python", python, "install", "--no-deps", "--quiet", str(wheel)])
    target = _run([python, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"]).stdout.strip()
    with open(os.path.join(target, "sloshval-deps.pth"), "w") as f:
        f.write(_deps_pth(sysconfig.get_paths()["purelib"]))

    work = tmp_path / "elsewhere"
    work.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME", "VIRTUAL_ENV")}
    where = _run([python, "-c", "import sys, sloshval, sloshval.core.resources as r\n"
                  "print(sloshval.__file__); print(r.models_dir()); print(*sys.path, sep='\\n')"],
                 cwd=work, env=env).stdout.splitlines()
    package, models, path = where[0], where[1], where[2:]
    assert package.startswith(target) and models == os.path.join(target, "sloshval", "models"), where
    assert os.path.isfile(os.path.join(models, "rig.xml")) and os.path.isfile(
        os.path.join(models, "scenarios", "sweep-lateral-harmonic.toml")), sorted(os.listdir(models))
    # the repository's own folders are not on the path (the environment lending the dependencies may sit in it)
    inside = lambda p, folder: os.path.realpath(p) == folder or os.path.realpath(p).startswith(folder + os.sep)
    repo, deps = os.path.realpath(ROOT), os.path.realpath(sys.prefix)
    assert not [p for p in path if p and inside(p, repo) and not inside(p, deps)], path

    out = _run([str(venv / "bin" / "sloshval"), "validate", "--quick"], cwd=work, env=env, timeout=1800)
    # exit 0: no case failed; the MuJoCo cases ran on the wheel's rigs; nothing was written where it ran
    passed = re.search(r"(\d+) pass", out.stdout)
    assert passed and int(passed.group(1)) > 0 and "mujoco-tree-vs-scipy" in out.stdout, out.stdout
    assert not os.listdir(work), os.listdir(work)
