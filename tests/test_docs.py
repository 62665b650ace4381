"""The docs hold: every shell command of README.md and docs/*.md runs as written (the quick ones here,
the rest in ``make docs-numbers``: sloshval/bench/readme.py), the README's sample of the validation table
is the suite's own output, and every dotted `sloshval.*` name and repository path that a comment, a
docstring or a doc mentions exists."""

import importlib
import io
import os
import re
import subprocess
import tokenize

import pytest

from sloshval.bench import readme

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


# ---------------------------------------------------------------- the docs' shell commands
def test_the_docs_commands_are_found(tmp_path):
    text = "\n".join([
        "```sh", "make install     # a comment", "sloshval run models/x.toml \\", "    --engine scipy", "```",
        "```", "$ sloshval fit models/a.toml --data b.csv", "fit of models/a.toml (output, not a command)", "```",
        "```sh", "sloshval fit SCENARIO --data FILE [--json]", "```", "", "    sloshval bench engines", "",
        "inline `sloshval modes models/scenarios/road-tanker.toml` and `sloshval sweep --tol` (an option)"])
    found = [c for _, c in _extract(text, tmp_path)]
    assert found == ["make install     # a comment", "sloshval run models/x.toml --engine scipy",
                     "sloshval fit models/a.toml --data b.csv", "sloshval bench engines",
                     "sloshval modes models/scenarios/road-tanker.toml"]


def _extract(text, root):
    """The commands ``doc_commands`` finds in a README.md of ``text`` (a folder of its own, no docs/)."""
    (root / "docs").mkdir()
    (root / "README.md").write_text(text)
    return readme.doc_commands(str(root))


def test_every_listed_command_is_in_the_docs():
    """The quick list, the timed commands and the make targets taken for them name commands the docs hold
    (no stale entry), and the docs hold every timed command."""
    docs = {readme.normal(c) for _, c in readme.doc_commands()}
    for command in readme.QUICK_DOC_COMMANDS:
        assert readme.normal(command) in docs, command
    for _what, command in readme.COMMANDS:
        assert readme.normal(command) in docs | {readme.normal(c) for c in readme.SAME_AS.values()}, command
    for target in readme.SAME_AS:
        assert target in docs, target


def test_make_targets_taken_for_a_timed_command_run_exactly_it():
    """docs-numbers runs `make validate` and `make test` once, as the timed commands they stand for: the
    Makefile's recipe of each target must be that command, run from .venv."""
    text = open(os.path.join(ROOT, "Makefile"), encoding="utf-8").read()
    for target, command in readme.SAME_AS.items():
        name = target.split()[1]
        recipe = re.search(rf"^{name}: \$\(STAMP\)\n\t(.+)$", text, flags=re.M)
        assert recipe, target
        line = recipe.group(1).replace("$(VENV)/bin/", "").replace("$(PY)", "python")
        assert readme.normal(line) == readme.normal(command), (target, line)


@pytest.mark.parametrize("command", readme.QUICK_DOC_COMMANDS)
def test_quick_docs_command_runs_as_written(command):
    proc = readme.run_doc_command(command, timeout=300)
    assert proc.returncode == 0, proc.stdout[-2000:]


def test_the_readme_sample_is_cut_from_the_suites_output():
    """The sample between the README's markers has the current table's header and only the rows, legend,
    references and notes of ``SAMPLE_CASES``; ``sample_block`` cuts exactly those from an output."""
    text = open(os.path.join(ROOT, "README.md"), encoding="utf-8").read()
    start, end = (text.index(m) for m in readme.SAMPLE_MARKERS)
    block = text[start:end].split("```")[1].strip("\n").splitlines()
    assert block[0].split() == ["id", "measured", "expected", "error", "tolerance", "checks", "verdict"]
    ids = {line.split(" ")[0] for line in block[2:] if line and not line.startswith((" ", "[", "*"))}
    ids.discard("")
    assert {i for i in ids if not re.match(r"\d+$", i)} <= set(readme.SAMPLE_CASES)
    output = "\n".join(["id  measured", "--  --------", "a  [1]", "fig10.omega-p  0.1*", "b  [2]",
                        "* the engine pair closest", "[1] a measured: 1", "[2] fig10.omega-p measured: x",
                        "    and more", "", "3 cases in 1.0 s: 3 pass", "  discrepancy a: no",
                        "  discrepancy fig10.omega-p: paper's claim missed:", "              the rest"])
    cut = readme.sample_block(output, cases=("fig10.omega-p",)).splitlines()
    assert cut == ["id  measured", "--  --------", "fig10.omega-p  0.1*", "* the engine pair closest", "",
                   "3 cases in 1.0 s: 3 pass", "  discrepancy fig10.omega-p: paper's claim missed:",
                   "              the rest"]
    replaced = readme.replace_block(f"x\n{readme.SAMPLE_MARKERS[0]}\nold\n{readme.SAMPLE_MARKERS[1]}\ny",
                                    readme.SAMPLE_MARKERS, "new")
    assert replaced == f"x\n{readme.SAMPLE_MARKERS[0]}\nnew\n{readme.SAMPLE_MARKERS[1]}\ny"


# ---------------------------------------------------------------- names and paths the text mentions
DOTTED = re.compile(r"(?<![\w/.])sloshval(?:\.[A-Za-z_]\w*)+")
PATH = re.compile(r"(?<![\w/.-])((?:sloshval|viz|tests|docs|models|native)/[\w./-]*\w)")
#: names that are not Python's: the MuJoCo plugin the native code registers (native/sloshval_wall.c), and the
#: placeholders of tests/test_names.py's docstring (``import sloshval.a.b as m``, ``sloshval.x``)
NOT_PYTHON = {"sloshval.wall", "sloshval.a.b", "sloshval.x"}
#: folders installed under another name (pyproject's package-dir): viz/ is sloshval/viz in the package
INSTALLED_AS = {"sloshval/viz": "viz"}
#: the packages being written now: their names resolve once they are
NEW = ("sloshval.liquid", "sloshval.engines.shallow_water", "docs/liquid.md", "docs/validity.md")
def _tracked():
    out = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True, check=True).stdout.split()
    return [f for f in out if f.endswith((".py", ".md", ".toml", ".xml", ".c", ".h")) or f == "Makefile"]


def _prose(path: str) -> str:
    """What a file says in words: a Python file's comments and strings (docstrings), any other file whole."""
    text = open(os.path.join(ROOT, path), encoding="utf-8").read()
    if not path.endswith(".py"):
        return text
    parts = []
    for tok in tokenize.generate_tokens(io.StringIO(text).readline):
        if tok.type in (tokenize.COMMENT, tokenize.STRING) or tok.type == getattr(tokenize, "FSTRING_MIDDLE", -1):
            parts.append(tok.string)
    return "\n".join(parts)


def _resolves(name: str) -> bool:
    parts = name.split(".")
    for i in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:i]))
        except ImportError:
            continue
        for attr in parts[i:]:
            if not hasattr(obj, attr):
                return False
            obj = getattr(obj, attr)
        return True
    return False


def _missing():
    bad = set()
    for path in _tracked():
        if path == "tests/test_docs.py":
            continue  # its strings are this test's data: the names it looks for, made-up commands
        text = _prose(path)
        for name in set(DOTTED.findall(text)):
            if name in NOT_PYTHON or name.startswith(NEW) or _resolves(name):
                continue
            bad.add((path, name))
        for ref in set(PATH.findall(text)):
            here = ref
            for installed, folder in INSTALLED_AS.items():
                if ref == installed or ref.startswith(installed + "/"):
                    here = folder + ref[len(installed):]
            if ref.startswith(NEW) or os.path.exists(os.path.join(ROOT, here)):
                continue
            bad.add((path, ref))
    return bad


def test_every_mentioned_name_and_path_exists():
    bad = _missing()
    assert not bad, sorted(bad)
