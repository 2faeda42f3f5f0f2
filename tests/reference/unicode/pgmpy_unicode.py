"""pgmpy's reading of the Unicode-named diagnosis fixture, as reference posteriors.

pgmpy's XDSLReader reads tests/interop/diagnosis_unicode.xdsl (node and state ids in
Chinese, Japanese, accented Latin, German and Cyrillic), and its exact VariableElimination
answers each case below; the marginals, keyed by the file's own ids and states, go to
tests/reference/unicode/diagnosis_unicode.json, which tests/interop_unicode.rs compares with
`sortie infer` on the XDSL and on the spec `sortie import` makes of it (1e-12).

Run from the repository root (creates bench/.venv with pgmpy on first use):
    python3 tests/reference/unicode/pgmpy_unicode.py
"""

import json
import os
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))
sys.path.insert(0, os.path.join(ROOT, "bench"))
import venv_setup  # noqa: E402

venv_setup.ensure(__file__, ["pgmpy==1.1.2"])

from pgmpy.inference import VariableElimination  # noqa: E402
from pgmpy.readwrite import XDSLReader  # noqa: E402

FIXTURE = os.path.join(ROOT, "tests", "interop", "diagnosis_unicode.xdsl")
OUT = os.path.join(ROOT, "tests", "reference", "unicode", "diagnosis_unicode.json")

CASES = [
    {},
    {"ポンプ圧力": "低い"},
    {"Störung_Anzeige": "an", "燃料残量": "十分"},
    {"датчик_давления": "отказ", "température": "élevée"},
    {"ポンプ圧力": "低い", "température": "normale", "燃料残量": "少ない"},
    {"датчик_давления": "низкое", "Störung_Anzeige": "aus"},
]


def main():
    model = XDSLReader(FIXTURE).get_model()
    ve = VariableElimination(model)
    cases = []
    for evidence in CASES:
        marginals = {}
        for v in sorted(model.nodes()):
            if v in evidence:
                states = model.get_cpds(v).state_names[v]
                marginals[v] = {s: 1.0 if s == evidence[v] else 0.0 for s in states}
                continue
            q = ve.query([v], evidence=evidence or None, show_progress=False)
            marginals[v] = {s: float(p) for s, p in zip(q.state_names[v], q.values)}
        cases.append({"evidence": evidence, "marginals": marginals})
    doc = {
        "source": "tests/interop/diagnosis_unicode.xdsl read by pgmpy 1.1.2 XDSLReader; VariableElimination",
        "cases": cases,
    }
    with open(OUT, "w", encoding="utf-8") as f:
        json.dump(doc, f, ensure_ascii=False, indent=1)
        f.write("\n")
    print(f"{OUT}: {len(cases)} cases")


if __name__ == "__main__":
    main()
