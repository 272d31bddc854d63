#!/usr/bin/env bash
# Run the parse+check fuzz target (libFuzzer) for SECONDS (default 600): long local runs.
# CI runs the same property on stable Rust instead (dsl/tests/fuzz_corpus.rs: the corpus and
# a deterministic mutation loop), because installing cargo-fuzz and building with it on a
# clean 2-core machine costs more than CI's budget (measured in tests/hostile/README.md).
# Installs cargo-fuzz if missing. Stable toolchain: RUSTC_BOOTSTRAP=1 enables the flags
# cargo-fuzz needs; `-s none` builds without a sanitizer (panics are what the target finds).
# A crash, a timeout (-timeout=1) or an out-of-memory exits non-zero, with the input in
# fuzz/artifacts/parse_check/; add it to fuzz/regressions/ once fixed, so the stable test
# replays it for good.
set -euo pipefail
cd "$(dirname "$0")"
command -v cargo-fuzz >/dev/null || cargo install cargo-fuzz --version 0.13.2 --locked
mkdir -p corpus/parse_check
cp -n seeds/*.flex corpus/parse_check/ 2>/dev/null || true
cp -n regressions/* corpus/parse_check/ 2>/dev/null || true
RUSTC_BOOTSTRAP=1 cargo fuzz run -s none parse_check corpus/parse_check -- \
  -max_total_time="${1:-600}" -timeout=1 -rss_limit_mb=2048 -max_len=4096 -dict=flex.dict
