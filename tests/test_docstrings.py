"""The docstrings of biped_balance: every public name has one (the rule of the API reference,
docs/_ext/public_api.py), and in the packages of :data:`NUMPYDOC_PACKAGES` every public function
and method that takes arguments has numpydoc ``Parameters`` naming exactly its parameters and a
``Returns`` (or ``Yields``) section, and every ``Examples`` section runs as a doctest.
"""

from __future__ import annotations

import doctest
import importlib.util
import inspect
import types
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest
from numpydoc.docscrape import NumpyDocString

ROOT = Path(__file__).resolve().parents[1]

NUMPYDOC_PACKAGES: tuple[str, ...] = (
    "model",
    "control",
    "sim",
    "io",
    "mujoco",
    "robots",
    "studies",
    "reports",
    "cli",
    "explore",
)
"""The subpackages of biped_balance held to the numpydoc rule: every one (a new package joins it)."""


def _public_api():
    spec = importlib.util.spec_from_file_location("public_api", ROOT / "docs" / "_ext" / "public_api.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


API = _public_api()


def test_every_public_name_has_a_docstring():
    assert API.missing_docstrings() == []


def test_the_check_sees_a_missing_docstring():
    # The rule itself: a public function without a docstring is found, a private one is not.
    module = types.ModuleType("biped_balance_probe", "A probe module.")
    exec(
        "def shown(): pass\ndef _hidden(): pass\nclass Shown:\n    '''Doc.'''\n    def method(self): pass\n",
        module.__dict__,
    )
    names = API.public_names(module)
    assert names == ["shown", "Shown"]
    assert API.undocumented(module) == ["biped_balance_probe.shown", "biped_balance_probe.Shown.method"]


# --- numpydoc sections ------------------------------------------------------------------------------


def _modules() -> list[types.ModuleType]:
    return [module for package in NUMPYDOC_PACKAGES for module in API.modules(f"biped_balance.{package}")]


def callables(module: types.ModuleType) -> Iterator[tuple[str, Callable[..., object]]]:
    """The public functions and methods (not properties, not classes' own constructors) ``module`` defines."""
    for name in API.public_names(module):
        obj = getattr(module, name)
        if not inspect.isclass(obj):
            yield f"{module.__name__}.{name}", obj
        elif not issubclass(obj, BaseException):
            for member_name, member in API._class_members(obj):
                if not isinstance(member, property):
                    yield f"{module.__name__}.{name}.{member_name}", member


def _signature_names(function: Callable[..., object]) -> list[str]:
    names = []
    for parameter in list(inspect.signature(function).parameters.values()):
        if parameter.name in ("self", "cls"):
            continue
        prefix = {inspect.Parameter.VAR_POSITIONAL: "*", inspect.Parameter.VAR_KEYWORD: "**"}.get(parameter.kind, "")
        names.append(prefix + parameter.name)
    return names


def _returns_none(function: Callable[..., object]) -> bool:
    annotation = inspect.signature(function).return_annotation
    return annotation is None or annotation == "None"


def section_problems(qualname: str, function: Callable[..., object]) -> list[str]:
    """What the numpydoc rule finds wrong with ``function``'s docstring (empty: nothing)."""
    parameters = _signature_names(function)
    if not parameters:
        return []
    doc = NumpyDocString(inspect.getdoc(function) or "")
    documented = [name.strip() for entry in doc["Parameters"] for name in entry.name.split(",")]
    problems = []
    if documented != parameters:
        problems.append(f"{qualname}: Parameters {documented} != signature {parameters}")
    # numpydoc writes ``*args`` and ``**kwargs`` without a type
    problems += [
        f"{qualname}: parameter {entry.name} has no type or no description"
        for entry in doc["Parameters"]
        if not (entry.type or entry.name.startswith("*")) or not "".join(entry.desc).strip()
    ]
    if not _returns_none(function) and not (doc["Returns"] or doc["Yields"]):
        problems.append(f"{qualname}: no Returns (or Yields) section")
    return problems


@pytest.mark.parametrize("module", _modules(), ids=lambda module: module.__name__)
def test_parameters_and_returns_are_documented(module):
    problems = [problem for name, function in callables(module) for problem in section_problems(name, function)]
    assert problems == []


def test_the_numpydoc_rule_sees_a_wrong_parameter_list():
    module = types.ModuleType("biped_balance_probe", "A probe module.")
    exec(
        '''
def good(x, *, y=1):
    """Good.

    Parameters
    ----------
    x : float
        An x, m.
    y : int
        A y.

    Returns
    -------
    float
        The sum, m.
    """

def renamed(x, z):
    """Renamed.

    Parameters
    ----------
    x, y : float
        Two.

    Returns
    -------
    float
        The sum.
    """

def untyped(x) -> None:
    """Untyped, returns nothing (no Returns needed).

    Parameters
    ----------
    x
        An x.
    """

def bare(x):
    """No sections."""

def nothing():
    """No arguments, so no sections needed."""

def options(**options) -> None:
    """Keyword options, untyped as numpydoc writes them.

    Parameters
    ----------
    **options
        Passed on.
    """

def undescribed(**options) -> None:
    """Keyword options without a description.

    Parameters
    ----------
    **options
    """
''',
        module.__dict__,
    )
    found = {name: section_problems(name, function) for name, function in callables(module)}
    assert found["biped_balance_probe.good"] == []
    assert found["biped_balance_probe.nothing"] == []
    assert found["biped_balance_probe.options"] == []
    assert found["biped_balance_probe.undescribed"] == [
        "biped_balance_probe.undescribed: parameter **options has no type or no description"
    ]
    assert found["biped_balance_probe.renamed"] == [
        "biped_balance_probe.renamed: Parameters ['x', 'y'] != signature ['x', 'z']"
    ]
    assert found["biped_balance_probe.untyped"] == [
        "biped_balance_probe.untyped: parameter x has no type or no description"
    ]
    assert found["biped_balance_probe.bare"] == [
        "biped_balance_probe.bare: Parameters [] != signature ['x']",
        "biped_balance_probe.bare: no Returns (or Yields) section",
    ]


# --- Examples, run ----------------------------------------------------------------------------------


def _doctests() -> list[doctest.DocTest]:
    finder = doctest.DocTestFinder(exclude_empty=True)
    tests = [test for module in _modules() for test in finder.find(module, module.__name__) if test.examples]
    return sorted(tests, key=lambda test: test.name)


DOCTESTS = _doctests()


MAIN_ENTRY_POINTS: tuple[str, ...] = (
    "biped_balance.model.params.preset",
    "biped_balance.model.dynamics.forward_dynamics",
    "biped_balance.model.linearize.linearize",
    "biped_balance.control.lqr.lqr",
    "biped_balance.sim.simulate.simulate",
    "biped_balance.io.robot_file.read_robot",
    "biped_balance.cli.main",
)
"""Functions whose docstrings must show an example (those of the packages in :data:`NUMPYDOC_PACKAGES`)."""


def test_the_main_entry_points_have_examples():
    names = {test.name for test in DOCTESTS}
    expected = [name for name in MAIN_ENTRY_POINTS if name.split(".")[1] in NUMPYDOC_PACKAGES]
    assert expected
    assert [name for name in expected if name not in names] == []


@pytest.mark.parametrize("test", DOCTESTS, ids=lambda test: test.name)
def test_examples_run(test):
    # verbose=False: doctest otherwise reads pytest's -v from sys.argv
    runner = doctest.DocTestRunner(verbose=False, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    report: list[str] = []
    result = runner.run(test, out=report.append)
    assert result.failed == 0, "".join(report)


def test_a_wrong_example_fails():
    parser = doctest.DocTestParser()
    test = parser.get_doctest(">>> 1 + 1\n3\n", {}, "probe", None, 0)
    report: list[str] = []
    result = doctest.DocTestRunner(verbose=False).run(test, out=report.append)
    assert result.failed == 1
    assert "Expected:\n    3\nGot:\n    2" in "".join(report)


def test_every_subpackage_is_held_to_the_numpydoc_rule():
    import pkgutil

    import biped_balance

    packages = {info.name for info in pkgutil.iter_modules(biped_balance.__path__) if info.ispkg}
    assert packages <= set(NUMPYDOC_PACKAGES), packages - set(NUMPYDOC_PACKAGES)
