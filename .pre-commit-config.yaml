# pre-commit install   (once per clone; the hooks call the project's own .venv, so they run offline)
# pre-commit run --all-files
repos:
  - repo: local
    hooks:
      - id: ruff-check
        name: ruff check
        entry: .venv/bin/python -m ruff check --force-exclude
        language: system
        types_or: [python, pyi]
      - id: ruff-format
        name: ruff format
        entry: .venv/bin/python -m ruff format --check --force-exclude
        language: system
        types_or: [python, pyi]
