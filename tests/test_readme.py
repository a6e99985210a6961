"""Every ```python and ```bash block of README.md and of the how-to pages (docs/howto/*.md)
runs as written from the repository root.

The blocks of the ``## Quickstart`` section are left out (they install the package and rerun
the paper's experiments, minutes of work that CI does on its own). Every other block runs, in
the order of the README, in one temporary directory that mirrors the repository root (a symlink
per top-level entry), so relative paths such as ``examples/data/reach/*.csv`` resolve while the
files a block writes land in the temporary directory; a later block may use an earlier one's
output. ``promp`` in a bash block is this checkout's ``python -m promp.cli``.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path
from typing import NamedTuple

import pytest

ROOT = Path(__file__).resolve().parents[1]
SKIPPED_SECTIONS = ("Quickstart",)
FENCE = re.compile(r"^```(\w*)[^\n]*\n(.*?)^```\s*$", re.MULTILINE | re.DOTALL)


class Block(NamedTuple):
    language: str
    section: str
    line: int
    code: str


def readme_blocks(text: str) -> list[Block]:
    """The python and bash blocks of ``text``, with their section and first line."""
    headings = [(m.start(), m.group(1).strip()) for m in re.finditer(r"^##\s+(.*)$", text, re.M)]
    blocks = []
    for m in FENCE.finditer(text):
        lang = m.group(1).lower()
        if lang not in ("python", "bash"):
            continue
        section = next((h for pos, h in reversed(headings) if pos < m.start()), "")
        if section in SKIPPED_SECTIONS:
            continue
        blocks.append(Block(lang, section, text.count("\n", 0, m.start()) + 2, m.group(2)))
    return blocks


BLOCKS = readme_blocks((ROOT / "README.md").read_text(encoding="utf-8"))
HOWTO = {
    p.name: readme_blocks(p.read_text(encoding="utf-8"))
    for p in sorted((ROOT / "docs" / "howto").glob("*.md"))
}
HOWTO_BLOCKS = [(name, b) for name, blocks in HOWTO.items() for b in blocks]


def test_blocks_found() -> None:
    assert {b.language for b in BLOCKS} == {"python", "bash"}
    text = "## Quickstart\n```bash\nskip\n```\n## Other\n```python\nx = 1\n```\n```\nlayout\n```\n"
    assert readme_blocks(text) == [Block("python", "Other", 7, "x = 1\n")]


@pytest.fixture(scope="module")
def workdir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    work = tmp_path_factory.mktemp("readme")
    for entry in ROOT.iterdir():
        if entry.name not in (".git",) and not entry.name.startswith(".pytest"):
            (work / entry.name).symlink_to(entry)
    bin_dir = work / ".bin"
    bin_dir.mkdir()
    shim = bin_dir / "promp"
    shim.write_text(f'#!/bin/sh\nexec "{sys.executable}" -m promp.cli "$@"\n', encoding="utf-8")
    shim.chmod(0o755)
    return work


def _env(work: Path) -> dict[str, str]:
    env = dict(os.environ)
    src = str(ROOT / "src")
    env["PYTHONPATH"] = src + os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else src
    env["PATH"] = str(work / ".bin") + os.pathsep + env.get("PATH", "")
    env.setdefault("OMP_NUM_THREADS", "1")
    env["MPLBACKEND"] = "Agg"
    return env


def _run(block: Block, workdir: Path, source: str) -> None:
    if block.language == "python":
        argv = [sys.executable, "-c", block.code]
    else:
        argv = ["bash", "-euo", "pipefail", "-c", block.code]
    proc = subprocess.run(
        argv, cwd=workdir, env=_env(workdir), capture_output=True, text=True, timeout=300
    )
    assert proc.returncode == 0, (
        f"{source} line {block.line} ({block.section}) failed with exit code "
        f"{proc.returncode}:\n{proc.stderr[-3000:]}"
    )


@pytest.mark.parametrize("block", BLOCKS, ids=[f"{b.language}-line{b.line}" for b in BLOCKS])
def test_readme_block_runs(block: Block, workdir: Path) -> None:
    _run(block, workdir, "README.md")


def test_howto_pages_have_blocks() -> None:
    assert len(HOWTO) >= 7
    assert sum(b.language == "python" for _, b in HOWTO_BLOCKS) >= 6


@pytest.mark.parametrize(
    ("page", "block"),
    HOWTO_BLOCKS,
    ids=[f"{name}-{b.language}-line{b.line}" for name, b in HOWTO_BLOCKS],
)
def test_howto_block_runs(page: str, block: Block, workdir: Path) -> None:
    _run(block, workdir, f"docs/howto/{page}")
