#!/usr/bin/env python3
"""Whole-process time and peak RSS of `sortie infer NET --format json` beside pyAgrum's
loadBN + LazyPropagation + every posterior in one process, on networks from 10^5 to 10^8
total clique entries, in the same run; then the time per warm query of both.

    cargo build --release && python3 bench/scale_compare.py   # creates bench/.venv with pyagrum
    python3 bench/scale_compare.py 15                         # one grid size only

Networks: water and pigs (bnlearn, with reference posteriors in tests/reference/bnlearn)
and n x n grids of binary variables (each with its upper and left neighbours as parents,
seeded random CPTs), whose cliques grow as 2^n. Both processes are timed by GNU time
(`/usr/bin/time -f "%e %M"`); each figure is the median of 3 runs. The clique entries are
pyAgrum's junction tree's (the sum over cliques of their table sizes).
"""

import json
import os
import random
import statistics
import subprocess
import sys
import tempfile
import venv_setup

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SORTIE = os.path.join(ROOT, "target", "release", "sortie")
REF = os.path.join(ROOT, "tests", "reference", "bnlearn")
RUNS = 3
QUERIES = 200
# Fewer warm queries on the largest grids, whose queries take seconds.
QUERIES_LARGE = 20

PYAGRUM_JOB = r"""
import sys, json, pyagrum as gum
bn = gum.loadBN(sys.argv[1])
ie = gum.LazyPropagation(bn)
ie.makeInference()
post = {bn.variable(i).name(): ie.posterior(i).tolist() for i in bn.nodes()}
print(json.dumps({"p_evidence": ie.evidenceProbability(), "n": len(post)}))
"""

PYAGRUM_WARM = r"""
import sys, json, time, statistics, pyagrum as gum
bn = gum.loadBN(sys.argv[1])
evs = [json.loads(l) for l in open(sys.argv[2])]
ie = gum.LazyPropagation(bn)
ie.makeInference()
times = []
for ev in evs:
    t0 = time.perf_counter()
    ie.eraseAllEvidence()
    ie.setEvidence(ev)
    ie.makeInference()
    post = [ie.posterior(i).tolist() for i in bn.nodes()]
    times.append(time.perf_counter() - t0)
print(statistics.median(times))
"""

CLIQUES = r"""
import sys, pyagrum as gum
bn = gum.loadBN(sys.argv[1])
ie = gum.LazyPropagation(bn)
jt = ie.junctionTree()
total = 0
for c in jt.nodes():
    size = 1
    for v in jt.clique(c):
        size *= bn.variable(v).domainSize()
    total += size
print(total)
"""


def grid(n, seed):
    rng = random.Random(seed)
    name = lambda r, c: f"g{r}_{c}"
    out = ["network grid {\n}\n"]
    for r in range(n):
        for c in range(n):
            out.append(f"variable {name(r, c)} {{\n  type discrete [ 2 ] {{ lo, hi }};\n}}\n")
    for r in range(n):
        for c in range(n):
            ps = [p for p in [name(r - 1, c) if r else None, name(r, c - 1) if c else None] if p]
            rows = []
            for k in range(2 ** len(ps)):
                p = round(rng.uniform(0.05, 0.95), 3)
                rows.append((k, p))
            if not ps:
                out.append(f"probability ( {name(r, c)} ) {{\n  table {rows[0][1]}, {round(1 - rows[0][1], 3)};\n}}\n")
                continue
            body = []
            for k, p in rows:
                states = ", ".join("hi" if k >> (len(ps) - 1 - j) & 1 else "lo" for j in range(len(ps)))
                body.append(f"  ({states}) {p}, {round(1 - p, 3)};\n")
            out.append(f"probability ( {name(r, c)} | {', '.join(ps)} ) {{\n{''.join(body)}}}\n")
    return "".join(out)


def timed(cmd):
    """(seconds, peak RSS in MB, stdout) of one process, by GNU time."""
    r = subprocess.run(["/usr/bin/time", "-f", "%e %M", *cmd], capture_output=True, text=True, check=True)
    secs, kb = r.stderr.strip().splitlines()[-1].split()
    return float(secs), int(kb) / 1024, r.stdout


def median_run(cmd):
    runs = [timed(cmd) for _ in range(RUNS)]
    return statistics.median(r[0] for r in runs), statistics.median(r[1] for r in runs), runs[0][2]


def evidence_file(path, tmp, queries):
    """`queries` evidence sets of 3 observed variables, seeded, one JSON object a line."""
    r = subprocess.run([SORTIE, "infer", path, "--format", "json"], capture_output=True, text=True, check=True)
    marg = json.loads(r.stdout)["marginals"]
    rng = random.Random(7)
    names = sorted(marg)
    lines = []
    for _ in range(queries):
        ev = {}
        for v in rng.sample(names, 3):
            ev[v] = max(marg[v], key=lambda s: marg[v][s] * rng.random())
        lines.append(json.dumps(ev))
    out = os.path.join(tmp, os.path.basename(path) + ".jsonl")
    with open(out, "w") as f:
        f.write("\n".join(lines))
    one = out + ".1"
    with open(one, "w") as f:
        f.write(lines[0])
    return out, one


def main():
    venv_setup.ensure(__file__, ["pyagrum"])
    py = sys.executable
    tmp = tempfile.mkdtemp()
    sizes = [int(a) for a in sys.argv[1:]] or [10, 13, 15, 16]
    nets = [("water", os.path.join(REF, "water.bif")), ("pigs", os.path.join(REF, "pigs.bif"))] if not sys.argv[1:] else []
    for n in sizes:
        path = os.path.join(tmp, f"grid{n}.bif")
        with open(path, "w") as f:
            f.write(grid(n, n))
        nets.append((f"grid {n}x{n}", path))
    print("| network | clique entries (pyAgrum JT) | sortie s | sortie MB | pyAgrum s | pyAgrum MB | sortie us/query | sortie one thread | pyAgrum us/query |")
    print("|---|---|---|---|---|---|---|---|---|")
    for name, path in nets:
        entries = int(subprocess.run([py, "-c", CLIQUES, path], capture_output=True, text=True, check=True).stdout)
        s_t, s_m, s_out = median_run([SORTIE, "infer", path, "--format", "json"])
        p_t, p_m, p_out = median_run([py, "-c", PYAGRUM_JOB, path])
        pe_s, pe_p = json.loads(s_out)["p_evidence"], json.loads(p_out)["p_evidence"]
        # A sanity check only (pyAgrum's loadBN may renormalise rows that sum to 1 within
        # 1e-7; the posteriors are checked to 1e-9 against tests/reference by the tests).
        assert abs(pe_s - pe_p) <= 1e-6 * max(pe_p, 1e-300), (name, pe_s, pe_p)
        queries = QUERIES_LARGE if entries > 5e7 else QUERIES
        many, one = evidence_file(path, tmp, queries)
        t_one = median_run([SORTIE, "infer", path, "--evidence-file", one])[0]
        per_query = lambda extra: max(median_run([SORTIE, "infer", path, "--evidence-file", many, *extra])[0] - t_one, 0.0) / (queries - 1) * 1e6
        s_q, s_q1 = per_query([]), per_query(["--threads", "1"])
        p_q = float(subprocess.run([py, "-c", PYAGRUM_WARM, path, many], capture_output=True, text=True, check=True).stdout) * 1e6
        print(f"| {name} | {entries:.2e} | {s_t:.2f} | {s_m:.0f} | {p_t:.2f} | {p_m:.0f} | {s_q:.0f} | {s_q1:.0f} | {p_q:.0f} |", flush=True)


if __name__ == "__main__":
    main()
