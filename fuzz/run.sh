#!/usr/bin/env bash
# Run the parse+check fuzz target for SECONDS (default 600). Installs cargo-fuzz if missing.
# Stable toolchain: RUSTC_BOOTSTRAP=1 enables the sanitizer flags cargo-fuzz needs.
set -euo pipefail
cd "$(dirname "$0")"
command -v cargo-fuzz >/dev/null || cargo install cargo-fuzz --version 0.13.2 --locked
mkdir -p corpus/parse_check
cp -n seeds/*.flex corpus/parse_check/ 2>/dev/null || true
RUSTC_BOOTSTRAP=1 cargo fuzz run -s none parse_check corpus/parse_check -- \
  -max_total_time="${1:-600}" -timeout=1 -max_len=4096 -dict=flex.dict
