#!/usr/bin/env python3
"""Side-by-side speed of sortie and pyAgrum's LazyPropagation on the same network and
evidence, in one run, with a cross-check that both give the same posteriors.

    python3 bench/pyagrum_compare.py            # creates bench/.venv and installs pyagrum

Per query, both engines get the evidence and produce every variable's posterior:
- sortie in process: the criterion median of `cargo bench --bench inference -- alarm`;
- sortie end to end: `sortie infer --evidence-file` over N queries (JSON in, JSON out),
  minus the same command with one query (process start and compilation);
- pyAgrum: setEvidence + makeInference + posterior of every variable, median of N.
"""

import json
import os
import re
import statistics
import subprocess
import sys
import time
import venv_setup

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
ALARM = os.path.join(ROOT, "tests", "reference", "bnlearn", "alarm.bif")
EVIDENCE = {"HISTORY": "TRUE", "CVP": "LOW", "PCWP": "NORMAL", "BP": "LOW", "HRBP": "HIGH"}
N = 2000


def pyagrum_per_query():
    import pyagrum as gum  # noqa: E402  (installed into the venv above)

    bn = gum.loadBN(ALARM)
    ie = gum.LazyPropagation(bn)
    names = [bn.variable(i).name() for i in bn.nodes()]
    times = []
    for _ in range(N):
        t0 = time.perf_counter()
        ie.eraseAllEvidence()
        ie.setEvidence(EVIDENCE)
        ie.makeInference()
        post = {n: ie.posterior(n).tolist() for n in names}
        times.append(time.perf_counter() - t0)
    return statistics.median(times), post, ie.evidenceProbability(), bn


def sortie_in_process():
    out = subprocess.run(
        ["cargo", "bench", "--bench", "inference", "--", "--warm-up-time", "2", "--measurement-time", "5", "alarm"],
        cwd=ROOT, capture_output=True, text=True, check=True,
    ).stdout
    m = re.search(r"alarm_all_marginals_5_evidence\s+time:\s+\[\S+ \S+ (\S+) (\S+)", out)
    value, unit = float(m.group(1)), m.group(2)
    return value * {"ns": 1e-9, "µs": 1e-6, "us": 1e-6, "ms": 1e-3}[unit]


def sortie_batch(path, n):
    with open(path, "w") as f:
        for _ in range(n):
            f.write(json.dumps(EVIDENCE) + "\n")
    exe = os.path.join(ROOT, "target", "release", "sortie")
    best = float("inf")
    for _ in range(3):
        t0 = time.perf_counter()
        out = subprocess.run([exe, "infer", ALARM, "--evidence-file", path], capture_output=True, text=True, check=True)
        best = min(best, time.perf_counter() - t0)
    return best, json.loads(out.stdout.splitlines()[0])


def main():
    venv_setup.ensure(__file__, ["pyagrum"])
    subprocess.run(["cargo", "build", "--release", "--quiet"], cwd=ROOT, check=True)
    t_agrum, post, p_e, bn = pyagrum_per_query()
    t_sortie = sortie_in_process()
    tmp = os.path.join(ROOT, "target", "pyagrum_queries.jsonl")
    t_one, res = sortie_batch(tmp, 1)
    t_many, _ = sortie_batch(tmp, N)
    t_cli = (t_many - t_one) / (N - 1)
    # Same numbers, or the speed means nothing. pyAgrum's BIF reader rounds every parameter
    # to float32 (0.98 becomes 0.9800000190734863), so the two agree to about 1e-8, not 1e-12;
    # sortie uses the numbers as written (tests/reference_posteriors.rs checks them to 1e-9).
    worst = abs(res["p_evidence"] - p_e)
    for name, dist in post.items():
        states = [bn.variable(name).label(k) for k in range(len(dist))]
        worst = max(worst, max(abs(res["marginals"][name][s] - p) for s, p in zip(states, dist)))
    print(f"alarm, evidence {EVIDENCE}")
    print(f"  largest difference sortie vs pyAgrum: {worst:.2e}")
    print(f"  pyAgrum LazyPropagation per query:   {t_agrum * 1e6:9.1f} us (median of {N})")
    print(f"  sortie in process per query:         {t_sortie * 1e6:9.1f} us (criterion median)  ratio {t_agrum / t_sortie:6.1f}x")
    print(f"  sortie infer --evidence-file:        {t_cli * 1e6:9.1f} us (JSON in and out)      ratio {t_agrum / t_cli:6.1f}x")
    assert worst < 1e-6, "the engines disagree"


if __name__ == "__main__":
    main()
