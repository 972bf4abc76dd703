#!/usr/bin/env bash
# The whole test suite: installs what the tests need (ffmpeg; cargo-fuzz for
# the nightly fuzz smoke run), then format, lints (with and without the v4l2
# feature), the defmt feature build, the bare no_std build, every workspace
# test in release mode, the AVX2 build against the SSE2 one (same bytes),
# and 30 s of each fuzz target on the committed corpus.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
# With the shared footage beside the checkout (as in CI), a footage test that
# cannot run (no clip, no ffmpeg) fails instead of skipping.
if [ -d ../shared/footage ]; then
    export LANESPRITE_REQUIRE_FOOTAGE=1
fi
cargo fmt --all -- --check
cargo clippy --workspace --all-targets -- -D warnings
cargo clippy --workspace --all-targets --features lanesprite/v4l2 -- -D warnings
cargo build --quiet -p lanesprite-core --features defmt
bash scripts/nostd-check.sh
cargo test --workspace --release
bash scripts/simd-check.sh
cargo bench --workspace --no-run --quiet
if ! cargo +nightly --version >/dev/null 2>&1; then
    echo "fuzz: no nightly toolchain on this machine; fuzz smoke run skipped"
elif command -v cargo-fuzz >/dev/null 2>&1 || cargo install --locked --quiet cargo-fuzz; then
    bash scripts/fuzz.sh --ci
else
    echo "fuzz: cargo-fuzz could not be installed; fuzz smoke run skipped"
fi
