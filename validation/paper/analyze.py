#!/usr/bin/env python3
"""Measure the paper's claims (MODEL.md, last section) from campaign outputs.

Usage: analyze.py DIR_HORIZONTAL DIR_UPWARD DIR_DOWNWARD
Each DIR is a `cruiser scenario` output directory (summary.csv). Prints a
Markdown table of measured figures; nothing here is fitted or tuned.
"""
import csv, statistics as st, sys

def rows(d):
    with open(f"{d}/summary.csv") as f:
        return [{k: (v if k == "converged" else float(v)) for k, v in r.items()} for r in csv.DictReader(f)]

def ms(v):
    return (st.mean(v), st.stdev(v) if len(v) > 1 else 0.0)

scenes = dict(zip(["horizontal", "upward", "downward"], map(rows, sys.argv[1:4])))
out = []
for name, R in scenes.items():
    nmax = max(r["ejection"] for r in R)
    deltas = sorted({r["delta"] for r in R})
    configs = sorted({r["configuration"] for r in R})
    ph2 = [r for r in R if r["ejected"] > 0]
    frac_ii = sum(1 for r in ph2 if r["gained_ii"] >= max(r["gained_i"], r["gained_iii"])) / max(1, len(ph2))
    frac_fwd = sum(1 for r in R if r["step_displacement"] > 0) / len(R)
    frac_iii_back = sum(1 for r in ph2 if r["gained_iii"] < 0) / max(1, len(ph2))
    order_ok = all(r["phase_i_end"] <= r["phase_ii_end"] for r in R)
    out.append(f"### {name}: {len(configs)} configurations, N = 1..{int(nmax)}, {len(R)} ejections")
    out.append(f"- phase II gives the largest displacement gain in {frac_ii:.0%} of ejections with n > 0; phase III loses ground in {frac_iii_back:.0%}; phase I ends before phase II in every ejection: {order_ok}")
    out.append(f"- a single ejection moves the cruiser forward in {frac_fwd:.0%} of ejections")
    out.append("")
    out.append("| delta | D(N=%d) mean | spread (std over configs) | mean n per ejection | mean peak speed along e | D per ejected particle |" % nmax)
    out.append("|---|---|---|---|---|---|")
    for d in deltas:
        last = [r["displacement"] for r in R if r["delta"] == d and r["ejection"] == nmax]
        n = [r["ejected"] for r in R if r["delta"] == d]
        pk = [r["peak_velocity"] for r in R if r["delta"] == d]
        m, s = ms(last)
        eff = m / (sum(n) / len(configs)) if sum(n) else float("nan")
        out.append(f"| {d} | {m:.3f} | {s:.3f} | {st.mean(n):.2f} | {st.mean(pk):.4f} | {eff:.3f} |")
    means = [st.mean([r["displacement"] for r in R if r["delta"] == d and r["ejection"] == nmax]) for d in deltas]
    out.append("")
    out.append(f"- separation of the delta curves at N = {int(nmax)}: max - min of the means = {max(means) - min(means):.3f} d_s ({(max(means) - min(means)) / st.mean(means):.0%} of their mean)")
    out.append("")
print("\n".join(out))
