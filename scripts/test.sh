#!/usr/bin/env bash
# The whole test suite, exactly as CI runs it (.ci/run calls this script).
# Needs the virtual environment made by the README's set-up command.
set -euo pipefail
cd "$(dirname "$0")/.."

if [ ! -x .venv/bin/python ]; then
    echo "scripts/test.sh: no .venv here; run the README's set-up command first:" >&2
    echo "  python3 -m venv .venv && .venv/bin/pip install -e \".[test]\" && (cd web && npm ci && npm run build) && .venv/bin/motes run" >&2
    exit 2
fi

step() { printf '\n== %s\n' "$*"; }

step "Rust: format, lints, tests"
cargo fmt --all --check
cargo clippy --workspace --all-targets --locked -- -D warnings
RUSTDOCFLAGS="-D warnings" cargo doc --workspace --no-deps --locked --quiet
cargo test --locked

step "Rust: the examples, built for speed and run"
cargo build --release --examples --locked --quiet
for example in crates/motes-core/examples/*.rs; do
    name=$(basename "$example" .rs)
    echo "-- $name"
    "target/release/examples/$name"
done

step "Rust: licences, bans and sources of the dependencies (cargo deny)"
if command -v cargo-deny >/dev/null 2>&1; then
    cargo deny --offline check licenses bans sources
else
    echo "cargo-deny is not installed (cargo install cargo-deny --locked); skipped"
fi

step "Web: the viewer's page from this tree (type checks, build), its unit tests"
(cd web && npm ci --no-audit --no-fund --loglevel=error && npm run build && npm test)

step "Python: rebuild the extension from this tree"
.venv/bin/pip install --quiet --editable ".[test]"

step "Python: lints, types (mypy --strict, configured in pyproject.toml), the stubs against the compiled module"
.venv/bin/ruff check .
.venv/bin/ruff format --check .
.venv/bin/mypy
.venv/bin/python -m mypy.stubtest motes._motes motes._kinds --ignore-disjoint-bases

step "Docs: the site (Sphinx; the API reference from the package and its stubs), warnings as errors"
.venv/bin/sphinx-build -W --keep-going -q -b html docs target/site

step "Python: tests"
.venv/bin/python -m pytest
