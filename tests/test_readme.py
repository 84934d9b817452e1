"""The README's Python example runs and prints what the README shows (its ```pycon blocks, as doctests)."""

from __future__ import annotations

import doctest
import re
from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"
_BLOCK = re.compile(r"^```pycon\n(.*?)^```", re.S | re.M)


def test_readme_examples_run_as_shown():
    blocks = _BLOCK.findall(README.read_text(encoding="utf-8"))
    assert blocks, "README.md has no ```pycon example"
    parser = doctest.DocTestParser()
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    globs: dict[str, object] = {}
    for k, block in enumerate(blocks):
        runner.run(parser.get_doctest(block, globs, f"README.md block {k + 1}", str(README), 0))
    result = runner.summarize(verbose=False)
    assert result.attempted > 0
    assert result.failed == 0, f"{result.failed} of {result.attempted} README examples failed (printed above)"


def _commands(text: str) -> list[str]:
    """The command lines of every ```bash block in ``text``, continuations joined, comments dropped."""
    lines: list[str] = []
    for block in re.findall(r"^```bash\n(.*?)^```", text, re.S | re.M):
        for line in block.replace("\\\n", " ").splitlines():
            command = line.split("  #")[0].strip()
            if command:
                lines.append(command)
    return lines


def test_the_readmes_robot_import_runs_as_written(tmp_path, monkeypatch, capsys):
    """The "Your own robot" example imports a file that ships, exactly as the README writes it."""
    import shlex

    import pytest

    pytest.importorskip("mujoco")
    from biped_balance.cli import main
    from biped_balance.io.robot_file import read_robot
    from biped_balance.robots import robot_preset

    imports = [c for c in _commands(README.read_text(encoding="utf-8")) if c.startswith("biped-balance robot import")]
    assert len(imports) == 1, imports
    argv = shlex.split(imports[0])[1:]
    out = argv[argv.index("--out") + 1]
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 0, capsys.readouterr().err
    robot = read_robot(tmp_path / out)
    library = robot_preset("berkeley-humanoid")  # built from the same file by robots.build
    for name in ("m1", "m2", "l1", "lc1", "lc2", "J1", "J2"):
        assert getattr(robot.params, name) == pytest.approx(getattr(library.params, name), rel=1e-9), name
    assert main(["robot", "show", out]) == 0


def test_install_commands_use_the_venvs_pip():
    """Every ``pip install`` in the README and the docs pages is ``.venv/bin/pip``, as the README's first lines."""
    pages = [README, *sorted((README.parent / "docs").glob("*.md"))]
    bare = [
        f"{page.name}: {line.strip()}"
        for page in pages
        for line in page.read_text(encoding="utf-8").splitlines()
        if re.search(r"(?<![\w/.-])pip install", line)
    ]
    assert not bare, bare
