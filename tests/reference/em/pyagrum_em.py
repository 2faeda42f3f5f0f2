"""Writes the fixtures tests/learning.rs compares `sortie learn` on static networks against.

For asia and child (tests/reference/bnlearn): 3000 rows sampled from a seeded perturbation
of the network (each CPT row mixed half and half with a Dirichlet draw on its support), written complete
(NAME_complete.csv) and with 20% of the cells blanked by a seeded mask (NAME_missing.csv),
both in sortie's trace format. Then, independently of sortie:

- the counts of every (variable, parent configuration, state) in the complete data, by
  plain counting (NAME_counts.json);
- pyAgrum's BNLearner EM on the blanked data, started from the BIF's own tables (no noise,
  no prior), run to convergence, and the log-likelihood of the blanked data under its
  result by exact inference (LazyPropagation), with the start's (NAME_pyagrum.json).

Run with any python that has pyagrum and numpy:
    python3 tests/reference/em/pyagrum_em.py
"""

import csv
import json
import math
import os
import subprocess
import tempfile

import numpy as np
import pyagrum as gum

HERE = os.path.dirname(os.path.abspath(__file__))
BNLEARN = os.path.join(HERE, "..", "bnlearn")
ROWS = 3000
MISSING = 0.2


def perturbed(bn, rng):
    world = gum.BayesNet(bn)
    for node in world.nodes():
        cpt = world.cpt(node)
        k = world.variable(node).domainSize()
        arr = np.array(cpt.toarray()).reshape(-1, k)
        for r in range(arr.shape[0]):
            # Zeros stay zero (asia's `either` is deterministic): the data must stay
            # possible under the BIF's own tables, where EM starts.
            support = arr[r] > 0
            if support.sum() > 1:
                draw = np.zeros(k)
                draw[support] = rng.dirichlet(np.ones(support.sum()))
                arr[r] = 0.5 * arr[r] + 0.5 * draw
        cpt.fillWith(arr.reshape(-1).tolist())
    return world


def sample(world, rng):
    """Ancestral sampling in topological order (numpy's seeded generator)."""
    order = world.topologicalOrder()
    rows = []
    for _ in range(ROWS):
        x = {}
        for node in order:
            cpt = world.cpt(node)
            inst = gum.Instantiation(cpt)
            for par in world.parents(node):
                inst.chgVal(world.variable(par).name(), x[par])
            var = world.variable(node)
            probs = []
            for s in range(var.domainSize()):
                inst.chgVal(var.name(), s)
                probs.append(cpt.get(inst))
            probs = np.array(probs) / sum(probs)
            x[node] = int(rng.choice(len(probs), p=probs))
        rows.append(x)
    return rows


def write_trace(path, bn, names, rows, mask):
    with open(path, "w") as f:
        f.write("t," + ",".join(names) + "\n")
        for t, x in enumerate(rows):
            cells = []
            for j, name in enumerate(names):
                node = bn.idFromName(name)
                cells.append("" if mask[t][j] else bn.variable(node).label(x[node]))
            f.write(f"{t}," + ",".join(cells) + "\n")


def counts(bn, names, rows):
    out = {}
    for name in names:
        node = bn.idFromName(name)
        parents = [bn.variable(p).name() for p in bn.cpt(node).names[1:]]
        table = {}
        for x in rows:
            cfg = ",".join(bn.variable(bn.idFromName(p)).label(x[bn.idFromName(p)]) for p in parents)
            state = bn.variable(node).label(x[node])
            table.setdefault(cfg, {}).setdefault(state, 0)
            table[cfg][state] += 1
        out[name] = {"parents": parents, "counts": table}
    return out


def loglik(bn, names, rows, mask):
    seen = {}
    total = 0.0
    for t, x in enumerate(rows):
        ev = tuple((n, x[bn.idFromName(n)]) for j, n in enumerate(names) if not mask[t][j])
        if ev not in seen:
            ie = gum.LazyPropagation(bn)
            ie.setEvidence({n: s for n, s in ev})
            ie.makeInference()
            seen[ev] = math.log(ie.evidenceProbability())
        total += seen[ev]
    return total


def main():
    for name, seed in [("asia", 11), ("child", 12)]:
        rng = np.random.default_rng(seed)
        # sortie's import renames states such as `Asy/Patch` or `<5` (names are identifiers),
        # which pyAgrum cannot read either: both read the network with sortie's names
        # (`sortie export --to bif`, the same tables).
        root = os.path.join(HERE, "..", "..", "..")
        spec = os.path.join(tempfile.mkdtemp(), f"{name}.mission")
        sortie = ["cargo", "run", "--quiet", "--"]
        subprocess.run(sortie + ["import", os.path.join(BNLEARN, f"{name}.bif"), "--as-network", "-o", spec],
                       check=True, capture_output=True, cwd=root)
        text = subprocess.run(sortie + ["export", spec, "--to", "bif"],
                              check=True, capture_output=True, text=True, cwd=root).stdout
        with tempfile.NamedTemporaryFile("w", suffix=".bif", delete=False) as f:
            f.write(text)
        bn = gum.loadBN(f.name)
        os.unlink(f.name)
        names = sorted(bn.variable(n).name() for n in bn.nodes())
        world = perturbed(bn, rng)
        rows = sample(world, rng)
        none = [[False] * len(names) for _ in rows]
        mask = (rng.random((ROWS, len(names))) < MISSING).tolist()
        write_trace(os.path.join(HERE, f"{name}_complete.csv"), bn, names, rows, none)
        write_trace(os.path.join(HERE, f"{name}_missing.csv"), bn, names, rows, mask)
        with open(os.path.join(HERE, f"{name}_counts.json"), "w") as f:
            json.dump(counts(bn, names, rows), f, indent=1, sort_keys=True)
            f.write("\n")
        with tempfile.TemporaryDirectory() as tmp:
            db = os.path.join(tmp, "db.csv")
            with open(db, "w", newline="") as f:
                w = csv.writer(f)
                w.writerow(names)
                for t, x in enumerate(rows):
                    w.writerow(["?" if mask[t][j] else bn.variable(bn.idFromName(n)).label(x[bn.idFromName(n)])
                                for j, n in enumerate(names)])
            learner = gum.BNLearner(db, bn, ["?"])
            learner.useNoPrior()
            learner.useEM(1e-12, 0.0)
            learner.EMsetMaxIter(10000)
            learned = learner.learnParameters(bn)
            result = {
                "note": "written by tests/reference/em/pyagrum_em.py",
                "pyagrum": gum.__version__,
                "rows": ROWS,
                "iterations": learner.EMnbrIterations(),
                "start_log_likelihood": loglik(bn, names, rows, mask),
                "log_likelihood": loglik(learned, names, rows, mask),
            }
        with open(os.path.join(HERE, f"{name}_pyagrum.json"), "w") as f:
            json.dump(result, f, indent=1)
            f.write("\n")
        print(name, result)


if __name__ == "__main__":
    main()
