#!/usr/bin/env python3
"""The delta-ordering study (issue 15): every variant's figures side by side.

Usage: analyze.py [--scene upward|downward] [VARIANT_DIR ...]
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
    # Candidate 7, the FIRE jams: the paired difference over the configurations
    # whose FIRE converged and over those it left jammed (settled anyway).
    fire = fire_converged(d)
    res["fire"] = {}
    for label, want in (("converged", True), ("jammed", False)):
        v = [full[(c, lo)][0] - full[(c, hi)][0] for c in configs if fire.get(c) == want]
        res["fire"][label] = (*mse(v), len(v))
    B = budgets(d)
    res["budget"] = {}
    for dl in deltas:
        sel = [b for b in B if b["delta"] == dl and b["ejected"] > 0]
        if not sel:
            continue
        q = {}
        for key in ["shift_total", "shift_body", "shift_pair", "landed_on_grains", "partition", "dissipated_pair", "dissipated_notch", "dissipated_pair_i", "cruiser_work_positive", "cruiser_peak_kinetic", "residual"]:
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


def main():
    args = sys.argv[1:]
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
