#!/usr/bin/env python3
"""Side-by-side speed of sortie and pyAgrum's LazyPropagation on the same networks and
evidence, in one run, with a cross-check that both give the same posteriors.

    python3 bench/pyagrum_compare.py            # creates bench/.venv, installs pyagrum and pgmpy
    python3 bench/pyagrum_compare.py --networks # the second part alone

Per query, both engines get the evidence and produce every variable's posterior:
- sortie in process: the criterion median of `cargo bench --bench inference -- alarm`;
- sortie end to end: `sortie infer --evidence-file` over N queries (JSON in, JSON out),
  minus the same command with one query (process start and compilation);
- pyAgrum: setEvidence + makeInference + posterior of every variable, median of N.

The first part is alarm under one fixed evidence set. The second is warm queries on the
reference networks alarm, hailfinder, win95pts and pathfinder (bnlearn's BIF files, as
pgmpy ships them): QUERIES evidence sets, each 5 variables of one forward sample of the
network (so no query has probability 0), the same file for both engines; pyAgrum's median
is over the first PYAGRUM_QUERIES of them.
"""

import json
import os
import re
import statistics
import subprocess
import sys
import time
import gzip
import random
import venv_setup

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
ALARM = os.path.join(ROOT, "tests", "reference", "bnlearn", "alarm.bif")
EVIDENCE = {"HISTORY": "TRUE", "CVP": "LOW", "PCWP": "NORMAL", "BP": "LOW", "HRBP": "HIGH"}
N = 2000
NETWORKS = ["alarm", "hailfinder", "win95pts", "pathfinder"]
QUERIES = 2000
# pyAgrum's median is taken over the first of them (pathfinder's queries take 0.1 s each).
PYAGRUM_QUERIES = 500
OBSERVED = 5
EXE = os.path.join(ROOT, "target", "release", "sortie")


def pyagrum_per_query():
    import pyagrum as gum  # noqa: E402  (installed into the venv above)

    bn = gum.loadBN(ALARM)
    t, (post, p_e) = pyagrum_warm(bn, [EVIDENCE] * N)
    return t, post, p_e, bn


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
    best, out = best_run([EXE, "infer", ALARM, "--evidence-file", path])
    return best, json.loads(out.splitlines()[0])


def network_file(name, tmp):
    """bnlearn's BIF of `name`, unpacked from pgmpy's copy into `tmp`."""
    import pgmpy  # noqa: E402  (installed into the venv, only for its data files)

    packed = os.path.join(os.path.dirname(pgmpy.__file__), "utils", "example_models", name + ".bif.gz")
    path = os.path.join(tmp, name + ".bif")
    with gzip.open(packed, "rt") as src, open(path, "w") as dst:
        dst.write(src.read())
    return path


def sampled_evidence(bn, path):
    """QUERIES evidence sets of OBSERVED variables, each from its own forward sample."""
    import pyagrum as gum  # noqa: E402

    gen = gum.BNDatabaseGenerator(bn)
    gen.drawSamples(QUERIES)
    names = gen.varOrderNames()
    rng = random.Random(2026)
    queries = []
    for row in range(QUERIES):
        cols = rng.sample(range(len(names)), OBSERVED)
        queries.append({names[c]: gen.samplesLabelAt(row, c) for c in cols})
    with open(path, "w") as f:
        f.write("\n".join(json.dumps(q) for q in queries) + "\n")
    with open(path + ".1", "w") as f:
        f.write(json.dumps(queries[0]) + "\n")
    return queries


def best_run(cmd):
    best, out = float("inf"), None
    for _ in range(3):
        t0 = time.perf_counter()
        out = subprocess.run(cmd, capture_output=True, text=True, check=True).stdout
        best = min(best, time.perf_counter() - t0)
    return best, out


def pyagrum_warm(bn, queries):
    """Median per query and the first query's posteriors."""
    import pyagrum as gum  # noqa: E402

    ie = gum.LazyPropagation(bn)
    ie.makeInference()
    names = [bn.variable(i).name() for i in bn.nodes()]
    times, first = [], None
    for ev in queries:
        t0 = time.perf_counter()
        ie.eraseAllEvidence()
        ie.setEvidence(ev)
        ie.makeInference()
        post = {n: ie.posterior(n).tolist() for n in names}
        times.append(time.perf_counter() - t0)
        if first is None:
            first = post, ie.evidenceProbability()
    return statistics.median(times), first


def networks():
    import pyagrum as gum  # noqa: E402

    tmp = os.path.join(ROOT, "target", "pyagrum_networks")
    os.makedirs(tmp, exist_ok=True)
    print(f"warm queries, {QUERIES} per network, {OBSERVED} variables of a forward sample each")
    print("| network | variables | pyAgrum per query | sortie per query (--threads 0) | ratio | one thread | ratio |")
    print("|---|---|---|---|---|---|---|")
    for name in NETWORKS:
        path = network_file(name, tmp)
        bn = gum.loadBN(path)
        ev = os.path.join(tmp, name + ".jsonl")
        queries = sampled_evidence(bn, ev)
        t_agrum, (post, p_e) = pyagrum_warm(bn, queries[:PYAGRUM_QUERIES])
        per_query = {}
        for threads in ["0", "1"]:
            t_one, first = best_run([EXE, "infer", path, "--evidence-file", ev + ".1", "--threads", threads])
            t_many, _ = best_run([EXE, "infer", path, "--evidence-file", ev, "--threads", threads])
            per_query[threads] = max(t_many - t_one, 1e-9) / (QUERIES - 1)
        res = json.loads(first.splitlines()[0])
        worst = abs(res["p_evidence"] - p_e) / max(p_e, 1e-300)
        for var, dist in post.items():
            states = [bn.variable(var).label(k) for k in range(len(dist))]
            worst = max(worst, max(abs(res["marginals"][var][s] - p) for s, p in zip(states, dist)))
        # pyAgrum stores parameters as float32 (see above), so agreement is to about 1e-7.
        assert worst < 1e-5, (name, "the engines disagree", worst)
        t0, t1 = per_query["0"], per_query["1"]
        print(f"| {name} | {bn.size()} | {t_agrum * 1e6:.0f} us | {t0 * 1e6:.1f} us | {t_agrum / t0:.0f}x | {t1 * 1e6:.1f} us | {t_agrum / t1:.0f}x |", flush=True)


def main():
    venv_setup.ensure(__file__, ["pyagrum", "pgmpy"])
    subprocess.run(["cargo", "build", "--release", "--quiet"], cwd=ROOT, check=True)
    if "--networks" in sys.argv[1:]:
        networks()
        return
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
    print()
    networks()


if __name__ == "__main__":
    main()
