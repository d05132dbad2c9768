#!/usr/bin/env python3
"""Measure the paper's claims (MODEL.md, last section) from campaign outputs.

Usage: analyze.py DIR_HORIZONTAL DIR_UPWARD DIR_DOWNWARD
Each DIR is a `cruiser scenario` output directory (summary.csv, prepared/,
scenario.toml). Prints Markdown with the measured figures; nothing here is
fitted or tuned. A scene whose directory has no summary.csv is skipped.
"""
import csv, glob, math, os, re, statistics as st, sys

START = {"horizontal": (-0.2, 0.0), "upward": (0.0, -0.2), "downward": (0.0, 0.2)}

def rows(d):
    with open(f"{d}/summary.csv") as f:
        return [{k: (v if k == "converged" else float(v)) for k, v in r.items()} for r in csv.DictReader(f)]

def ms(v):
    return (st.mean(v), st.stdev(v) if len(v) > 1 else 0.0) if v else (float("nan"), float("nan"))

def settled_cruisers(d):
    """(configuration, x, y, box side) of the cruiser in each prepared state, or
    from `prepared/cruiser_after_settling.csv` (written by collect.sh)."""
    out = []
    summary = f"{d}/prepared/cruiser_after_settling.csv"
    if os.path.exists(summary):
        with open(summary) as f:
            return [(int(r["configuration"]), float(r["x"]), float(r["y"]), float(r["box_side"])) for r in csv.DictReader(f)]
    for p in sorted(glob.glob(f"{d}/prepared/config_*.csv")):
        m = re.search(r"config_(\d+)\.csv$", p)
        if not m:
            continue
        side = None
        with open(p) as f:
            for line in f:
                if line.startswith("# box_side"):
                    side = float(line.split("=")[1])
                elif line.startswith("cruiser"):
                    c = line.split(",")
                    out.append((int(m.group(1)), float(c[4]), float(c[5]), side))
                    break
    return out

def failures(d):
    fs = []
    for p in sorted(glob.glob(f"{d}/prepared/*.failed.txt")) + sorted(glob.glob(f"{d}/runs/*/failed.txt")):
        with open(p) as f:
            fs.append((os.path.relpath(p, d), f.read().strip()))
    return fs

def per_run(R, nmax):
    """{(configuration, delta): (D(nmax), total n, mean peak speed)} for every run
    that finished all nmax ejections. Ejections of one run are correlated, so
    errors below are taken over runs (configurations), not over ejections."""
    runs = {}
    for r in R:
        runs.setdefault((r["configuration"], r["delta"]), []).append(r)
    out = {}
    for k, rs in runs.items():
        rs.sort(key=lambda r: r["ejection"])
        if len(rs) == nmax and rs[-1]["ejection"] == nmax:
            out[k] = (rs[-1]["displacement"], sum(r["ejected"] for r in rs), st.mean(r["peak_velocity"] for r in rs))
    return out

def mse(v):
    """mean and standard error"""
    m, s = ms(v)
    return m, (s / math.sqrt(len(v)) if len(v) > 1 else float("nan"))

scenes = {}
out = []
for name, d in zip(["horizontal", "upward", "downward"], sys.argv[1:4]):
    if not os.path.exists(f"{d}/summary.csv"):
        out.append(f"### {name}: no results in {d}\n")
        continue
    R = rows(d)
    if not R:
        out.append(f"### {name}: no ejection rows in {d}\n")
        continue
    nmax = max(r["ejection"] for r in R)
    scenes[name] = (per_run(R, nmax), nmax)
    deltas = sorted({r["delta"] for r in R})
    configs = sorted({r["configuration"] for r in R})
    ph2 = [r for r in R if r["ejected"] > 0]
    frac_ii = sum(1 for r in ph2 if r["gained_ii"] >= max(r["gained_i"], r["gained_iii"])) / max(1, len(ph2))
    frac_fwd = sum(1 for r in R if r["step_displacement"] > 0) / len(R)
    frac_iii_back = sum(1 for r in ph2 if r["gained_iii"] < 0) / max(1, len(ph2))
    order_ok = all(r["phase_i_end"] <= r["phase_ii_end"] for r in R)
    nconv = sum(1 for r in R if r["converged"] != "true")
    out.append(f"### {name}: {len(configs)} configurations, N = 1..{int(nmax)}, {len(R)} ejections")
    out.append(f"- phase II gives the largest displacement gain in {frac_ii:.0%} of ejections with n > 0; phase III loses ground in {frac_iii_back:.0%}; phase I ends before phase II in every ejection: {order_ok}")
    out.append(f"- a single ejection moves the cruiser forward in {frac_fwd:.0%} of ejections; relaxations that hit the time limit: {nconv}")
    stalled = {}
    for r in R:
        if r["converged"] != "true":
            stalled.setdefault((int(r["configuration"]), r["delta"]), []).append(int(r["ejection"]))
    for (c, dl), ej in sorted(stalled.items()):
        last = [r["displacement"] for r in R if r["configuration"] == c and r["delta"] == dl and r["ejection"] == nmax]
        n0 = sum(1 for r in R if r["configuration"] == c and r["delta"] == dl and r["ejection"] >= min(ej) and r["ejected"] == 0)
        out.append(f"  - configuration {c}, delta {dl}: ejections {min(ej)}-{max(ej)} ({len(ej)} relaxations) hit the limit; n = 0 in {n0} of them; D({int(nmax)}) = " + (f"{last[0]:.2f}" if last else "not reached"))
    cr = settled_cruisers(d)
    if cr:
        sx, sy = START[name]
        sink = [sy * side - y for (_, _, y, side) in cr]
        gap = [y - (-0.5 * side) - 0.1 * side for (_, _, y, side) in cr]
        out.append(f"- the cruiser sank {st.mean(sink):.1f} d_s on average (range {min(sink):.1f}-{max(sink):.1f}) while the packing settled ({len(cr)} prepared configurations); its edge ended {min(gap):.1f}-{max(gap):.1f} d_s above the floor")
    fs = failures(d)
    if fs:
        out.append(f"- **{len(fs)} failed** preparations or runs:")
        for p, why in fs:
            out.append(f"  - `{p}`: {why.split(': ')[-2] if ': ' in why else why}")
    out.append("")
    out.append("| delta | runs | D(N=%d) mean | std over configs | std error | mean n per ejection | mean peak speed along e | D per ejected particle |" % nmax)
    out.append("|---|---|---|---|---|---|---|---|")
    means = {}
    for dl in deltas:
        last = [r["displacement"] for r in R if r["delta"] == dl and r["ejection"] == nmax]
        n = [r["ejected"] for r in R if r["delta"] == dl]
        pk = [r["peak_velocity"] for r in R if r["delta"] == dl]
        m, s = ms(last)
        se = s / math.sqrt(len(last)) if last else float("nan")
        means[dl] = (m, se)
        runs = len({r["configuration"] for r in R if r["delta"] == dl})
        eff = m / (sum(n) / runs) if sum(n) else float("nan")
        out.append(f"| {dl} | {len(last)} | {m:.3f} | {s:.3f} | {se:.3f} | {st.mean(n):.2f} | {st.mean(pk):.4f} | {eff:.3f} |")
    mv = [v[0] for v in means.values()]
    out.append("")
    out.append("| delta | mean gain in phase I | phase II | phase III | mean end of phase I (t) | end of phase II (t) | phase I ended by the contact rule |")
    out.append("|---|---|---|---|---|---|---|")
    for dl in deltas:
        sel = [r for r in R if r["delta"] == dl and r["ejected"] > 0]
        g = [st.mean(r[k] for r in sel) for k in ("gained_i", "gained_ii", "gained_iii")]
        t1, t2 = st.mean(r["phase_i_end"] for r in sel), st.mean(r["phase_ii_end"] for r in sel)
        # phase_i_end_contact equals the relaxation's end when the ejected grains never let go
        contact = sum(1 for r in sel if r["phase_i_end_contact"] < r["relax_time"] - 1e-6)
        out.append(f"| {dl} | {g[0]:+.3f} | {g[1]:+.3f} | {g[2]:+.3f} | {t1:.1f} | {t2:.1f} | {contact} of {len(sel)} |")
    out.append("")
    out.append(f"- separation of the delta curves at N = {int(nmax)}: max - min of the means = {max(mv) - min(mv):.3f} d_s ({(max(mv) - min(mv)) / st.mean(mv):.0%} of their mean)")
    if 0.5 in means and 3.5 in means:
        (a, sa), (b, sb) = means[0.5], means[3.5]
        z = (a - b) / math.hypot(sa, sb) if math.hypot(sa, sb) > 0 else float("nan")
        out.append(f"- D(N={int(nmax)}) for delta 0.5 minus delta 3.5: {a - b:+.3f} d_s, {z:+.1f} standard errors")
        # Every delta starts from the same prepared packing: the paired difference
        # removes the configuration-to-configuration spread.
        pr = scenes[name][0]
        paired = lambda skip: [pr[(c, 0.5)][0] - pr[(c, 3.5)][0] for c in configs if (c, 0.5) in pr and (c, 3.5) in pr and int(c) not in skip]
        pairs = paired(set())
        if len(pairs) > 1:
            m, se = mse(pairs)
            out.append(f"- paired over the {len(pairs)} configurations run at both: D(0.5) - D(3.5) = {m:+.3f} +- {se:.3f} d_s ({m / se:+.1f} standard errors); larger for delta 0.5 in {sum(1 for x in pairs if x > 0)} of {len(pairs)}")
            if stalled:
                # A run stuck at the time limit (n = 0, the cruiser stopped) is not a
                # measurement of the ejection strength: show the pairs without it.
                bad = {c for (c, _) in stalled}
                clean = paired(bad)
                if len(clean) > 1:
                    m, se = mse(clean)
                    out.append(f"- the same without the configurations with relaxations at the time limit ({len(clean)} left): {m:+.3f} +- {se:.3f} d_s ({m / se:+.1f} standard errors); larger for delta 0.5 in {sum(1 for x in clean if x > 0)} of {len(clean)}")
                for dl in deltas:
                    v = [r["displacement"] for r in R if r["delta"] == dl and r["ejection"] == nmax and int(r["configuration"]) not in bad]
                    if len(v) != len([r for r in R if r["delta"] == dl and r["ejection"] == nmax]):
                        m, se = mse(v)
                        out.append(f"- D(N={int(nmax)}) for delta {dl} without those configurations: {m:.3f} +- {se:.3f} ({len(v)} runs)")
    out.append("")

def row(pr, dl, i):
    return [v[i] for (c, d), v in pr.items() if d == dl]

if len(scenes) > 1:
    out.append("### Across scenes (errors are standard errors over configurations)")
    out.append("")
    out.append("| scene | delta | runs | D(20) | n per ejection | peak speed along e | D per ejected particle |")
    out.append("|---|---|---|---|---|---|---|")
    for name, (pr, nmax) in scenes.items():
        for dl in sorted({d for (_, d) in pr}):
            D, n, pk = mse(row(pr, dl, 0)), mse([x / nmax for x in row(pr, dl, 1)]), mse(row(pr, dl, 2))
            eff = mse([v[0] / v[1] for (c, d), v in pr.items() if d == dl and v[1] > 0])
            out.append(f"| {name} | {dl} | {len(row(pr, dl, 0))} | {D[0]:.2f} +- {D[1]:.2f} | {n[0]:.2f} +- {n[1]:.2f} | {pk[0]:.5f} +- {pk[1]:.5f} | {eff[0]:.4f} +- {eff[1]:.4f} |")
    out.append("")
    for name, (pr, nmax) in scenes.items():
        means = [mse(row(pr, dl, 0))[0] for dl in sorted({d for (_, d) in pr})]
        out.append(f"- {name}: spread of the delta curves at N = {int(nmax)}, max - min of the means: {max(means) - min(means):.3f} d_s ({(max(means) - min(means)) / st.mean(means):.0%} of their mean)")
    if "upward" in scenes and "downward" in scenes:
        for dl in sorted({d for (_, d) in scenes["upward"][0]}):
            up, dn = mse(row(scenes["upward"][0], dl, 2)), mse(row(scenes["downward"][0], dl, 2))
            z = (dn[0] - up[0]) / math.hypot(up[1], dn[1])
            out.append(f"- peak speed, delta {dl}: with gravity (downward) {dn[0]:.5f}, against it (upward) {up[0]:.5f}: ratio {dn[0] / up[0]:.3f}, difference {z:+.1f} standard errors")
    if "horizontal" in scenes:
        for name in ("upward", "downward"):
            if name not in scenes:
                continue
            for dl in sorted({d for (_, d) in scenes["horizontal"][0]}):
                e = lambda pr: mse([v[0] / v[1] for (c, d), v in pr.items() if d == dl and v[1] > 0])
                h, v = e(scenes["horizontal"][0]), e(scenes[name][0])
                out.append(f"- efficiency (D per ejected particle), delta {dl}: {name} {v[0]:.4f} against horizontal {h[0]:.4f}: ratio {v[0] / h[0]:.2f}, difference {(v[0] - h[0]) / math.hypot(h[1], v[1]):+.1f} standard errors")
    out.append("")
print("\n".join(out))
