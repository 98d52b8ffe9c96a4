# The same checks as .ci/run, with the tool versions pinned in pyproject's `test` extra
# (pip install -e '.[test]'; pre-commit install). Local hooks: no hook repositories to fetch.
repos:
  - repo: local
    hooks:
      - id: ruff
        name: ruff check
        entry: ruff check --force-exclude
        language: system
        types: [python]
      - id: ruff-format
        name: ruff format --check
        entry: ruff format --check --force-exclude
        language: system
        types: [python]
      - id: mypy
        name: mypy --strict vsfs_cli
        entry: mypy --strict vsfs_cli
        language: system
        pass_filenames: false
        types: [python]
      - id: lint-imports
        name: lint-imports (layer contracts)
        entry: lint-imports
        language: system
        pass_filenames: false
        types: [python]
