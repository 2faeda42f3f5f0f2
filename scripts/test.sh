#!/usr/bin/env bash
# The whole test suite on a fresh machine: installs what is missing, then checks
# formatting, lints, the tests, the no-default-features build, and canonical specs.
set -euo pipefail
cd "$(dirname "$0")/.."

# System packages the tests need (z3 for the verifier, HDL simulators for the FPGA work).
need=()
dpkg -s libz3-dev >/dev/null 2>&1 || need+=(libz3-dev)
if [ ${#need[@]} -gt 0 ]; then
  if [ "$(id -u)" = 0 ]; then
    apt-get update && apt-get install -y "${need[@]}"
  else
    sudo apt-get update && sudo apt-get install -y "${need[@]}"
  fi
fi

cargo fmt --all -- --check
cargo clippy --workspace --all-targets -- -D warnings
cargo test --workspace
cargo build --lib --no-default-features
cargo run --quiet -- fmt --check spec/*.mission spec/examples/*.mission spec/refuted/*.mission spec/warn/*.mission
