"""Runs a bench script inside bench/.venv with the packages it needs (created on first use)."""

import os
import subprocess
import sys
import venv

VENV = os.path.join(os.path.dirname(os.path.abspath(__file__)), ".venv")


def ensure(script, packages):
    """Re-executes `script` with the venv's python after installing `packages` there."""
    py = os.path.join(VENV, "bin", "python")
    if os.path.realpath(sys.prefix) == os.path.realpath(VENV):
        return
    if not os.path.exists(py):
        venv.create(VENV, with_pip=True)
    subprocess.run([py, "-m", "pip", "install", "--quiet", *packages], check=True)
    os.execv(py, [py, os.path.abspath(script)] + sys.argv[1:])
