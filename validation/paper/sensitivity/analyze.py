#!/usr/bin/env python3
"""The delta-ordering study (issue 15): every variant's figures side by side.

Usage: analyze.py [--scene upward|downward] [VARIANT_DIR ...]
       analyze.py --self-test   (a synthetic variant whose every figure is known)
(default: every directory next to this file that holds a summary.csv, except the
vertical scenes' upward_* / downward_* and the stopping-rule study's stop_dt*, plus
MODEL.md's committed campaign validation/paper/full/horizontal as `model (committed)`;
with --scene S: the variants S_* against validation/paper/full/S, and the figure
paired_difference_S.svg)

For each variant: D(N) at the last N per delta (mean and standard error over
configurations), the paired difference D(0.5) - D(3.5) over the configurations run
at both (with its standard error and in standard errors), mean n per ejection,
mean peak speed along e, and, where the runs wrote energy budgets, per delta the
shift energy, the energy the notch rule created, the dissipation and the thrust's
work per ejection, and the paired difference split by whether FIRE converged in the
configuration's preparation (candidate 7: do the FIRE jams matter?). Prints Markdown;
writes paired_difference.svg next to this file.
Nothing is fitted or tuned.
"""
import csv, glob, math, os, statistics as st, sys

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.abspath(os.path.join(HERE, "..", "..", ".."))
# The energy budget's columns averaged per delta (energy.csv).
BUDGET_KEYS = ["shift_total", "shift_body", "shift_pair", "landed_on_grains", "partition", "dissipated_pair", "dissipated_notch", "dissipated_pair_i", "cruiser_work_positive", "cruiser_peak_kinetic", "residual"]


def mse(v):
    """mean and standard error (nan for fewer than two values)"""
    if not v:
        return float("nan"), float("nan")
    m = st.mean(v)
    return m, (st.stdev(v) / math.sqrt(len(v)) if len(v) > 1 else float("nan"))


def rows(d):
    with open(f"{d}/summary.csv") as f:
        return [{k: (v if k == "converged" else float(v)) for k, v in r.items()} for r in csv.DictReader(f)]


def budgets(d):
    p = f"{d}/energy.csv"
    if not os.path.exists(p):
        return []
    with open(p) as f:
        return [{k: float(v) for k, v in r.items()} for r in csv.DictReader(f)]


def fire_converged(d):
    """{configuration: whether FIRE converged in its preparation} from prepared/*.report.csv"""
    out = {}
    for p in sorted(glob.glob(f"{d}/prepared/*.report.csv")):
        with open(p) as f:
            for r in csv.DictReader(f):
                out[float(r["configuration"])] = r["fire_converged"] == "true"
    return out


def per_run(R):
    """{(configuration, delta): (D at the run's last N, its N, mean n, mean peak speed)}"""
    runs = {}
    for r in R:
        runs.setdefault((r["configuration"], r["delta"]), []).append(r)
    out = {}
    for k, rs in runs.items():
        rs.sort(key=lambda r: r["ejection"])
        out[k] = (rs[-1]["displacement"], int(rs[-1]["ejection"]), st.mean(r["ejected"] for r in rs), st.mean(r["peak_velocity"] for r in rs))
    return out


def analyse(name, d):
    R = rows(d)
    pr = per_run(R)
    nmax = max(v[1] for v in pr.values())
    full = {k: v for k, v in pr.items() if v[1] == nmax}
    deltas = sorted({k[1] for k in full})
    res = {"name": name, "dir": d, "nmax": nmax, "deltas": deltas, "per_delta": {}, "stalled": sum(1 for r in R if r["converged"] != "true")}
    for dl in deltas:
        sel = [v for k, v in full.items() if k[1] == dl]
        res["per_delta"][dl] = {
            "runs": len(sel),
            "D": mse([v[0] for v in sel]),
            "n": mse([v[2] for v in sel]),
            "peak": mse([v[3] for v in sel]),
        }
    lo, hi = min(deltas), max(deltas)
    # A variant run at one delta has no paired difference (nan, 0 pairs).
    configs = [] if lo == hi else sorted({k[0] for k in full if (k[0], lo) in full and (k[0], hi) in full})
    diffs = [full[(c, lo)][0] - full[(c, hi)][0] for c in configs]
    m, se = mse(diffs)
    res["paired"] = (m, se, len(diffs), sum(1 for x in diffs if x > 0))
    # Per delta: how often the pocket was empty, the travel per ejection with n > 0
    # (over ejections) and D per ejected grain (over configurations); and the
    # paired differences between neighbouring deltas.
    for dl in deltas:
        rs = [r for r in R if r["delta"] == dl and (r["configuration"], dl) in full]
        nz = [r["step_displacement"] for r in rs if r["ejected"] > 0]
        per_c = {}
        for r in rs:
            per_c[r["configuration"]] = per_c.get(r["configuration"], 0) + r["ejected"]
        res["per_delta"][dl]["empty"] = sum(1 for r in rs if r["ejected"] == 0) / len(rs)
        res["per_delta"][dl]["travel_nz"] = mse(nz)
        res["per_delta"][dl]["D_per_n"] = mse([full[(c, dl)][0] / n for c, n in per_c.items() if n > 0])
    res["neighbours"] = []
    for a, b in zip(deltas, deltas[1:]):
        cs = [c for c in sorted({k[0] for k in full}) if (c, a) in full and (c, b) in full]
        res["neighbours"].append((a, b, *mse([full[(c, a)][0] - full[(c, b)][0] for c in cs])))
    # Candidate 7, the FIRE jams: the paired difference over the configurations
    # whose FIRE converged and over those it left jammed (settled anyway).
    fire = fire_converged(d)
    res["fire"] = {}
    for label, want in (("converged", True), ("jammed", False)):
        v = [x for c, x in zip(configs, diffs) if fire.get(c) == want]
        res["fire"][label] = (*mse(v), len(v))
    B = budgets(d)
    res["budget"] = {}
    for dl in deltas:
        sel = [b for b in B if b["delta"] == dl and b["ejected"] > 0]
        if not sel:
            continue
        q = {}
        for key in BUDGET_KEYS:
            per_c = {}
            for b in sel:
                per_c.setdefault(b["configuration"], []).append(b[key])
            q[key] = (st.mean(b[key] for b in sel), mse([st.mean(v) for v in per_c.values()])[1])
        # Landings as a fraction of the shifted grains.
        q["landed_fraction"] = (sum(b["landed_on_grains"] for b in sel) / sum(b["ejected"] for b in sel), float("nan"))
        res["budget"][dl] = q
    return res


def f(x, nd=2):
    return "nan" if x != x else f"{x:.{nd}f}"


def self_test():
    """analyse a synthetic variant whose every figure is known by hand; exit 1 on a miss"""
    import tempfile
    with tempfile.TemporaryDirectory() as t:
        os.makedirs(f"{t}/prepared")
        # Configurations 0, 1, 2 at delta 0.5 and 3.5, two ejections each. D after the
        # second: 3, 5, 4 at 0.5 and 1, 2, 4 at 3.5 (paired differences 2, 3, 0).
        # n = 2 then 0 at 0.5 (one empty pocket), 1 and 1 at 3.5; peak speed 0.1
        # and 0.3 at 0.5, 0.2 at 3.5. FIRE converged in configuration 1 only.
        D = {0.5: [3, 5, 4], 3.5: [1, 2, 4]}
        n = {0.5: (2, 0), 3.5: (1, 1)}
        peak = {0.5: (0.1, 0.3), 3.5: (0.2, 0.2)}
        with open(f"{t}/summary.csv", "w") as f, open(f"{t}/energy.csv", "w") as g:
            f.write("configuration,delta,ejection,ejected,displacement,step_displacement,peak_velocity,converged\n")
            g.write("configuration,delta,ejection,ejected," + ",".join(BUDGET_KEYS) + "\n")
            for dl, Ds in D.items():
                for c, d in enumerate(Ds):
                    for j in (1, 2):
                        f.write(f"{c},{dl},{j},{n[dl][j - 1]},{d * j / 2},{d / 2},{peak[dl][j - 1]},true\n")
                        # Shift energy (1 + c) j, one landing per ejection at 3.5.
                        vals = {k: 0.0 for k in BUDGET_KEYS}
                        vals["shift_total"] = (1.0 + c) * j
                        vals["landed_on_grains"] = 1.0 if dl == 3.5 else 0.0
                        g.write(f"{c},{dl},{j},{n[dl][j - 1]}," + ",".join(str(vals[k]) for k in BUDGET_KEYS) + "\n")
        for c in range(3):
            with open(f"{t}/prepared/config_{c:03}.report.csv", "w") as f:
                f.write(f"configuration,fire_converged\n{c},{'true' if c == 1 else 'false'}\n")
        r = analyse("synthetic", t)
    close = lambda x, y: abs(x - y) < 1e-12
    pd = r["per_delta"]
    checks = [
        ("last N", r["nmax"] == 2 and r["deltas"] == [0.5, 3.5]),
        ("D mean", close(pd[0.5]["D"][0], 4.0) and close(pd[3.5]["D"][0], 7 / 3)),
        ("D standard error", close(pd[0.5]["D"][1], 1 / math.sqrt(3))),
        # Differences 2, 3, 0: mean 5/3, sd sqrt(7/3), two of three positive.
        ("paired difference", close(r["paired"][0], 5 / 3) and close(r["paired"][1], math.sqrt(7 / 3) / math.sqrt(3)) and r["paired"][2:] == (3, 2)),
        ("n per ejection", close(pd[0.5]["n"][0], 1.0) and close(pd[3.5]["n"][0], 1.0)),
        ("peak speed", close(pd[0.5]["peak"][0], 0.2)),
        # FIRE: converged {1} -> difference 3; jammed {0, 2} -> 2, 0: mean 1, SE 1.
        ("FIRE split", close(r["fire"]["converged"][0], 3.0) and r["fire"]["converged"][2] == 1 and close(r["fire"]["jammed"][0], 1.0) and close(r["fire"]["jammed"][1], 1.0)),
        # Budget over ejections with n > 0: at 0.5 only the first of each run
        # (shift 1, 2, 3: mean 2, not 3); at 3.5 all six (mean 3), each with one
        # grain landed.
        ("budget mean", close(r["budget"][0.5]["shift_total"][0], 2.0) and close(r["budget"][3.5]["shift_total"][0], 3.0)),
        ("budget standard error", close(r["budget"][0.5]["shift_total"][1], 1 / math.sqrt(3))),
        # Empty pockets: half the ejections at 0.5. Travel with n > 0 at 0.5: the
        # first steps, 1.5, 2.5, 2 (mean 2). D per grain at 3.5: D / 2 = 0.5, 1, 2.
        ("pocket empty", close(pd[0.5]["empty"], 0.5) and close(pd[3.5]["empty"], 0.0)),
        ("travel with n > 0", close(pd[0.5]["travel_nz"][0], 2.0)),
        ("D per ejected grain", close(pd[3.5]["D_per_n"][0], 3.5 / 3) and close(pd[0.5]["D_per_n"][0], 2.0)),
        # Only two deltas: one neighbour pair, the paired difference itself.
        ("neighbours", len(r["neighbours"]) == 1 and close(r["neighbours"][0][2], 5 / 3)),
        ("landed fraction", close(r["budget"][3.5]["landed_fraction"][0], 1.0) and close(r["budget"][0.5]["landed_fraction"][0], 0.0)),
    ]
    bad = [c for c, ok in checks if not ok]
    print("analyze.py self-test: " + ("all %d checks pass" % len(checks) if not bad else "FAILED: " + ", ".join(bad)))
    sys.exit(1 if bad else 0)


def main():
    args = sys.argv[1:]
    if args == ["--self-test"]:
        self_test()
    scene = "horizontal"
    if args[:1] == ["--scene"]:
        if len(args) < 2 or args[1] not in ("upward", "downward"):
            sys.exit("--scene takes upward or downward")
        scene, args = args[1], args[2:]
    dirs = args
    named = []
    if not dirs:
        c = os.path.join(ROOT, f"validation/paper/full/{scene}")
        if os.path.exists(f"{c}/summary.csv"):
            named.append(("model (committed)", c))
        for p in sorted(glob.glob(os.path.join(HERE, "*", "summary.csv"))):
            name = os.path.basename(os.path.dirname(p))
            vertical = name.startswith(("upward", "downward"))
            if scene == "horizontal":
                # The vertical scenes and the stopping-rule study (stop_dt*,
                # stopping.py) are not rows of the horizontal table.
                if vertical or name.startswith("stop_dt"):
                    continue
            elif not name.startswith(scene + "_"):
                continue
            named.append((name, os.path.dirname(p)))
    else:
        named = [(os.path.basename(os.path.normpath(d)), d) for d in dirs]
    res = [analyse(n, d) for n, d in named]
    out = []
    out.append("| variant | runs | D(N) for delta 0.5 / 2 / 3.5 (+- SE) | paired D(0.5) - D(3.5) | in SE | larger for 0.5 in | n per ejection | peak speed along e | at time limit |")
    out.append("|---|---|---|---|---|---|---|---|---|")
    for r in res:
        pd = r["per_delta"]
        ds = r["deltas"]
        D = " / ".join(f"{f(pd[d]['D'][0])}" for d in ds) + " (+- " + " / ".join(f(pd[d]["D"][1]) for d in ds) + ")"
        m, se, n, pos = r["paired"]
        out.append(
            f"| {r['name']} | {pd[ds[0]]['runs']} x {len(ds)}, N = {r['nmax']} | {D} | {f(m, 3)} +- {f(se, 3)} | {f(m / se if se == se and se > 0 else float('nan'), 1)} | {pos} of {n} | "
            + " / ".join(f(pd[d]["n"][0]) for d in ds)
            + " | "
            + " / ".join(f(pd[d]["peak"][0], 4) for d in ds)
            + f" | {r['stalled']} |"
        )
    out.append("")
    out.append("Energy per ejection with n > 0 (eps; +- standard error over configurations):\n")
    out.append("| variant | delta | stored by the shift | of it: body / pair | grains landing on a grain | created by the notch rule | dissipated, pairs (phase I) | dissipated, notch | thrust work on the cruiser | cruiser peak KE | residual |")
    out.append("|---|---|---|---|---|---|---|---|---|---|---|")
    for r in res:
        for dl, q in sorted(r["budget"].items()):
            g = lambda k, nd=3: f"{f(q[k][0], nd)} +- {f(q[k][1], nd)}"
            out.append(
                f"| {r['name']} | {dl} | {g('shift_total')} | {f(q['shift_body'][0], 3)} / {f(q['shift_pair'][0], 3)} | {q['landed_fraction'][0]:.0%} | {g('partition')} | {f(q['dissipated_pair'][0], 3)} ({f(q['dissipated_pair_i'][0], 3)}) | {g('dissipated_notch')} | {g('cruiser_work_positive', 4)} | {f(q['cruiser_peak_kinetic'][0], 4)} | {q['residual'][0]:.1e} |"
            )
    out.append("")
    out.append("Per delta: pocket empty, travel per ejection with n > 0 (+- SE over ejections), D per ejected grain (+- SE over configurations); paired differences of neighbouring deltas at the last N:\n")
    out.append("| variant | pocket empty | travel per ejection with n > 0 | D per ejected grain | paired neighbours |")
    out.append("|---|---|---|---|---|")
    for r in res:
        pd, ds = r["per_delta"], r["deltas"]
        out.append(
            f"| {r['name']} | " + " / ".join(f"{pd[d]['empty']:.0%}" for d in ds)
            + " | " + " / ".join(f"{f(pd[d]['travel_nz'][0], 3)} +- {f(pd[d]['travel_nz'][1], 3)}" for d in ds)
            + " | " + " / ".join(f"{f(pd[d]['D_per_n'][0], 3)} +- {f(pd[d]['D_per_n'][1], 3)}" for d in ds)
            + " | " + "; ".join(f"D({a}) - D({b}) = {f(m, 2)} +- {f(se, 2)}" for a, b, m, se in r["neighbours"]) + " |"
        )
    out.append("")
    out.append("Candidate 7, the FIRE jams: paired D(0.5) - D(3.5) over the configurations whose FIRE converged and over those it left jammed (+- SE, configurations):\n")
    out.append("| variant | FIRE converged | FIRE jammed | jammed - converged | in SE |")
    out.append("|---|---|---|---|---|")
    for r in res:
        (mc, sc, nc), (mj, sj, nj) = r["fire"]["converged"], r["fire"]["jammed"]
        if nc + nj == 0:
            continue
        dd, ds = mj - mc, math.hypot(sj, sc)
        out.append(f"| {r['name']} | {f(mc, 3)} +- {f(sc, 3)} ({nc}) | {f(mj, 3)} +- {f(sj, 3)} ({nj}) | {f(dd, 3)} +- {f(ds, 3)} | {f(dd / ds if ds == ds and ds > 0 else float('nan'), 1)} |")
    print("\n".join(out))
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return
    fig, ax = plt.subplots(figsize=(7, 0.5 + 0.45 * len(res)))
    for k, r in enumerate(res):
        m, se, n, _ = r["paired"]
        ax.errorbar([m], [k], xerr=[[1.96 * se if se == se else 0]], fmt="o", color="C0" if m < 0 else "C3", capsize=4)
    ax.axvline(0, color="k", lw=0.8)
    ax.set_yticks(range(len(res)), [r["name"] for r in res])
    ax.set_xlabel("paired D(0.5) - D(3.5) at N = 20 (d_s), 95 % interval; paper: > 0")
    ax.invert_yaxis()
    fig.tight_layout()
    svg = "paired_difference.svg" if scene == "horizontal" else f"paired_difference_{scene}.svg"
    fig.savefig(os.path.join(HERE, svg))


main()
