#!/usr/bin/env bash
# The whole test suite: installs what the tests need (ffmpeg), then format,
# lints, the bare no_std build, and every test in release mode.
set -euo pipefail
cd "$(dirname "$0")/.."
if [ -f scripts/setup.sh ]; then bash scripts/setup.sh; fi
cargo fmt --all -- --check
cargo clippy --workspace --all-targets -- -D warnings
bash scripts/nostd-check.sh
cargo test --workspace --release
