#!/usr/bin/env bash
# Runs every check of the project: Rust format, lint and tests; the Python build; ruff, mypy,
# the stub check and pytest. Assumes the environment from `pip install -e .[test]` (see README).
set -euo pipefail
cd "$(dirname "$0")/.."
cargo fmt --all -- --check
cargo clippy --all-targets --locked -- -D warnings
cargo test --locked
pip install --quiet -e ".[test]"
ruff check pydesc tests benchmarks examples
ruff format --check pydesc tests benchmarks examples
mypy
python -m mypy.stubtest pydesc._core
python -m pytest -q
