# pre-commit install  (then every commit runs these; `pre-commit run --all-files` checks the tree)
# The hooks run the ruff and mypy of the active environment: the versions pinned in pyproject.toml's
# `lint` extra (`pip install -e ".[dev]"`), the same ones `.ci/run` installs. No version is pinned here.
repos:
  - repo: local
    hooks:
      - id: ruff
        name: ruff check
        entry: ruff check --force-exclude
        language: system
        types_or: [python, pyi]
        require_serial: true
      - id: ruff-format
        name: ruff format
        entry: ruff format --force-exclude
        language: system
        types_or: [python, pyi]
        require_serial: true
      - id: mypy
        name: mypy
        entry: mypy  # the configuration lives in pyproject.toml ([tool.mypy])
        language: system
        pass_filenames: false
        types: [python]
