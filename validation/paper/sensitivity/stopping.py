#!/usr/bin/env python3
"""Error against run time of cheaper stopping rules, at the ensemble level (issue 17).

Usage: stopping.py [--reference DIR] [--at N] [VARIANT_DIR ...]
       stopping.py --self-test   (a synthetic reference and variant, every figure known)
  default reference: validation/paper/full/horizontal (MODEL.md's committed campaign)
  default variants:  every stop_dt*/ and dt10/ directory next to this file

Every variant is the paper's horizontal campaign (10 configurations x delta 0.5, 2,
3.5 x N = 1..20) with one stopping rule changed. For each quantity the paper reports,
the error of the variant's ensemble mean against the reference's, in standard errors
of the reference campaign (its spread over configurations / sqrt(configurations)):
  D(N)       the displacement after N ejections, per delta, every N (worst N named)
  n(N)       the particles ejected at the N-th ejection, per delta, every N (worst N)
  mean n     the particles ejected per ejection, per delta
  paired     D(0.5) - D(3.5), D(0.5) - D(2), D(2) - D(3.5) at the last N
A rule is judged on D at the last N, mean n, the gains and the paired differences
(see `criterion`). For scale: two independent ensembles of the same size differ by
|N(0, 2)| standard errors, 1.13 on average; a rule whose runs decorrelate from the
reference's (the dynamics is chaotic) shows that much even if it is unbiased.
  gains      the phase gains I, II, III (mean over ejections), per delta
Each entry also gives the bias test: the variant minus the reference, paired over
configurations (the same packings), divided by its own standard error; a rule is
unbiased at this ensemble size if no |bias| is significant (for 18 quantities the
largest of 18 unbiased |z| is above 2.4 half the time).
The cost is the relaxation steps summed over the campaign (machine-independent; the
CPU time is proportional to it at fixed particle number), as a fraction of the
reference's. Prints Markdown; run with no arguments it also writes stopping.csv and
stopping_error.svg next to this file (the worst error of each rule against its cost,
and the Pareto front), with arguments it only prints.

--at N compares over the ejections 1..N only (the last N is then N), so runs that
stopped later (e.g. a cruiser reaching the box wall) count up to N.

Only runs that reached the last N in both the variant and the reference enter a
comparison; variants whose preparation differs from the reference (dt10 reads
Delta_t = 10 for the settling too) are marked "unpaired packings": their errors then
include the change of the packings, not the stopping rule's alone.
"""
import csv, glob, math, os, statistics as st, sys

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.abspath(os.path.join(HERE, "..", "..", ".."))


def load(d):
    with open(f"{d}/summary.csv") as f:
        R = [{k: (v if k == "converged" else float(v)) for k, v in r.items()} for r in csv.DictReader(f)]
    runs = {}
    for r in R:
        runs.setdefault((int(r["configuration"]), r["delta"]), {})[int(r["ejection"])] = r
    return runs


def truncate(runs, at):
    """the runs over their ejections 1..at (every run that reached at, and the
    shorter ones as they are, which `complete` then leaves out)"""
    return {k: {n: r for n, r in v.items() if n <= at} for k, v in runs.items()}


def mse(v):
    m = st.mean(v)
    return m, (st.stdev(v) / math.sqrt(len(v)) if len(v) > 1 else float("nan"))


def complete(runs, nmax):
    return {k: v for k, v in runs.items() if len(v) == nmax and all(n in v for n in range(1, nmax + 1))}


def errors(ref, var):
    """{quantity: (error in reference SE, detail)} over the runs complete in both"""
    nmax = max(max(v) for v in ref.values())
    R, V = complete(ref, nmax), complete(var, nmax)
    keys = sorted(set(R) & set(V))
    deltas = sorted({k[1] for k in keys})
    out = {}

    def cmp(name, fr, fv, ks):
        a = [fr(k) for k in ks]
        b = [fv(k) for k in ks]
        mr, ser = mse(a)
        mv, _ = mse(b)
        # The bias test: variant minus reference, paired over the same packings,
        # in its own standard error (chaos decorrelates the runs, so this SE is
        # about sqrt(2) times the reference's when they have decorrelated).
        md, sed = mse([y - x for x, y in zip(a, b)])
        out[name] = (abs(mv - mr) / ser if ser > 0 else float("nan"), mr, mv, ser, len(ks), md / sed if sed > 0 else float("nan"))

    for dl in deltas:
        ks = [k for k in keys if k[1] == dl]
        worst = None
        for n in range(1, nmax + 1):
            cmp("tmp", lambda k: R[k][n]["displacement"], lambda k: V[k][n]["displacement"], ks)
            if worst is None or out["tmp"][0] > worst[1][0]:
                worst = (n, out["tmp"])
        out[f"D(N) delta {dl} (worst N = {worst[0]})"] = worst[1]
        cmp(f"D({nmax}) delta {dl}", lambda k: R[k][nmax]["displacement"], lambda k: V[k][nmax]["displacement"], ks)
        worst = None
        for n in range(1, nmax + 1):
            cmp("tmp", lambda k: R[k][n]["ejected"], lambda k: V[k][n]["ejected"], ks)
            if worst is None or out["tmp"][0] > worst[1][0]:
                worst = (n, out["tmp"])
        out[f"n(N) delta {dl} (worst N = {worst[0]})"] = worst[1]
        cmp(f"mean n delta {dl}", lambda k: st.mean(r["ejected"] for r in R[k].values()), lambda k: st.mean(r["ejected"] for r in V[k].values()), ks)
        for g, lab in [("gained_i", "I"), ("gained_ii", "II"), ("gained_iii", "III")]:
            cmp(f"gain {lab} delta {dl}", lambda k: st.mean(r[g] for r in R[k].values()), lambda k: st.mean(r[g] for r in V[k].values()), ks)
    del out["tmp"]
    for lo, hi in [(0.5, 3.5), (0.5, 2.0), (2.0, 3.5)]:
        cs = sorted({k[0] for k in keys if (k[0], lo) in R and (k[0], hi) in R and (k[0], lo) in V and (k[0], hi) in V})
        if len(cs) < 2:
            continue
        cmp(
            f"paired D({lo}) - D({hi})",
            lambda c: R[(c, lo)][nmax]["displacement"] - R[(c, hi)][nmax]["displacement"],
            lambda c: V[(c, lo)][nmax]["displacement"] - V[(c, hi)][nmax]["displacement"],
            cs,
        )
    steps_r = sum(r["relax_steps"] for k in keys for r in R[k].values())
    steps_v = sum(r["relax_steps"] for k in keys for r in V[k].values())
    atlimit = sum(1 for k in keys for r in V[k].values() if r["converged"] != "true")
    return out, steps_v / steps_r, len(keys), atlimit


def criterion(q):
    """The quantities the preset's one-standard-error rule is judged on: the paper's
    headline numbers (D at the last N, mean n, phase gains, paired differences). The
    worst over the 20 values of N of D(N) or n(N) is printed too but not judged: it is
    a maximum over 20 noisy comparisons, above one standard error by chance alone."""
    return "worst N" not in q


def t_tail(x, df):
    """P(|t| > x) for Student's t with df degrees of freedom (Simpson's rule on
    the density from 0 to x; no scipy here)"""
    c = math.exp(math.lgamma((df + 1) / 2) - math.lgamma(df / 2)) / math.sqrt(df * math.pi)
    f = lambda t: c * (1 + t * t / df) ** (-(df + 1) / 2)
    m = 2000
    h = x / m
    inner = f(0) + f(x) + sum((4 if i % 2 else 2) * f(i * h) for i in range(1, m))
    return 1 - 2 * inner * h / 3


def chance_of_worst(x, k, df):
    """the chance that the largest of k independent unbiased paired |z| (each
    Student's t with df degrees of freedom) exceeds x: how surprising a worst
    bias of x is among k quantities"""
    return 1 - (1 - t_tail(x, df)) ** k


def worst(e):
    # A quantity with no spread (error nan) cannot be the worst.
    q = max((q for q in e if criterion(q) and e[q][0] == e[q][0]), key=lambda q: e[q][0])
    return e[q][0], q


def self_test():
    """compare a synthetic variant with a synthetic reference whose every figure is
    known by hand; exit 1 on a miss"""
    import tempfile
    head = "configuration,delta,ejection,ejected,displacement,relax_steps,converged,gained_i,gained_ii,gained_iii\n"
    # Configurations 0, 1, 2; two ejections; D at N = 2: reference 2, 4, 6 at delta
    # 0.5 (SE 2/sqrt(3)) and 1, 1, 1 at 3.5; the variant adds 0, 1, 2 at 0.5 (mean
    # +1: error 1 / (2/sqrt(3)) = sqrt(3)/2 reference SE; paired bias mean 1, SE
    # 1/sqrt(3): +sqrt(3)) and nothing at 3.5. Relaxations: 100 steps in the
    # reference, 25 in the variant (cost 0.25), the variant's last one at the limit.
    Dref = {0.5: [2, 4, 6], 3.5: [1, 1, 1]}
    add = {0.5: [0, 1, 2], 3.5: [0, 0, 0]}
    with tempfile.TemporaryDirectory() as t:
        for name, extra, steps in [("ref", False, 100), ("var", True, 25)]:
            os.makedirs(f"{t}/{name}")
            with open(f"{t}/{name}/summary.csv", "w") as f:
                f.write(head)
                for dl, Ds in Dref.items():
                    for c, d in enumerate(Ds):
                        d2 = d + (add[dl][c] if extra else 0)
                        for j in (1, 2):
                            conv = "false" if extra and (c, dl, j) == (2, 3.5, 2) else "true"
                            f.write(f"{c},{dl},{j},1,{d2 * j / 2},{steps},{conv},0.1,0.2,0.3\n")
        e, cost, nruns, atlimit = errors(load(f"{t}/ref"), load(f"{t}/var"))
        # Up to N = 1: D(1) at 0.5 is 1, 2, 3 (SE 1/sqrt(3)) against 1, 2.5, 4 (error
        # 0.5 sqrt(3)); the relaxation at the limit (ejection 2) is left out.
        e1, cost1, nruns1, atlimit1 = errors(truncate(load(f"{t}/ref"), 1), truncate(load(f"{t}/var"), 1))
    close = lambda x, y: abs(x - y) < 1e-12
    checks = [
        ("error in reference SE", close(e["D(2) delta 0.5"][0], math.sqrt(3) / 2)),
        ("means", close(e["D(2) delta 0.5"][1], 4.0) and close(e["D(2) delta 0.5"][2], 5.0)),
        ("paired bias", close(e["D(2) delta 0.5"][5], math.sqrt(3))),
        # Paired D(0.5) - D(3.5): reference 1, 3, 5, variant 1, 4, 7.
        ("paired difference", close(e["paired D(0.5) - D(3.5)"][0], math.sqrt(3) / 2) and close(e["paired D(0.5) - D(3.5)"][2], 4.0)),
        ("unchanged delta", close(e["D(2) delta 3.5"][2], 1.0)),
        ("cost", close(cost, 0.25)),
        ("runs, at the limit", nruns == 6 and atlimit == 1),
        ("worst criterion quantity", close(worst(e)[0], math.sqrt(3) / 2)),
        # Student's t with 1 degree of freedom is Cauchy: P(|t| > 1) = 1/2, so the
        # largest of two exceeds 1 with chance 3/4; large df tends to the normal's 5 % at 1.96.
        ("chance of the worst", abs(chance_of_worst(1.0, 2, 1) - 0.75) < 1e-6 and abs(t_tail(1.959964, 10000) - 0.05) < 1e-3),
        ("--at N", close(e1["D(1) delta 0.5"][0], 0.5 * math.sqrt(3)) and "D(2) delta 0.5" not in e1 and close(cost1, 0.25) and nruns1 == 6 and atlimit1 == 0),
    ]
    bad = [c for c, ok in checks if not ok]
    print("stopping.py self-test: " + ("all %d checks pass" % len(checks) if not bad else "FAILED: " + ", ".join(bad)))
    sys.exit(1 if bad else 0)


def main():
    args = sys.argv[1:]
    if args == ["--self-test"]:
        self_test()
    ref = os.path.join(ROOT, "validation/paper/full/horizontal")
    # stopping.csv (quoted by `cruiser validate`) and the figure are the default
    # comparison's; any other prints its table only.
    default = not args
    if args[:1] == ["--reference"]:
        ref, args = args[1], args[2:]
    at = None
    if args[:1] == ["--at"]:
        at, args = int(args[1]), args[2:]
    cut = (lambda runs: truncate(runs, at)) if at else (lambda runs: runs)
    dirs = args or sorted(os.path.dirname(p) for p in glob.glob(os.path.join(HERE, "*", "summary.csv")) if os.path.basename(os.path.dirname(p)).startswith(("stop_dt", "dt10")))
    R = cut(load(ref))
    res = []
    for d in dirs:
        name = os.path.basename(os.path.normpath(d))
        e, cost, nruns, atlimit = errors(R, cut(load(d)))
        res.append((name, e, cost, nruns, atlimit))
    names = list(res[0][1]) if res else []
    print("| quantity | reference mean (SE) | " + " | ".join(f"{n}{' (unpaired packings)' if n == 'dt10' else ''}" for n, *_ in res) + " |")
    print("|---|---|" + "---|" * len(res))
    for q in names:
        ref_m, ref_se = res[0][1][q][1], res[0][1][q][3]
        print(f"| {q} | {ref_m:.3f} ({ref_se:.3f}) | " + " | ".join(f"{r[1][q][2]:.3f}: {r[1][q][0]:.2f} SE (bias {r[1][q][5]:+.1f})" if q in r[1] else "-" for r in res) + " |")
    print("| worst error, criterion quantities | | " + " | ".join(f"**{worst(r[1])[0]:.2f} SE** ({worst(r[1])[1]})" for r in res) + " |")
    print("| worst bias, criterion quantities (own SE) | | " + " | ".join(f"**{max(abs(r[1][q][5]) for q in r[1] if criterion(q)):.2f}**" for r in res) + " |")
    # Paired over the configurations of a delta: t with (configurations - 1) degrees of freedom.
    print("| chance of a worst bias this large without any bias | | " + " | ".join(
        f"{chance_of_worst(max(abs(r[1][q][5]) for q in r[1] if criterion(q)), sum(1 for q in r[1] if criterion(q)), min(r[1][q][4] for q in r[1] if criterion(q)) - 1):.0%}" for r in res) + " |")
    print("| worst error, also every N of D(N), n(N) | | " + " | ".join(f"{max(v[0] for v in r[1].values()):.2f} SE" for r in res) + " |")
    print("| relaxation steps / reference | 1 | " + " | ".join(f"{r[2]:.3f}" for r in res) + " |")
    print("| runs compared; relaxations at the time limit | | " + " | ".join(f"{r[3]}; {r[4]}" for r in res) + " |")
    if not default:
        return
    # The summary `cruiser validate` quotes in REPORT.md (section 2, ensemble level).
    with open(os.path.join(HERE, "stopping.csv"), "w") as f:
        f.write("rule,relax_steps_fraction,worst_error_se,worst_error_quantity,worst_bias_se,runs,paired_packings\n")
        for name, e, cost, nruns, _ in res:
            we, wq = worst(e)
            wb = max(abs(e[q][5]) for q in e if criterion(q))
            f.write(f"{name},{cost:.4f},{we:.3f},{wq},{wb:.3f},{nruns},{'no' if name == 'dt10' else 'yes'}\n")
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return
    fig, ax = plt.subplots(figsize=(6.5, 4.2))
    pts = [(1.0, 0.0, "MODEL.md (Delta_t = 1000)")] + [(r[2], worst(r[1])[0], r[0]) for r in res]
    front = []
    for c, e, n in sorted(pts):
        if not front or e < front[-1][1]:
            front.append((c, e, n))
    for c, e, n in pts:
        ax.plot([c], [e], "o", color="C3" if n == "dt10" else "C0")
        ax.annotate(n, (c, e), textcoords="offset points", xytext=(5, 4), fontsize=8)
    for k, r in enumerate(res):
        wb = max(abs(r[1][q][5]) for q in r[1] if criterion(q))
        ax.plot([r[2]], [wb], "x", color="C1", label="worst bias (own SE)" if k == 0 else None)
    ax.step([p[0] for p in front], [p[1] for p in front], where="post", color="C2", lw=1, label="Pareto front")
    ax.axhline(1.0, color="k", lw=0.8, ls="--", label="one standard error")
    ax.set_xscale("log")
    ax.set_xlabel("relaxation steps / MODEL.md's (cost)")
    ax.set_ylabel("worst error: D(20), n, gains, paired (reference SE)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(os.path.join(HERE, "stopping_error.svg"))


main()
