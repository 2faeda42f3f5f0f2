"""An independent reader on sortie's XDSL, and sortie on an independent writer's XDSL.

For every reference network in tests/reference/bnlearn/:
1. `sortie export NET.bif --to xdsl`, read by pgmpy's XDSLReader, answers every reference
   case as `sortie infer` on the BIF does, to 1e-9 (pgmpy's own engines renormalise rows
   and run out of memory on water and pigs, so the tables pgmpy read are handed to
   pyAgrum's LazyPropagation, exact and as written, as the references were made);
2. pgmpy's XDSLWriter writes the network (read from the BIF by pgmpy), `sortie import`
   makes a spec of it, and `sortie infer` on that spec answers every reference case as the
   reference posteriors say, to 1e-9, under the file's own names (a name the spec renamed
   keeps its spelling as the `id` attribute, and evidence is given under it).

Run from the repository root after `cargo build --release`:
    python3 tests/reference/pgmpy_xdsl.py
(creates bench/.venv with pgmpy on first use). Exit 0 when every comparison holds.
"""

import json
import os
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.join(ROOT, "bench"))
import venv_setup  # noqa: E402

venv_setup.ensure(__file__, ["pgmpy==1.1.2", "pyagrum"])

import pyagrum as gum  # noqa: E402
from pgmpy.readwrite import BIFReader, XDSLReader, XDSLWriter  # noqa: E402

SORTIE = os.path.join(ROOT, "target", "release", "sortie")
REF = os.path.join(ROOT, "tests", "reference", "bnlearn")
TOL = 1e-9


def sortie(*args):
    out = subprocess.run([SORTIE, *args], capture_output=True, text=True)
    if out.returncode != 0:
        raise SystemExit(f"sortie {' '.join(args)} failed:\n{out.stderr}")
    return out.stdout


def sortie_posteriors(path, evidence):
    ev = ",".join(f"{k}={v}" for k, v in evidence.items())
    return json.loads(sortie("infer", path, "--format", "json", "--evidence", ev))["marginals"]


def agrum_of(model):
    """pgmpy's model as a pyAgrum network, the CPT values exactly as pgmpy read them."""
    bn = gum.BayesNet()
    states = {v: [str(s) for s in model.get_cpds(v).state_names[v]] for v in model.nodes()}
    for v in model.nodes():
        bn.add(gum.LabelizedVariable(v, v, states[v]))
    for a, b in model.edges():
        bn.addArc(a, b)
    for v in model.nodes():
        cpd = model.get_cpds(v)
        parents = cpd.variables[1:]
        values = cpd.get_values()  # rows: child states; columns: parent configurations
        cards = [len(cpd.state_names[p]) for p in parents]
        for col in range(values.shape[1]):
            rest, cfg = col, {}
            for p, c in reversed(list(zip(parents, cards))):
                cfg[p] = str(cpd.state_names[p][rest % c])
                rest //= c
            bn.cpt(v)[cfg] = [float(x) for x in values[:, col]]
    return bn


def posteriors_of(bn, evidence):
    """Every marginal by pyAgrum's LazyPropagation (exact; it does not renormalise)."""
    ie = gum.LazyPropagation(bn)
    ie.setEvidence(evidence)
    ie.makeInference()
    return {bn.variable(n).name(): dict(zip(bn.variable(n).labels(), ie.posterior(n).tolist())) for n in bn.nodes()}


def worst(a, b):
    w = 0.0
    for v, dist in a.items():
        for s, p in dist.items():
            w = max(w, abs(p - b[v][s]))
    return w


def main():
    failed = False
    tmp = tempfile.mkdtemp(prefix="sortie-pgmpy-")
    for name in sorted(f[:-4] for f in os.listdir(REF) if f.endswith(".bif")):
        bif = os.path.join(REF, name + ".bif")
        cases = json.load(open(os.path.join(REF, name + ".json")))["cases"]
        # 1. sortie writes, pgmpy reads.
        xdsl = os.path.join(tmp, name + ".xdsl")
        sortie("export", bif, "--to", "xdsl", "-o", xdsl)
        bn = agrum_of(XDSLReader(xdsl).get_model())
        w1 = 0.0
        for case in cases:
            ours = sortie_posteriors(bif, case["evidence"])
            w1 = max(w1, worst(posteriors_of(bn, case["evidence"]), ours))
        # 2. pgmpy writes, sortie imports.
        written = os.path.join(tmp, name + "_pgmpy.xdsl")
        XDSLWriter(BIFReader(bif).get_model(), network_id=name).write(written)
        spec = os.path.join(tmp, name + "_pgmpy.mission")
        sortie("import", written, "-o", spec)
        w2 = 0.0
        for case in cases:
            ours = sortie_posteriors(spec, case["evidence"])
            w2 = max(w2, worst(case["marginals"], ours))
        ok = w1 <= TOL and w2 <= TOL
        failed |= not ok
        print(f"{name:<11} {len(cases)} cases | sortie's XDSL read by pgmpy vs sortie: {w1:.1e} | "
              f"pgmpy's XDSL imported by sortie vs reference: {w2:.1e} | {'ok' if ok else 'FAIL'}", flush=True)
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main()
