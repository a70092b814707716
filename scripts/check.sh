#!/usr/bin/env bash
# The one check that CI runs: layer order, format, lints, tests, docs. Run from anywhere.
set -euo pipefail
cd "$(dirname "$0")/.."
echo "== layer order"
python3 scripts/layers.py --self-test
python3 scripts/layers.py
echo "== cargo fmt --check"
cargo fmt --check
echo "== cargo clippy --all-targets -- -D warnings"
cargo clippy --all-targets --locked -- -D warnings
echo "== cargo test"
cargo test --locked
echo "== cargo doc"
RUSTDOCFLAGS="-D warnings" cargo doc --no-deps --locked
echo "check.sh: all green"
