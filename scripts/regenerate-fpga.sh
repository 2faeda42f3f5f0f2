#!/usr/bin/env bash
# Rewrites the checked-in fixed-point artifacts of the case study: the golden vectors
# (vectors/uav_case_study/) and the FPGA core (fpga/uav_case_study/: HLS C, Verilog and the
# synthesis report, which needs yosys). tests/vectors.rs, tests/hls.rs and tests/verilog.rs
# fail when these are stale.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo run --quiet --release -- vectors spec/uav_case_study.mission --out vectors/uav_case_study
cargo run --quiet --release -- fpga spec/uav_case_study.mission --out fpga/uav_case_study --synth --simulate
