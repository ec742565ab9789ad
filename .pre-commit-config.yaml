# Contributors: `pip install pre-commit && pre-commit install` runs these on every commit.
# The ruff version matches the one pinned in pyproject.toml's `test` extra, which CI uses.
repos:
  - repo: https://github.com/pre-commit/pre-commit-hooks
    rev: v5.0.0
    hooks:
      - id: trailing-whitespace
      - id: end-of-file-fixer
        exclude: ^benchmarks/results/  # written by the benchmarks as they are
      - id: check-yaml
      - id: check-toml
  - repo: https://github.com/astral-sh/ruff-pre-commit
    rev: v0.17.7
    hooks:
      - id: ruff-check
        args: [--fix]
      - id: ruff-format
