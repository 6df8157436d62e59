#!/usr/bin/env bash
# The C ABI's concurrency and handle tests under AddressSanitizer.
#
# `-Zsanitizer=address` needs a nightly toolchain (`rustup toolchain install
# nightly`); stable rustc refuses it, so this is a script and not part of
# `.ci/run`. It builds into target/asan (separate from the normal build) and
# runs the tests that race `coilc_session_free` against `coilc_session_load`,
# use stale handles, and drive random call sequences through the C ABI; ASan
# aborts the run on any use-after-free, double free or out-of-bounds access.
#
#   scripts/asan-capi.sh            # the robot_contract and session tests
#   scripts/asan-capi.sh NAME…      # other coilc-capi test targets
set -euo pipefail
cd "$(dirname "$0")/.."
tests=("${@:-robot_contract session}")
args=()
for t in ${tests[*]}; do args+=(--test "$t"); done
RUSTFLAGS="-Zsanitizer=address" RUSTDOCFLAGS="-Zsanitizer=address" \
ASAN_OPTIONS="detect_leaks=0" \
CARGO_TARGET_DIR=target/asan \
  cargo +nightly test -p coilc-capi --target x86_64-unknown-linux-gnu "${args[@]}"
