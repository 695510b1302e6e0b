# Contributors: `.venv/bin/pip install pre-commit && .venv/bin/pre-commit install` (after `make setup`).
# The hooks run the project's own pinned ruff and mypy from .venv (the `test` extra), so the hooks,
# `make lint` and CI agree on versions and nothing is downloaded by pre-commit itself.
repos:
  - repo: local
    hooks:
      - id: ruff-check
        name: ruff check
        entry: .venv/bin/ruff check --force-exclude
        language: system
        types_or: [python, pyi]
      - id: ruff-format
        name: ruff format
        entry: .venv/bin/ruff format --force-exclude
        language: system
        types_or: [python, pyi]
      - id: mypy
        name: mypy romexp
        # the whole package at once (a file alone lacks its imports' types); cached in .mypy_cache
        entry: .venv/bin/mypy romexp
        language: system
        pass_filenames: false
        files: ^(romexp/.*\.py|pyproject\.toml)$
