"""Writes the hmmlearn fixture tests/learning.rs compares `sortie learn` against.

An independent Baum-Welch: hmmlearn's CategoricalHMM, started from the tables of
hmm.mission (init_params="", so nothing is re-initialised), no prior (hmmlearn's default
Dirichlet concentration of 1 adds nothing), 30 iterations. The 20 sequences are sampled
from a different, seeded HMM and written as data.csv (one flight per run of t from 0).
The fixture holds the log-likelihood before each M-step (hmmlearn's E-step score), the
score after the last, and the learned tables.

Run: python3 bench/venv_setup.py is not needed; any python with hmmlearn and numpy:
    python3 tests/reference/hmm/hmmlearn_fixture.py
"""

import json
import os

import numpy as np
from hmmlearn.hmm import CategoricalHMM

HERE = os.path.dirname(os.path.abspath(__file__))
Z = ["calm", "busy", "storm"]
X = ["o0", "o1", "o2", "o3"]

# The starting tables: what hmm.mission says (exact decimals).
START = np.array([0.5, 0.3, 0.2])
TRANS = np.array([[0.8, 0.15, 0.05], [0.2, 0.6, 0.2], [0.1, 0.3, 0.6]])
EMIT = np.array([[0.5, 0.3, 0.15, 0.05], [0.1, 0.4, 0.4, 0.1], [0.05, 0.15, 0.3, 0.5]])

# The world the data comes from.
TRUE_START = np.array([0.6, 0.25, 0.15])
TRUE_TRANS = np.array([[0.9, 0.08, 0.02], [0.15, 0.7, 0.15], [0.05, 0.25, 0.7]])
TRUE_EMIT = np.array([[0.6, 0.25, 0.1, 0.05], [0.1, 0.5, 0.3, 0.1], [0.05, 0.1, 0.25, 0.6]])


def fmt_row(row):
    return " ".join(f"{s} {p:g}" for s, p in zip(X if len(row) == 4 else Z, row))


def spec_text():
    lines = ["// An HMM for the hmmlearn comparison: one hidden variable of 3 states, a sensor of 4.", "network {"]
    lines.append("  chance z {" + ", ".join(Z) + "}")
    lines.append("  sensor x {" + ", ".join(X) + "}")
    lines.append("")
    lines.append("  initial z { " + " ".join(f"{s} {p:g}" for s, p in zip(Z, START)) + " }")
    lines.append("  z | z[t-1] {")
    for s, row in zip(Z, TRANS):
        lines.append(f"    {s}: " + " ".join(f"{t} {p:g}" for t, p in zip(Z, row)))
    lines.append("  }")
    lines.append("  x | z {")
    for s, row in zip(Z, EMIT):
        lines.append(f"    {s}: " + " ".join(f"{t} {p:g}" for t, p in zip(X, row)))
    lines.append("  }")
    lines.append("}")
    return "\n".join(lines) + "\n"


def main():
    rng = np.random.default_rng(20261221)
    world = CategoricalHMM(n_components=3, n_features=4, init_params="")
    world.startprob_, world.transmat_, world.emissionprob_ = TRUE_START, TRUE_TRANS, TRUE_EMIT
    seqs = []
    for k in range(20):
        n = int(rng.integers(15, 60))
        obs, _ = world.sample(n, random_state=int(rng.integers(0, 2**31)))
        seqs.append(obs[:, 0])
    with open(os.path.join(HERE, "hmm.mission"), "w") as f:
        f.write(spec_text())
    with open(os.path.join(HERE, "data.csv"), "w") as f:
        f.write("t,x\n")
        for s in seqs:
            for t, o in enumerate(s):
                f.write(f"{t},{X[o]}\n")
    data = np.concatenate(seqs).reshape(-1, 1)
    lengths = [len(s) for s in seqs]
    model = CategoricalHMM(n_components=3, n_features=4, init_params="", params="ste", n_iter=1, tol=-np.inf)
    model.startprob_, model.transmat_, model.emissionprob_ = START.copy(), TRANS.copy(), EMIT.copy()
    history = []
    for _ in range(30):
        model.fit(data, lengths)
        history.append(float(model.monitor_.history[-1]))
    history.append(float(model.score(data, lengths)))
    fixture = {
        "note": "written by tests/reference/hmm/hmmlearn_fixture.py (hmmlearn CategoricalHMM)",
        "hmmlearn": __import__("hmmlearn").__version__,
        "history": history,
        "startprob": model.startprob_.tolist(),
        "transmat": model.transmat_.tolist(),
        "emissionprob": model.emissionprob_.tolist(),
    }
    with open(os.path.join(HERE, "hmmlearn.json"), "w") as f:
        json.dump(fixture, f, indent=1)
        f.write("\n")


if __name__ == "__main__":
    main()
