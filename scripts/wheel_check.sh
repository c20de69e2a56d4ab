#!/usr/bin/env bash
# The wheel as a user without Rust or node gets it (.ci/run calls this
# script): build it with maturin (release, abi3, tagged manylinux by what its
# symbols need), install it into a fresh virtual environment, and there, with
# neither cargo nor node on the PATH and from outside the clone, run
# scripts/wheel_smoke.py: `motes run`, `motes view` (the page fetched over
# HTTP, the server stopped by its pid) and the test suite's smoke subset
# (pytest -m smoke). Needs the .venv of the README's set-up command.
#
#   bash scripts/wheel_check.sh                 # tagged by this machine's glibc
#   bash scripts/wheel_check.sh --manylinux2014 # linked by zig against glibc 2.17
#
# The second links with zig (the ziglang package, installed into .venv) for
# manylinux2014 (glibc >= 2.17), in a target folder of its own (it rebuilds
# every crate: minutes); CI runs the first, which reuses the set-up's build.
set -euo pipefail
cd "$(dirname "$0")/.."
root=$(pwd)
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

.venv/bin/pip install --quiet "maturin>=1.16,<2"
case "${1:-}" in
    "")
        .venv/bin/maturin build --release --locked --quiet --out "$work/dist" ;;
    --manylinux2014)
        .venv/bin/pip install --quiet ziglang
        # maturin finds zig through the python on the PATH
        PATH="$root/.venv/bin:$PATH" CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$root/target}/manylinux2014" \
            .venv/bin/maturin build --release --locked --quiet --zig --compatibility manylinux2014 \
            --out "$work/dist" ;;
    *)
        echo "usage: scripts/wheel_check.sh [--manylinux2014]" >&2; exit 2 ;;
esac
wheel=$(ls "$work"/dist/motes-*.whl)
echo "built $(basename "$wheel")"

# a fresh environment from the same interpreter as .venv, with the wheel, its
# dependencies and pytest only
base=$(.venv/bin/python -c 'import sys; print(sys.base_prefix)')
"$base/bin/python3" -m venv "$work/venv"
"$work/venv/bin/pip" install --quiet "$wheel" pytest

cd "$work"
env -i HOME="$HOME" LANG=C.UTF-8 PATH="$work/venv/bin" \
    "$work/venv/bin/python" -u "$root/scripts/wheel_smoke.py" "$root"
