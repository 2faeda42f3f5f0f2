"""Time per obligation kind of `sortie check` on generated missions of about 10, 30 and 100
variables (a persistent health variable, a chain of hidden world variables each with a
sensor, a confirmed-failure health monitor), plus the shipped case study.

Run: cargo build --release && python3 bench/obligation_times.py
"""
import json
import random
import subprocess
import sys
import tempfile
import time

rng = random.Random(20261215)
SORTIE = "target/release/sortie"


def pair():
    p = rng.randint(5, 95)
    return p / 100, (100 - p) / 100


def mission(n_vars):
    h = max(1, (n_vars - 3) // 2)
    out = [f"mission wide_{n_vars} {{\n  slice 1 s\n  horizon 10\n}}\n",
           "platform p {\n  lut 53200\n  ff 106400\n  dsp 220\n  bram18 280\n  cpu_cores 2\n  clock 100 MHz\n  deadline 1000 ms\n}\n",
           'signal hm "HM"\n', "task t {\n  sw {\n    latency 10 ms\n  }\n}\n",
           'scenario S0 "on" {\n  run t\n  priority 3\n}\n', 'scenario S1 "look" {\n  run t\n  priority 2\n}\n',
           'scenario Su "land" {\n  run t\n  priority 1\n  emergency\n}\n', "network {\n  chance health {ok, failed}"]
    out += [f"  chance h{k} {{no, yes}}" for k in range(h)]
    out += [f"  sensor s{k} {{no, yes}} reads hm" for k in range(h)]
    out += ["  sensor alarm {off, on} reads hm", "  decision scenario {S0, S1, Su}",
            "  initial health { ok 0.999 failed 0.001 }",
            "  health | health[t-1] {\n    ok: ok 0.999 failed 0.001\n    failed: {failed 1}\n  }",
            "  alarm | health {\n    ok: {off 1}\n    failed: off 0.02 on 0.98\n  }"]
    for k in range(h):
        a, b = pair()
        if k == 0:
            out.append(f"  h0 {{ no {a} yes {b} }}")
        else:
            c, d = pair()
            out.append(f"  h{k} | h{k-1} {{\n    no: no {a} yes {b}\n    yes: no {c} yes {d}\n  }}")
        c, d = pair()
        out.append(f"  s{k} | h{k} {{\n    no: no 0.9 yes 0.1\n    yes: no {c} yes {d}\n  }}")
    out.append("  scenario | health, h0 {\n    failed, *: {Su 1}\n    ok, no: S0 0.8 S1 0.15 Su 0.05\n"
               "    ok, yes: S0 0.2 S1 0.75 Su 0.05\n  }")
    out.append("  failure alarm = on\n}\n")
    return "\n".join(out), 2 * h + 3


def times(path):
    start = time.perf_counter()
    res = subprocess.run([SORTIE, "check", path, "--format", "json"], capture_output=True, text=True)
    wall = time.perf_counter() - start
    obligations = json.loads(res.stdout)["obligations"]
    by_kind = {}
    for o in obligations:
        if "elapsed_ms" in o:
            k = o["kind"]
            by_kind.setdefault(k, [0.0, 0, set()])
            by_kind[k][0] += o["elapsed_ms"]
            by_kind[k][1] += 1
            by_kind[k][2].add(o["status"])
    return wall, by_kind


def main():
    specs = [("spec/uav_case_study.mission", "case study")]
    tmp = tempfile.mkdtemp()
    for n in (10, 30, 100):
        text, nv = mission(n)
        path = f"{tmp}/wide_{n}.mission"
        open(path, "w").write(text)
        specs.append((path, f"wide, {nv} DBN variables"))
    print("| spec | obligation | count | status | ms (sum) |")
    print("|---|---|---|---|---|")
    for path, label in specs:
        runs = [times(path) for _ in range(3)]
        wall = sorted(r[0] for r in runs)[1]
        by_kind = runs[1][1]
        for k, (ms, count, status) in sorted(by_kind.items()):
            print(f"| {label} | {k} | {count} | {'/'.join(sorted(status))} | {ms:.1f} |")
        print(f"| {label} | whole `check` (median of 3, wall) | | | {wall * 1e3:.0f} |")


if __name__ == "__main__":
    sys.exit(main())
