#!/usr/bin/env bash
# The whole test suite: installs what the tests need (ffmpeg), then format,
# lints (with and without the v4l2 feature), the defmt feature build, the
# bare no_std build, and every workspace test in release mode.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
cargo fmt --all -- --check
cargo clippy --workspace --all-targets -- -D warnings
cargo clippy --workspace --all-targets --features lanesprite/v4l2 -- -D warnings
cargo build --quiet -p lanesprite-core --features defmt
bash scripts/nostd-check.sh
cargo test --workspace --release
