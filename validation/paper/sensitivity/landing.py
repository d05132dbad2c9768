#!/usr/bin/env python3
"""A landing rule against the fixed one (issue 15, candidate 5): the two checks
SENSITIVITY.md quotes for the `arc` variant, from the committed energy budgets.

Usage: landing.py [VARIANT [REFERENCE]]     (default: arc against model)
       landing.py --self-test

1. At ejection 1 both rules shift the same grains of the same prepared packing, and
   `arc` keeps each grain's distance from the cruiser's centre, so the body energy
   stored (`shift_body`) must be the fixed rule's: prints, over the runs of both,
   how many agree bit for bit and the largest relative difference.
2. Grains that found no free landing (`landed_on_grains`, kept at the fixed landing):
   their number against the grains shifted, and in how many ejections, per delta.
"""
import csv, os, sys

HERE = os.path.dirname(os.path.abspath(__file__))


def energy(d):
    with open(os.path.join(d, "energy.csv")) as f:
        return list(csv.DictReader(f))


def first_ejection_body(var, ref):
    """(runs compared, equal bit for bit, largest relative difference)"""
    a = {(r["configuration"], r["delta"]): r["shift_body"] for r in var if r["ejection"] == "1"}
    b = {(r["configuration"], r["delta"]): r["shift_body"] for r in ref if r["ejection"] == "1"}
    keys = sorted(set(a) & set(b))
    same = sum(a[k] == b[k] for k in keys)
    worst = max((abs(float(a[k]) - float(b[k])) / max(abs(float(b[k])), 1e-300) for k in keys), default=float("nan"))
    return len(keys), same, worst


def landed(var):
    """{delta: (grains kept at the fixed landing, grains shifted, ejections with one, ejections)}"""
    out = {}
    for r in var:
        t = out.setdefault(float(r["delta"]), [0, 0, 0, 0])
        k = int(float(r["landed_on_grains"]))
        t[0] += k
        t[1] += int(float(r["ejected"]))
        t[2] += k > 0
        t[3] += 1
    return {d: tuple(v) for d, v in sorted(out.items())}


def report(var_dir, ref_dir):
    var, ref = energy(var_dir), energy(ref_dir)
    n, same, worst = first_ejection_body(var, ref)
    print(f"ejection 1, body energy stored: {same} of {n} runs bit for bit, largest relative difference {worst:.1e}")
    tot = [0, 0, 0, 0]
    for d, (k, m, e, E) in landed(var).items():
        print(f"delta {d}: {k} of {m} grains found no free landing, in {e} of {E} ejections")
        tot = [x + y for x, y in zip(tot, (k, m, e, E))]
    print(f"all deltas: {tot[0]} of {tot[1]} grains, in {tot[2]} of {tot[3]} ejections")


def self_test():
    import tempfile
    head = "configuration,delta,ejection,ejected,landed_on_grains,shift_body\n"
    with tempfile.TemporaryDirectory() as t:
        os.makedirs(f"{t}/v")
        os.makedirs(f"{t}/r")
        # Two runs; at ejection 1 run (0, 0.5) equal, run (1, 0.5) off by 1e-3 relative.
        # Ejection 2 differs freely (must be ignored). Landed: 2 of 3 + 0 of 1 grains.
        with open(f"{t}/v/energy.csv", "w") as f:
            f.write(head + "0,0.5,1,3,2,0.5\n1,0.5,1,1,0,1.001\n0,0.5,2,0,0,9\n")
        with open(f"{t}/r/energy.csv", "w") as f:
            f.write(head + "0,0.5,1,3,0,0.5\n1,0.5,1,1,0,1.0\n0,0.5,2,2,0,1\n")
        n, same, worst = first_ejection_body(energy(f"{t}/v"), energy(f"{t}/r"))
        lan = landed(energy(f"{t}/v"))
    checks = [
        ("runs compared", n == 2),
        ("bit for bit", same == 1),
        ("relative difference", abs(worst - 1e-3) < 1e-12),
        ("landed", lan == {0.5: (2, 4, 1, 3)}),
    ]
    bad = [c for c, ok in checks if not ok]
    print("landing.py self-test: " + ("all %d checks pass" % len(checks) if not bad else "FAILED: " + ", ".join(bad)))
    sys.exit(1 if bad else 0)


if __name__ == "__main__":
    a = sys.argv[1:]
    if a == ["--self-test"]:
        self_test()
    var = a[0] if a else "arc"
    ref = a[1] if len(a) > 1 else "model"
    report(os.path.join(HERE, var), os.path.join(HERE, ref))
