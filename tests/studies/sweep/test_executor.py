"""The executor: local runs in order, a task's exception is its result, the options are checked, Dask is optional."""

import sys

import pytest

from biped_balance.studies.sweep.executor import Executor, ExtraMissing
from biped_balance.studies.sweep.spec import SpecError


def _task(shared, x):
    if x < 0:
        raise ValueError(f"negative {x}")
    return shared * x


def test_local_stream_runs_every_task_in_order_with_the_shared_argument():
    with Executor() as ex:
        assert ex.max_in_flight == 1
        assert list(ex.stream(_task, 10, [(1,), (2,), (3,)])) == [(0, 10), (1, 20), (2, 30)]


def test_a_task_that_raises_yields_its_exception_and_the_others_go_on():
    with Executor() as ex:
        out = list(ex.stream(_task, 2, [(1,), (-1,), (3,)]))
    assert [i for i, _ in out] == [0, 1, 2]
    assert out[0][1] == 2 and out[2][1] == 6
    assert isinstance(out[1][1], ValueError) and "negative -1" in str(out[1][1])


def test_local_stream_consumes_its_arguments_lazily():
    taken = []

    def args():
        for x in range(5):
            taken.append(x)
            yield (x,)

    with Executor() as ex:
        stream = ex.stream(_task, 1, args())
        assert next(stream) == (0, 0)
        assert taken == [0]  # one task ahead at most: nothing submitted that has no room


@pytest.mark.parametrize(
    ("kwargs", "needle"),
    [
        ({"kind": "slurm"}, "executor must be one of"),
        ({"scheduler": "tcp://localhost:8786"}, "needs --executor dask"),
        ({"workers": 2}, "needs --executor dask"),
        ({"kind": "dask", "workers": 0}, "workers must be >= 1"),
        ({"kind": "dask", "in_flight": 0}, "in_flight must be >= 1"),
    ],
)
def test_bad_options_are_one_line_spec_errors(kwargs, needle):
    with pytest.raises(SpecError, match=needle):
        Executor(**kwargs)


def test_dask_without_the_extra_names_it(monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)  # import distributed -> ImportError
    with pytest.raises(ExtraMissing, match=r"\[dask\] extra"), Executor("dask"):
        pass
