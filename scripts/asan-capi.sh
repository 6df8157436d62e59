#!/usr/bin/env bash
# The C ABI's concurrency and handle tests under AddressSanitizer.
#
# `-Zsanitizer=address` is an unstable rustc flag: this uses a nightly
# toolchain when rustup has one (COILC_ASAN_TOOLCHAIN=stable skips it), and
# otherwise the installed stable one with RUSTC_BOOTSTRAP=1 (stable ships
# the ASan runtime, librustc-stable_rt.asan.a, so nothing is downloaded).
# The standard library is not rebuilt (that would need rust-src); heap
# errors in the workspace's code are still found, since ASan replaces malloc
# and free. It builds into target/asan-nightly or target/asan-stable (the
# dependencies too: about 6 min of CPU the first time) and runs the tests
# that race `coilc_session_free` against `coilc_session_load` and against
# the per-sample calls, use stale handles, and drive random call sequences
# through the C ABI; ASan aborts the run on any use-after-free, double free
# or out-of-bounds access. Too slow for `.ci/run` (docs/robot-session.md).
#
#   scripts/asan-capi.sh            # the robot_contract and session tests
#   scripts/asan-capi.sh NAME…      # other coilc-capi test targets
set -euo pipefail
cd "$(dirname "$0")/.."
tests=("${@:-robot_contract session}")
args=()
for t in ${tests[*]}; do args+=(--test "$t"); done
if [ "${COILC_ASAN_TOOLCHAIN:-}" != stable ] && rustup run nightly rustc --version >/dev/null 2>&1; then
  toolchain=(+nightly) name=nightly
else
  toolchain=() name=stable
  export RUSTC_BOOTSTRAP=1
fi
echo "asan-capi: rustc ${toolchain[*]:-(default)} $(rustc "${toolchain[@]}" --version)" >&2
# No incremental artefacts: a one-off build, and they more than double its
# disk use (about 1 GB without them).
CARGO_INCREMENTAL=0 \
RUSTFLAGS="-Zsanitizer=address" RUSTDOCFLAGS="-Zsanitizer=address" \
ASAN_OPTIONS="detect_leaks=0" \
CARGO_TARGET_DIR="target/asan-$name" \
  cargo "${toolchain[@]}" test -p coilc-capi --target x86_64-unknown-linux-gnu "${args[@]}"
