"""Every code block in README.md and docs/*.md runs as written.

The convention the documents follow (docs/architecture.md states it too):

- A ```python block whose first line is a comment naming a file (``# mdopt_uav_stub/plugin.py``)
  is that file of the plugin docs/writing-a-plugin.md builds. :func:`test_the_plugin_guide_runs`
  builds that plugin from those blocks, installs it and runs it.
- Every other ```python block runs: a document's blocks in order, as one script, so a later block
  may use an earlier block's names; in a fresh subprocess of this venv's python, from an empty
  temporary directory.
- Any other fence (```bash, ```console, ```text, ```yaml, ```toml, or a bare one) shows commands,
  files or output and is not run. Put commands that need the network, or take minutes, there.
  Their ``mdopt`` command lines are checked, though: a subcommand, and the option of a config
  group (``system=``, ``optimizer=``, ``executor=``, ``tracking=``, ``controller=``, ...), must be
  one ``mdopt --help`` lists.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import tomllib
from dataclasses import dataclass
from pathlib import Path

import pytest
import yaml

from support import history_rows, run_dir

ROOT = Path(__file__).resolve().parents[1]
DOCUMENTS = sorted([ROOT / "README.md", *(ROOT / "docs").glob("*.md")])
GUIDE = ROOT / "docs" / "writing-a-plugin.md"
FENCE = re.compile(r"^```(\w*)[^\n]*\n(.*?)^```[ \t]*$", re.MULTILINE | re.DOTALL)
FILE_COMMENT = re.compile(r"# ([\w./-]+\.py)\n")


@dataclass(frozen=True)
class Block:
    """One fenced code block: its language tag, its text and where it starts."""

    language: str
    text: str
    line: int

    @property
    def file(self) -> str | None:
        """The file a ``# path.py`` first line names, if any."""
        named = FILE_COMMENT.match(self.text)
        return named.group(1) if named else None


def blocks(document: Path) -> list[Block]:
    """The fenced code blocks of ``document``, in order."""
    text = document.read_text()
    return [
        Block(m.group(1), m.group(2), text.count("\n", 0, m.start()) + 1)
        for m in FENCE.finditer(text)
    ]


def script(document: Path) -> str:
    """The document's runnable python blocks as one script, each marked with its line."""
    runnable = [b for b in blocks(document) if b.language == "python" and b.file is None]
    return "".join(f"# {document.name}, line {b.line}\n{b.text}\n" for b in runnable)


def test_the_extractor_finds_every_kind_of_block() -> None:
    found = blocks(GUIDE)
    assert {"python", "toml", "yaml", ""} <= {b.language for b in found}
    assert {b.file for b in found} >= {"mdopt_uav_stub/plugin.py", "mdopt_uav_stub/evaluator.py", "tests/test_system.py"}


@pytest.mark.parametrize("document", [d for d in DOCUMENTS if script(d)], ids=lambda d: d.name)
def test_python_blocks_run(document: Path, tmp_path: Path) -> None:
    (tmp_path / "blocks.py").write_text(script(document))
    done = subprocess.run(
        [sys.executable, "blocks.py"], cwd=tmp_path, capture_output=True, text=True, timeout=300
    )
    assert done.returncode == 0, f"{document.name}: its python blocks fail:\n{done.stderr[-3000:]}"


SHELL_LINE = re.compile(r"^(?:\$ )?(?:\.venv/bin/)?mdopt (.*)$", re.MULTILINE)
SECTION = re.compile(r"^(\w[\w ]*?)(?: \(.*\))?:\n((?:  .*\n)+)", re.MULTILINE)
#: The help's sections whose entries are names to type, and the word that picks one.
SECTIONS = {"commands": None, "systems": "system", "optimizers": "optimizer", "executors": "executor",
            "trackers": "tracking", "experiments of the paper": "+experiment"}


def listed_names() -> dict[str | None, set[str]]:
    """What ``mdopt --help`` lists: subcommands under ``None``, each config group's options under its key."""
    mdopt = Path(sys.executable).with_name("mdopt")
    text = subprocess.run([mdopt, "--help"], capture_output=True, text=True, check=True, timeout=120).stdout
    names: dict[str | None, set[str]] = {}
    for section in SECTION.finditer(text):
        title, lines = section.group(1), section.group(2).splitlines()
        if title in SECTIONS:
            names[SECTIONS[title]] = _entries(lines, by_line=title in {"commands", "systems", "executors", "trackers"})
        elif title == "other config groups":
            for line in lines:
                group, options = line.split(maxsplit=1)
                names[group] = {o.strip() for o in options.split(",")}
    return names


def _entries(lines: list[str], by_line: bool) -> set[str]:
    if by_line:
        return {line.split()[0] for line in lines}
    return {name.strip() for line in lines for name in line.split(",")}


def command_lines() -> list[tuple[str, str]]:
    """Every ``mdopt ...`` line of a fence that is not run, with where it is."""
    found = []
    for document in DOCUMENTS:
        for block in blocks(document):
            if block.language != "python":
                found += [(f"{document.name}:{block.line}", m.group(1)) for m in SHELL_LINE.finditer(block.text)]
    return found


def test_command_lines_name_what_mdopt_lists() -> None:
    names, lines = listed_names(), command_lines()
    wrong = []
    for where, line in lines:
        words = line.split("#")[0].replace("'", " ").split()
        if words and "=" not in words[0] and not words[0].startswith("-") and words[0] not in names[None]:
            wrong.append(f"{where}: no command {words[0]!r}")
        for word in words:
            key, _, value = word.partition("=")
            for option in value.split(",") if key in names and value else ():
                if option not in names[key]:
                    wrong.append(f"{where}: {key}={option} is not one of {sorted(names[key])}")
    assert len(lines) > 20 and not wrong, "\n".join(wrong)


# -- the plugin guide --------------------------------------------------------------------------

#: The guide's plugin is installed under another name, so that it does not clash with the
#: uav_stub the venv already has: these replacements, in this order, rename it.
RENAMES = (("mdopt_uav_stub", "mdopt_guide_uav"), ("mdopt-uav-stub", "mdopt-guide-uav"), ("uav_stub", "guide_uav"))


def _renamed(text: str) -> str:
    for old, new in RENAMES:
        text = text.replace(old, new)
    return text


def build_guide_plugin(source: Path) -> None:
    """The guide's plugin in ``source``: its files from the guide's blocks, the rest from uav_stub.

    The guide shows ``pyproject.toml`` and every file that touches mdopt; the simulator
    modules and the YAML file it only describes come from ``plugins/uav_stub``.
    """
    example = ROOT / "plugins" / "uav_stub"
    shutil.copytree(
        example / "mdopt_uav_stub", source / "mdopt_uav_stub", ignore=shutil.ignore_patterns("__pycache__")
    )
    found = blocks(GUIDE)
    (pyproject,) = [b for b in found if b.language == "toml"]
    (source / "pyproject.toml").write_text(pyproject.text)
    (source / "README.md").write_text("the plugin of docs/writing-a-plugin.md\n")
    for block in found:
        if block.language == "python" and block.file is not None:
            target = source / block.file
            target.parent.mkdir(parents=True, exist_ok=True)
            target.write_text(block.text)
    for path in sorted(source.rglob("*"), key=lambda p: len(p.parts), reverse=True):
        if path.is_file() and path.suffix in {".py", ".toml", ".yaml"}:
            path.write_text(_renamed(path.read_text()))
        if _renamed(path.name) != path.name:
            path.rename(path.with_name(_renamed(path.name)))


@pytest.mark.slow
@pytest.mark.e2e
def test_the_plugin_guide_runs(tmp_path: Path) -> None:
    source, site, work = tmp_path / "source", tmp_path / "site", tmp_path / "work"
    work.mkdir()
    build_guide_plugin(source)
    assert tomllib.loads((source / "pyproject.toml").read_text())["project"]["entry-points"]["mdopt"] == {
        "guide_uav": "mdopt_guide_uav.plugin"
    }
    # Into a directory of its own, not the venv, so nothing is left to uninstall.
    installed = subprocess.run(
        [sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--no-build-isolation",
         "--target", str(site), str(source)],
        capture_output=True, text=True, timeout=300,
    )
    assert installed.returncode == 0, installed.stderr[-3000:]
    env = {**_environ(), "PYTHONPATH": str(site), "MDOPT_PLUGINS": "guide_uav"}
    mdopt = Path(sys.executable).with_name("mdopt")

    listed = subprocess.run([mdopt, "--help"], cwd=work, env=env, capture_output=True, text=True, timeout=120)
    assert listed.returncode == 0 and "guide_uav" in listed.stdout, listed.stderr

    ran = subprocess.run(
        [mdopt, "system=guide_uav", "optimizer=cma", "budget=8", "seed=0", "tracking=none", "executor=serial"],
        cwd=work, env=env, capture_output=True, text=True, timeout=300,
    )
    assert ran.returncode == 0, ran.stderr[-3000:]
    rows = history_rows(run_dir(work))
    assert len(rows) == 8 and {"waypoints_reached", "energy", "thrust_to_weight"} <= set(rows[0])
    assert yaml.safe_load((run_dir(work) / "best.yaml").read_text())["objective"] > 0

    # The guide's own conformance test, from a directory that is not the plugin's.
    tested = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", str(source / "tests" / "test_system.py")],
        cwd=work, env=env, capture_output=True, text=True, timeout=300,
    )
    assert tested.returncode == 0 and "1 passed" in tested.stdout, tested.stdout[-3000:]


def _environ() -> dict[str, str]:
    """This process's environment without what would change which plugins load."""
    return {k: v for k, v in os.environ.items() if k not in {"PYTHONPATH", "MDOPT_PLUGINS"}}
