"""Ctrl-C: every long command stops with exit code 130 and one line, and leaves no partial output.

A real ``biped-balance`` process gets SIGINT once it has started computing (its first
progress output on stderr), as a terminal's Ctrl-C would send it.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
from pathlib import Path

import pytest

SWEEP = 'name = "slow"\nmetrics = ["push_forward"]\nchunk_size = 1\n[axes.lc_ratio]\nlinspace = [0.3, 0.6, 400]\n'

# command line, and what its progress shows once the interrupt would land in the computation
COMMANDS = {
    "strategies": (["strategies"], ""),
    "stepping": (["stepping", "--no-mujoco"], ""),
    "validate": (["validate"], ""),
    # in an IPOPT solve (the search's first): CasADi would take the interrupt for a failed solve and go on
    "bound": (["bound", "--no-jit", "--no-animation"], "forward"),
    # the same in one process, where the interrupt lands in IPOPT rather than in the wait for the workers
    "bound-jobs-1": (["bound", "--jobs", "1", "--no-jit", "--no-animation"], "forward"),
    "robustness": (["robustness", "--quick"], ""),
    "polar": (["polar"], ""),
    # in the MuJoCo row's bisection, which runs first
    "strategies-reactive": (["strategies", "--reactive"], "reactive step"),
    "polar-reactive": (["polar", "--reactive"], "reactive step"),
    # in the pushed walks' bisection (after the unpushed walk of walk.json)
    "walk-pushes": (["walk", "--pushes"], "walk pushes"),
}


def _interrupt(argv: list[str], cwd: Path, marker: str = "") -> tuple[int, str, str]:
    """Run ``biped-balance argv`` in ``cwd``, send SIGINT once its stderr shows ``marker``; (code, stdout, stderr)."""
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path))
    proc = subprocess.Popen(
        [sys.executable, "-m", "biped_balance", *argv],
        cwd=cwd,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    assert proc.stderr is not None and proc.stdout is not None
    first = proc.stderr.read(1)  # the progress bar: the command is computing
    while marker not in first and (char := proc.stderr.read(1)):
        first += char
    interrupted = threading.Timer(0.5, proc.send_signal, (signal.SIGINT,))
    interrupted.start()
    try:
        out, err = proc.communicate(timeout=120)  # a hang guard, not a timing
    finally:
        interrupted.cancel()
        proc.kill()
    return proc.returncode, out, first + err


def _check(code: int, out: str, err: str) -> None:
    ours = [line for line in err.splitlines() if line.startswith("biped-balance")]
    assert code == 130, (code, out, err[-2000:])
    assert ours == ["biped-balance: interrupted"] and err.rstrip().endswith("biped-balance: interrupted"), err
    assert "Traceback" not in err and "wrote" not in out


@pytest.mark.parametrize("name", sorted(COMMANDS))
def test_ctrl_c_stops_with_130_one_line_and_no_output(name, tmp_path):
    pytest.importorskip("casadi") if name.startswith("bound") else None
    pytest.importorskip("mujoco") if name in ("validate", "walk-pushes") or name.endswith("-reactive") else None
    argv, marker = COMMANDS[name]
    code, out, err = _interrupt([*argv, "--out", "run"], tmp_path, marker)
    _check(code, out, err)
    assert list(tmp_path.iterdir()) == []  # no output folder, no temporary one


def test_ctrl_c_keeps_an_earlier_run(tmp_path):
    earlier = tmp_path / "run"
    earlier.mkdir()
    (earlier / "strategies.json").write_text("{}\n")
    stat = (earlier / "strategies.json").stat()
    code, out, err = _interrupt(["strategies", "--out", "run", "--force"], tmp_path)
    _check(code, out, err)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]
    assert (earlier / "strategies.json").read_text() == "{}\n"
    assert (earlier / "strategies.json").stat().st_mtime_ns == stat.st_mtime_ns


def test_ctrl_c_leaves_a_sweep_that_resumes(tmp_path):
    pytest.importorskip("pyarrow")
    (tmp_path / "slow.toml").write_text(SWEEP)
    code, out, err = _interrupt(["sweep", "slow.toml", "--out", "sw", "--no-figures"], tmp_path)
    _check(code, out, err)
    # the sweep's folder is its checkpoint: the finished chunks stay, --resume continues them
    assert sorted(p.name for p in tmp_path.iterdir()) == ["slow.toml", "sw"]
    assert (tmp_path / "sw" / "spec.json").is_file()
    assert not list((tmp_path / "sw" / "chunks").glob(".*"))  # no half-written chunk


def test_ctrl_c_stops_the_explorer_server_with_130_and_one_line(tmp_path):
    pytest.importorskip("bokeh")
    import socket

    with socket.socket() as probe:  # a free port for the server
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path))
    argv = [sys.executable, "-m", "biped_balance", "explore", "--no-browser", "--port", str(port)]
    proc = subprocess.Popen(argv, cwd=tmp_path, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert proc.stdout is not None
    try:
        url = proc.stdout.readline()  # the server listens once it has said where
        assert f":{port}/" in url, url
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=60)  # a hang guard, not a timing
    finally:
        proc.kill()
    _check(proc.returncode, url + out, err)


def test_a_ctrl_c_lost_in_an_unraisable_callback_still_ends_the_command(capsys):
    # A SIGINT landing in a weakref callback (e.g. the import system's module locks) cannot raise
    # there: Python reports "Exception ignored" and runs on. main's hook re-delivers it.
    import weakref

    from biped_balance.cli import main

    class Box:
        pass

    def callback(_ref: object) -> None:
        raise KeyboardInterrupt  # what a Ctrl-C inside the callback looks like

    def run(_args: object) -> int:
        box = Box()
        ref = weakref.ref(box, callback)
        del box  # the callback runs here; its KeyboardInterrupt is unraisable
        import time

        time.sleep(2.0)  # the re-delivered interrupt (50 ms later) ends this wait
        return 0 if ref() is None else 1

    import biped_balance.cli.design as design

    real = design.run
    design.run = run
    try:
        assert main(["design"]) == 130
    finally:
        design.run = real
    assert capsys.readouterr().err.strip().endswith("biped-balance: interrupted")


def test_a_ctrl_c_lost_again_after_its_redelivery_is_redelivered_again(monkeypatch):
    # The re-delivered interrupt may land in such a callback too (the sweep's chunk loop makes much
    # garbage with finalisers): each loss after a re-delivery is re-delivered; reports inside the
    # 50 ms before one are the same loss, delivered once.
    import time
    import types

    import biped_balance.cli as cli

    delivered: list[float] = []
    monkeypatch.setattr(cli._thread, "interrupt_main", lambda: delivered.append(time.monotonic()))
    keeper = cli._KeepInterrupts(lambda _u: None)
    lost = types.SimpleNamespace(exc_type=KeyboardInterrupt)
    keeper(lost)
    keeper(lost)  # the same loss reported twice
    time.sleep(0.3)
    assert len(delivered) == 1
    keeper(lost)  # the re-delivered one was lost again
    time.sleep(0.3)
    assert len(delivered) == 2
    keeper.close()
    keeper(lost)  # the command has ended: nothing more
    time.sleep(0.3)
    assert len(delivered) == 2


def test_a_ctrl_c_inside_exec_of_a_string_still_exits_130_under_python_m(tmp_path):
    # CPython notes a KeyboardInterrupt that ends an exec'd string (dataclasses build their
    # methods that way) in a flag that makes ``python -m`` exit by SIGINT (-2) whatever code
    # sys.exit was given; a Ctrl-C landing there was exit -2 after "interrupted" (seen in CI).
    (tmp_path / "interrupted_in_exec.py").write_text(
        "import sys\n"
        "import biped_balance.cli.design as design\n"
        "from biped_balance.cli import _errors, main\n"
        "_errors()  # imported now, as after any real command: importing them later would clear the flag\n"
        "design.run = lambda args: exec('raise KeyboardInterrupt')\n"
        "if __name__ == '__main__':\n"
        "    sys.exit(main(['design']))\n"
    )
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(tmp_path), *sys.path]))
    proc = subprocess.run(
        [sys.executable, "-m", "interrupted_in_exec"],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    _check(proc.returncode, proc.stdout, proc.stderr)
