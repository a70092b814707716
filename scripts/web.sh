#!/usr/bin/env bash
# Builds the web page: geolab for wasm32 as a static site (index.html, geolab.js, its
# .wasm). The same app as the desktop's `geolab gui`, drawn by wgpu on WebGPU or WebGL2.
#
#   scripts/web.sh            # build the site; prints where it is and its size
#   scripts/web.sh --serve    # build it, then serve it on http://localhost:8080
#   scripts/web.sh --tools    # only install the tools below (CI, before the tests)
#
# Installs what it needs and lacks: the wasm32 standard library (rustup), the
# wasm-bindgen CLI at the version Cargo.lock pins (cargo install), and, where npm is
# present, binaryen's wasm-opt (web/package.json; skipped without npm: the site works
# unoptimised, only larger). The site goes to $GEOLAB_SITE_DIR, by default site/ in the
# cargo target directory.
set -euo pipefail
cd "$(dirname "$0")/.."
target_dir="${CARGO_TARGET_DIR:-target}"
site="${GEOLAB_SITE_DIR:-$target_dir/site}"
triple=wasm32-unknown-unknown

targets=$(rustup target list --installed 2>/dev/null || true)
if ! grep -qx "$triple" <<<"$targets"; then
  echo "installing the $triple standard library (rustup target add $triple)"
  rustup target add "$triple"
fi
# wasm-bindgen's CLI must be the version of the crate the build links (Cargo.lock).
want=$(awk '/^name = "wasm-bindgen"$/ { getline; gsub(/version = |"/, ""); print; exit }' Cargo.lock)
have=$(wasm-bindgen --version 2>/dev/null | awk '{ print $2 }' || true)
if [ "$have" != "$want" ]; then
  echo "installing wasm-bindgen-cli $want (found: ${have:-none})"
  cargo install wasm-bindgen-cli --version "$want"
fi
opt=web/node_modules/.bin/wasm-opt
if [ ! -x "$opt" ] && command -v npm >/dev/null; then
  (cd web && npm ci --no-audit --no-fund --loglevel=error) \
    || echo "npm ci in web/ failed: no wasm-opt (the site is built unoptimised) and no browser driver"
fi
if [ "${1:-}" = "--tools" ]; then
  exit 0
fi

echo "== cargo build --release --target $triple"
cargo build --release --locked --bin geolab --target "$triple"
wasm="$target_dir/$triple/release/geolab.wasm"

rm -rf "$site"
mkdir -p "$site"
wasm-bindgen --target web --no-typescript --out-dir "$site" --out-name geolab "$wasm"
cp web/index.html "$site/"

if [ -x "$opt" ]; then
  # binaryen's wasm-opt runs in Node.js here (minutes on 2 cores): its output is kept
  # beside the build, under the hash of its input, and reused while that is unchanged.
  hash=$(sha256sum "$site/geolab_bg.wasm" | cut -c1-16)
  cached="$target_dir/$triple/release/geolab_bg.$hash.opt.wasm"
  if [ ! -f "$cached" ]; then
    echo "== wasm-opt -O2"
    rm -f "$target_dir/$triple/release/"geolab_bg.*.opt.wasm
    "$opt" -O2 "$site/geolab_bg.wasm" -o "$cached.part"
    mv "$cached.part" "$cached"
  else
    echo "== wasm-opt -O2 (unchanged input: the last output)"
  fi
  cp "$cached" "$site/geolab_bg.wasm"
else
  echo "wasm-opt not found (npm is needed for web/package.json's binaryen): the .wasm is unoptimised"
fi

bytes=$(stat -c %s "$site/geolab_bg.wasm")
gz=$(gzip -9 -c "$site/geolab_bg.wasm" | wc -c)
all=$(du -sb "$site" | cut -f1)
awk -v site="$site" -v all="$all" -v bytes="$bytes" -v gz="$gz" 'BEGIN {
  printf "site: %s (%.1f MB in all; geolab_bg.wasm %.1f MB, %.1f MB gzip -9)\n", site, all / 1e6, bytes / 1e6, gz / 1e6 }'

if [ "${1:-}" = "--serve" ]; then
  echo "serving $site on http://localhost:8080 (Ctrl-C stops)"
  exec python3 -m http.server --directory "$site" --bind 127.0.0.1 8080
fi
