#!/usr/bin/env bash
# Fuzzes the rig's frame decoder and message parsers with libFuzzer
# (cargo fuzz). cargo fuzz needs nightly compiler flags; RUSTC_BOOTSTRAP=1
# lets the stable toolchain accept them.
#
#     bash scripts/fuzz.sh [SECONDS]      (default 60)
set -euo pipefail
cd "$(dirname "$0")/../crates/rig"
command -v cargo-fuzz >/dev/null || cargo install cargo-fuzz --locked
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$HOME/.cache/washboard-fuzz-target}"
RUSTC_BOOTSTRAP=1 cargo fuzz run decode -- -max_total_time="${1:-60}" -max_len=4096
