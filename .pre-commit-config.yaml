# The same checks as `make lint` (settings in pyproject.toml), run from the
# project's own .venv (`make venv`): local hooks, nothing is downloaded.
#   .venv/bin/pip install pre-commit && .venv/bin/pre-commit install   (optional)
# ruff runs on the whole tree and mypy on its configured files (src, scripts,
# benchmarks), as in `make lint`, not only on the staged files.
repos:
  - repo: local
    hooks:
      - id: ruff-check
        name: ruff check
        entry: .venv/bin/ruff check
        language: system
        types: [python]
        pass_filenames: false
        args: ["."]
      - id: ruff-format
        name: ruff format --check
        entry: .venv/bin/ruff format --check
        language: system
        types: [python]
        pass_filenames: false
        args: ["."]
      - id: mypy
        name: mypy
        entry: .venv/bin/mypy
        language: system
        types: [python]
        pass_filenames: false
