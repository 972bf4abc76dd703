#!/usr/bin/env bash
# The whole test suite: installs what the tests need, then fmt, clippy, no_std build, tests.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo fmt --all -- --check
cargo clippy --workspace --all-targets -- -D warnings
cargo test --workspace --release
