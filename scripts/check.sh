#!/usr/bin/env bash
# The one check that CI runs: layer order, format, lints (desktop and web), tests, docs.
# Run from anywhere.
set -euo pipefail
cd "$(dirname "$0")/.."
echo "== layer order"
python3 scripts/layers.py --self-test
python3 scripts/layers.py
echo "== cargo fmt --check"
cargo fmt --check
echo "== cargo clippy --all-targets -- -D warnings"
cargo clippy --all-targets --locked -- -D warnings
# The web page's build (wasm32) keeps the same lints; tests/web.rs builds and opens it.
# (The list is read whole, then searched: `grep -q` on the pipe could end it early,
# which pipefail counts as a failure.)
targets=$(rustup target list --installed 2>/dev/null || true)
if grep -qx wasm32-unknown-unknown <<<"$targets"; then
  echo "== cargo clippy --target wasm32-unknown-unknown -- -D warnings"
  cargo clippy --lib --bins --locked --target wasm32-unknown-unknown -- -D warnings
elif [ -n "${GEOLAB_REQUIRE_WEB:-}" ]; then
  echo "GEOLAB_REQUIRE_WEB is set but the wasm32-unknown-unknown target is not installed (rustup target add wasm32-unknown-unknown)"
  exit 1
else
  echo "*** SKIPPED: clippy on the web build: no wasm32-unknown-unknown target (rustup target add wasm32-unknown-unknown) ***"
fi
echo "== cargo test"
cargo test --locked
echo "== cargo doc"
RUSTDOCFLAGS="-D warnings" cargo doc --no-deps --locked
echo "check.sh: all green"
