#!/usr/bin/env python3
"""EM speed on static networks with missing values: sortie, pyAgrum and pgmpy on the same
data in one run (asia and child from tests/reference/bnlearn, 3000 rows with 20% of the
cells blanked: tests/reference/em/NAME_missing.csv), each started from the BIF's tables.

    python3 bench/em_compare.py            # creates bench/.venv and installs the peers

Per EM iteration, warm, start-up subtracted: each tool runs K and K + N iterations and the
difference is divided by N (the median of several runs), so reading the data, building the
engine and the first pass are out of the figure for all three:
- sortie: `sortie learn NAME.bif --data NAME_missing.csv --iterations K --tolerance 0`
  (the release binary; K = 0 is one E-step);
- pyAgrum: BNLearner EM (useEM with no noise, no prior) with EMsetMaxIter(K) and (K + N),
  divided by the iterations it reports;
- pgmpy: ExpectationMaximization.get_parameters(max_iter=K) and (K + N), from the BIF's
  CPDs (asia only: pgmpy takes minutes per iteration on child).
"""

import os
import statistics
import subprocess
import sys
import tempfile
import time

import venv_setup

venv_setup.ensure(__file__, ["pyagrum", "pgmpy", "pandas", "numpy"])

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SORTIE = os.path.join(ROOT, "target", "release", "sortie")
RUNS = 3


def median_time(fn):
    times = []
    for _ in range(RUNS):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def sortie_per_iteration(name, n):
    bif = os.path.join(ROOT, "tests", "reference", "bnlearn", f"{name}.bif")
    data = os.path.join(ROOT, "tests", "reference", "em", f"{name}_missing.csv")
    out = os.path.join(tempfile.mkdtemp(), "learned.mission")

    def run(k):
        return lambda: subprocess.run(
            [SORTIE, "learn", bif, "--data", data, "-o", out, "--iterations", str(k), "--tolerance", "0"],
            check=True, capture_output=True,
        )

    return (median_time(run(n)) - median_time(run(0))) / n


def sortie_bif(name):
    """The network with sortie's identifier names (pyAgrum and pgmpy cannot read child's)."""
    spec = os.path.join(tempfile.mkdtemp(), f"{name}.mission")
    subprocess.run([SORTIE, "import", os.path.join(ROOT, "tests", "reference", "bnlearn", f"{name}.bif"),
                    "--as-network", "-o", spec], check=True, capture_output=True)
    text = subprocess.run([SORTIE, "export", spec, "--to", "bif"], check=True, capture_output=True, text=True).stdout
    path = os.path.join(tempfile.mkdtemp(), f"{name}.bif")
    with open(path, "w") as f:
        f.write(text)
    return path


def database(name):
    """The missing-value data as pyAgrum's CSV (`?` for a missing cell)."""
    src = os.path.join(ROOT, "tests", "reference", "em", f"{name}_missing.csv")
    path = os.path.join(tempfile.mkdtemp(), "db.csv")
    with open(src) as f, open(path, "w") as g:
        for k, line in enumerate(f):
            cells = line.rstrip("\n").split(",")[1:]
            g.write(",".join(c if c or k == 0 else "?" for c in cells) + "\n")
    return path


def pyagrum_per_iteration(name, n, bif):
    import pyagrum as gum

    bn = gum.loadBN(bif)
    db = database(name)
    done = {}

    def run(k):
        def go():
            learner = gum.BNLearner(db, bn, ["?"])
            learner.useNoPrior()
            learner.useEM(1e-300, 0.0)
            learner.EMdisableEpsilon()
            learner.EMdisableMinEpsilonRate()
            learner.EMsetMaxIter(k)
            learner.learnParameters(bn)
            done[k] = learner.EMnbrIterations()
        return go

    t_small, t_big = median_time(run(1)), median_time(run(1 + n))
    return (t_big - t_small) / max(1, done[1 + n] - done[1])


def pgmpy_per_iteration(name, n, bif):
    import numpy as np
    import pandas as pd
    from pgmpy.estimators import ExpectationMaximization
    from pgmpy.readwrite import BIFReader

    model = BIFReader(bif).get_model()
    src = os.path.join(ROOT, "tests", "reference", "em", f"{name}_missing.csv")
    data = pd.read_csv(src, dtype=str, keep_default_na=False).drop(columns=["t"]).replace("", np.nan)
    cpds = {c.variable: c for c in model.get_cpds()}

    def run(k):
        return lambda: ExpectationMaximization(model, data).get_parameters(
            max_iter=k, atol=0.0, init_cpds=cpds, show_progress=False, seed=1
        )

    return (median_time(run(1 + n)) - median_time(run(1))) / n


def main():
    subprocess.run(["cargo", "build", "--release", "--quiet"], check=True, cwd=ROOT)
    print("| network | sortie per iteration | pyAgrum per iteration | pgmpy per iteration | sortie vs pyAgrum | sortie vs pgmpy |")
    print("|---|---:|---:|---:|---:|---:|")
    for name, n, with_pgmpy in [("asia", 20, True), ("child", 20, False)]:
        bif = sortie_bif(name)
        s = sortie_per_iteration(name, n)
        a = pyagrum_per_iteration(name, n, bif)
        p = pgmpy_per_iteration(name, 2, bif) if with_pgmpy else None
        ps = f"{p * 1e3:.1f} ms" if p else "not run"
        vs = f"{p / s:.0f}x" if p else ""
        print(f"| {name} | {s * 1e3:.3f} ms | {a * 1e3:.3f} ms | {ps} | {a / s:.0f}x | {vs} |", flush=True)


if __name__ == "__main__":
    sys.exit(main())
