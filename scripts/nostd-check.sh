#!/usr/bin/env bash
# Builds the bare no_std/no_main demo (no allocator, panic = abort, no C
# runtime), runs it, and checks it renders the same frame hashes as the std
# test suite recorded in fixtures/toy/toy-yuv420.hashes. Also checks that
# lanesprite-core's normal dependency tree has no std crate in it.
set -euo pipefail
cd "$(dirname "$0")/.."
target=x86_64-unknown-linux-gnu
RUSTFLAGS="-C link-arg=-nostartfiles -C link-arg=-nostdlib -C link-arg=-static -C relocation-model=static" \
  cargo build --quiet --release --manifest-path nostd-demo/Cargo.toml --target "$target" \
  --target-dir target/nostd
bin=target/nostd/$target/release/lanesprite-nostd-demo
got=$("$bin")
want=$(grep -v '^#' fixtures/toy/toy-yuv420.hashes; grep -v '^#' fixtures/traffic/sample.hash)
if [ "$got" != "$want" ]; then
  echo "no_std demo hashes differ from the std renderer's:"; diff <(echo "$want") <(echo "$got") || true
  exit 1
fi
echo "no_std demo: $(wc -c < "$bin") bytes, $(echo "$got" | grep -vcE '^(traffic|drawn) ') frames match the std renderer, traffic state hash and drawn windows ($(echo "$got" | awk '/^drawn /{print $2}') vehicles) match the std engine"
for crate in lanesprite-core lanesprite-traffic; do
  deps=$(cargo tree -p "$crate" -e normal --prefix none --format '{p}' | sort -u)
  for bad in std alloc; do
    if echo "$deps" | grep -qE "^$bad "; then echo "$crate depends on $bad"; exit 1; fi
  done
  echo "$crate normal deps: $(echo "$deps" | awk '{print $1}' | tr '\n' ' ')"
done
