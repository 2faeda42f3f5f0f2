#!/usr/bin/env bash
# The whole test suite on a fresh machine: installs what is missing, then checks
# formatting, lints, the tests, the no_std core, and canonical specs.
set -euo pipefail
cd "$(dirname "$0")/.."

# System packages the tests need (z3 for the verifier, HDL simulators for the FPGA work).
need=()
dpkg -s libz3-dev >/dev/null 2>&1 || need+=(libz3-dev)
# The z3 binary re-solves the SMT-LIB files `check --emit-smt` writes.
command -v z3 >/dev/null 2>&1 || need+=(z3)
# The generated HLS C is compiled and run against the golden vectors.
command -v gcc >/dev/null 2>&1 || need+=(gcc)
# The FPGA core's Verilog is simulated by iverilog against the golden vectors.
command -v iverilog >/dev/null 2>&1 || need+=(iverilog)
# ... and synthesised by yosys (`sortie fpga --synth`, tests/verilog.rs).
command -v yosys >/dev/null 2>&1 || need+=(yosys)
# ... and linted by verilator (`--lint-only -Wall` prints nothing on every core the tests generate).
command -v verilator >/dev/null 2>&1 || need+=(verilator)
# ... whose C++ model, built with g++ and make, runs the generated C driver (tests/cosim.rs).
command -v g++ >/dev/null 2>&1 || need+=(g++)
command -v make >/dev/null 2>&1 || need+=(make)
# ... and driven over its AXI4-Lite port by cocotb (tests/cocotb.rs), in a venv of its own.
python3 -c 'import ensurepip' >/dev/null 2>&1 || need+=(python3-venv)
# `sortie fly` decodes video cameras with ffmpeg (tests/video.rs).
command -v ffmpeg >/dev/null 2>&1 || need+=(ffmpeg)
if [ ${#need[@]} -gt 0 ]; then
  if [ "$(id -u)" = 0 ]; then
    apt-get update && apt-get install -y "${need[@]}"
  else
    sudo apt-get update && sudo apt-get install -y "${need[@]}"
  fi
fi

coco=target/cocotb-venv
if ! "$coco/bin/python" -c 'import cocotb, cocotbext.axi' >/dev/null 2>&1; then
  python3 -m venv "$coco"
  "$coco/bin/pip" install --quiet "cocotb==2.1.0" "cocotbext-axi==0.1.28"
fi

# pymavlink plays the autopilot for `sortie onboard` (tests/onboard.rs), in a venv of its own.
mav=target/mavlink-venv
if ! "$mav/bin/python" -c 'import pymavlink' >/dev/null 2>&1; then
  python3 -m venv "$mav"
  "$mav/bin/pip" install --quiet "pymavlink==2.4.50"
fi

cargo fmt --all -- --check
cargo clippy --workspace --all-targets -- -D warnings
cargo test --workspace
cargo build --lib --no-default-features --features capi
# The onboard library: the engine and bundle with std but no z3, CLI, plotting, vision or XML
# crates (tests/architecture.rs checks its dependency tree; this checks that it compiles).
cargo build --lib --no-default-features --features std
# ... and the onboard program's library: MAVLink, no vision (tests/architecture.rs checks its tree).
cargo build --lib --no-default-features --features onboard
# Every Kani driver in proofs/ type-checks with `--cfg kani` against a stub of Kani's API
# (only the proofs crate gets the cfg; dependencies have Kani code of their own).
cargo rustc --quiet -p proofs --lib --profile=check --features kani-stub --target-dir target/kani -- --cfg kani -D warnings
# The core as a no_std staticlib with no allocator, linked into C, is `tests/c_replay.rs`
# (run by `cargo test` above); its lints are checked here.
cargo clippy --quiet --manifest-path tests/no_std_smoke/Cargo.toml -- -D warnings
cargo run --quiet -- fmt --check spec/*.mission spec/examples/*.mission spec/examples/tutorial/*.mission spec/worlds/*.mission spec/refuted/*.mission spec/warn/*.mission
