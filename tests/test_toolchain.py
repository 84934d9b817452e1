"""The development tools are pinned in one place (pyproject's ``lint`` extra) that CI, pre-commit and ``dev`` read."""

from __future__ import annotations

import re
import tomllib
from importlib import metadata
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())
EXTRAS = PYPROJECT["project"]["optional-dependencies"]


def _pins() -> dict[str, str]:
    pins = {}
    for requirement in EXTRAS["lint"]:
        match = re.fullmatch(r"([A-Za-z0-9_.-]+)==([0-9][0-9A-Za-z.]*)", requirement)
        assert match, f"lint extra entry {requirement!r} is not an exact pin NAME==VERSION"
        pins[match[1].lower()] = match[2]
    return pins


def test_lint_extra_pins_ruff_and_mypy_exactly() -> None:
    assert set(_pins()) >= {"ruff", "mypy"}


def test_dev_extra_takes_the_pins_and_names_no_tool_of_its_own() -> None:
    dev = EXTRAS["dev"]
    assert any("lint" in entry for entry in dev if entry.startswith("biped-balance[")), dev
    for tool in _pins():
        assert not any(re.match(rf"{tool}\b", entry, re.IGNORECASE) for entry in dev), (tool, dev)


def test_ci_installs_the_lint_extra_and_no_unpinned_tool() -> None:
    ci = (ROOT / ".ci" / "run").read_text()
    install = next(line for line in ci.splitlines() if "pip install" in line and "[test" in line)
    assert "lint" in install, install
    for tool in _pins():
        assert not re.search(rf"[\"' ]{tool}\s*[<>=~]", ci), f".ci/run names its own {tool} version"


def test_pre_commit_runs_the_installed_tools_not_its_own_revisions() -> None:
    config = (ROOT / ".pre-commit-config.yaml").read_text()
    assert "rev:" not in config, "a pinned hook repository would be a second place for the tool versions"
    for hook in ("ruff", "ruff-format", "mypy"):
        assert re.search(rf"- id: {hook}\n", config), hook


@pytest.mark.parametrize("tool", sorted(_pins()))
def test_installed_tool_matches_its_pin(tool: str) -> None:
    try:
        installed = metadata.version(tool)
    except metadata.PackageNotFoundError:
        pytest.skip(f"{tool} is not installed here (the lint extra is not in this environment)")
    assert installed == _pins()[tool]
