"""Runs test_decision_core.py on the generated core in DIR (its verilog/ folder with the
golden vectors beside it) under iverilog; exits non-zero when a test fails.

    python tests/cocotb/run.py DIR
"""

import os
import sys
from pathlib import Path

from cocotb_tools.check_results import get_results
from cocotb_tools.runner import get_runner


def main():
    core = Path(sys.argv[1]).resolve()
    here = Path(__file__).resolve().parent
    runner = get_runner("icarus")
    runner.build(sources=[core / "decision_core.v"], hdl_toplevel="decision_core", build_dir=core / "sim_build", always=True, timescale=("1ns", "1ps"))
    results = runner.test(
        hdl_toplevel="decision_core",
        test_module="test_decision_core",
        test_dir=core,
        build_dir=core / "sim_build",
        extra_env={"PYTHONPATH": str(here) + os.pathsep + os.environ.get("PYTHONPATH", "")},
    )
    tests, failed = get_results(results)
    print(f"COCOTB {tests - failed} of {tests} passed")
    sys.exit(1 if failed or tests == 0 else 0)


if __name__ == "__main__":
    main()
