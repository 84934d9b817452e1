"""The NLP compiled once and cached by its C source (studies.bound.compiled)."""

from __future__ import annotations

import os
import subprocess
import tempfile

import numpy as np
import pytest

pytest.importorskip("casadi")

from biped_balance.model.params import preset
from biped_balance.studies.bound import compiled
from biped_balance.studies.bound.ocp import RecoveryProblem
from biped_balance.studies.bound.recovery_model import OcpSettings, unit_push_velocity

NAO = preset("nao")
SMALL = {"horizon": 0.1, "dt": 0.02}


@pytest.fixture
def cache(tmp_path, monkeypatch):
    """A private cache folder, a count of compiler runs and of the scratch folders made."""
    monkeypatch.setenv("BIPED_BALANCE_CACHE_DIR", str(tmp_path / "cache"))
    runs: list[list[str]] = []
    real_run = subprocess.run

    def counted(argv, *args, **kwargs):
        runs.append(list(argv))
        return real_run(argv, *args, **kwargs)

    monkeypatch.setattr(compiled.subprocess, "run", counted)
    made: list[str] = []
    real_mkdtemp = tempfile.mkdtemp

    def mkdtemp(*args, **kwargs):
        made.append(real_mkdtemp(*args, **kwargs))
        return made[-1]

    monkeypatch.setattr(tempfile, "mkdtemp", mkdtemp)
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)
    return tmp_path / "cache" / "nlp", runs, made, work


def _solve(problem: RecoveryProblem):
    return problem.solve(0.05, unit_push_velocity(NAO, "ankle", NAO.l1 + NAO.lc2), None)


def test_a_problem_is_compiled_once_then_loaded_from_the_cache(cache) -> None:
    folder, runs, made, work = cache
    first = RecoveryProblem(NAO, "ankle", OcpSettings(**SMALL, jit=True))
    assert len(runs) == 1  # the C compiler ran once
    libraries = list(folder.glob("nlp-*.so"))
    assert len(libraries) == 1
    again = RecoveryProblem(NAO, "ankle", OcpSettings(**SMALL, jit=True))
    assert len(runs) == 1  # the same C source: loaded, not compiled
    other = RecoveryProblem(NAO, "ankle", OcpSettings(horizon=0.12, dt=0.02, jit=True))
    assert len(runs) == 2 and len(list(folder.glob("nlp-*.so"))) == 2  # another problem, another library
    a, b = _solve(first), _solve(again)
    assert a.success and b.success and other.settings.horizon == 0.12
    np.testing.assert_array_equal(a.warm["x"], b.warm["x"])
    # no file in the working folder, no scratch folder left, no partial file in the cache
    assert list(work.iterdir()) == []
    assert made and not any(os.path.exists(m) for m in made)
    assert not list(folder.glob(".nlp-*"))


def test_the_compiled_problem_solves_as_the_interpreted_one(cache) -> None:
    jit = _solve(RecoveryProblem(NAO, "ankle", OcpSettings(**SMALL, jit=True)))
    plain = _solve(RecoveryProblem(NAO, "ankle", OcpSettings(**SMALL, jit=False)))
    assert jit.success and plain.success and jit.iterations == plain.iterations
    np.testing.assert_allclose(jit.warm["x"], plain.warm["x"], rtol=0, atol=1e-9)


def test_without_a_c_compiler_the_problem_is_solved_interpreted(cache, monkeypatch) -> None:
    folder, runs, _, work = cache
    monkeypatch.setenv("CC", str(work / "no-such-compiler"))
    problem = RecoveryProblem(NAO, "ankle", OcpSettings(**SMALL, jit=True))
    assert len(runs) == 1 and not list(folder.glob("nlp-*.so"))
    assert _solve(problem).success


def test_an_unwritable_cache_falls_back_to_the_temporary_folder(tmp_path, monkeypatch) -> None:
    blocked = tmp_path / "file"
    blocked.write_text("")  # a file where the cache's folder would be: not writable as a folder
    monkeypatch.setenv("BIPED_BALANCE_CACHE_DIR", str(blocked))
    monkeypatch.setenv("XDG_CACHE_HOME", str(blocked))
    folder = compiled.cache_folder()
    assert folder == __import__("pathlib").Path(tempfile.gettempdir()) / "biped-balance-nlp"
