#!/usr/bin/env python3
"""The optimal-indentation sweep (issue 16, part 3): efficiency per geometry.

Usage: analyze.py [DATA_DIR] [--out DIR] [--at N] [--deltas 0.5,2]
       analyze.py --self-test   (a synthetic sweep whose every figure is known)

DATA_DIR (default validation/geometry/data/horizontal) holds one directory per
geometry, as run_sweep.sh collects them (scenario.toml, summary.csv, energy.csv).
For each geometry and delta, over the configurations whose run reached the last
ejection N_max (the largest N of the sweep), with standard errors over those
configurations
(--at N: every measure after N ejections instead, for a sweep where some runs
stop early, e.g. a cruiser that travels to the box wall; runs that stopped before
N are left out and counted as `short`; --deltas: only those shifts, e.g. for a
geometry whose runs have more, as the paper-rule square's 0.5, 2, 3.5):

  D            displacement (X_C - X_C^0).e after N_max ejections, d_s
  D/N          D per ejection
  D/n          D per ejected particle (n summed over the N_max ejections)
  D/E          D per unit of stored shift energy (energy.csv `shift_total`
               summed over the ejections), d_s / eps
  empty        fraction of ejections whose pocket was empty (n = 0: a stalled
               ejection, the cruiser does not move on its own)
  n/N          mean ejected particles per ejection
  limit        relaxations that hit protocol.max_time (not converged)
  thrust_share the positive work the contacts do on the cruiser (energy.csv
               `cruiser_work_positive`) over the stored shift energy, both summed
               over the ejections: how much of the shift reaches the cruiser
  D/W          D over that thrust work, d_s / eps: how far a unit of it carries
               the cruiser (D/E = thrust_share x D/W, the mechanism's two factors)

and, against the paper's square (rect_w2_d2), the difference of each measure with
its standard error and the number of standard errors it stands for: paired over
the configurations both ran (configuration k draws the same random placement in
every geometry; the preparation then differs by the shape), and unpaired. Nothing
is fitted.

Writes DIR (default DATA_DIR/../analysis-<scene>): results.csv (one row per
geometry and delta), against_square.csv, and the figures
thrust_by_count.csv/svg/png (per number ejected, pooled:
the thrust share, the stored energy and the step), efficiency_vs_width.svg/png
(every measure against the mouth width, one curve per
family and depth, error bars one standard error), heatmap_D.svg/png (D per
family on the width x depth grid, per delta) and ranking.svg/png (every
geometry's paired difference in D to the square, in d_s with error bars), and
coast_by_count.csv (per delta and number ejected, every geometry pooled: the
peak speed, the step and the step over the squared peak speed), delta_ordering.csv (per geometry D at the strongest shift minus D at the
weakest, paired: the paper's claim that a stronger shift travels further),
push_alignment.csv (from the stress maps under DATA_DIR/stress*/, if any: how much
of the push on the cruiser just after the shift points ahead, beside what the
pocket's shape alone predicts) and shape_model_alignment.csv (that prediction for
every geometry at delta 0.5 and 2). Prints Markdown
tables for REPORT.md.
"""
import bisect, csv, functools, math, os, statistics as st, sys, tomllib

HERE = os.path.dirname(os.path.abspath(__file__))
SQUARE = "rect_w2_d2"
MEASURES = [
    ("D", "D after N ejections (d_s)"),
    ("D_per_ejection", "D per ejection (d_s)"),
    ("D_per_particle", "D per ejected particle (d_s)"),
    ("D_per_energy", "D per stored shift energy (d_s / eps)"),
    ("empty", "fraction of empty pockets"),
    ("n_per_ejection", "ejected particles per ejection"),
    ("thrust_share", "thrust work / stored energy"),
    ("D_per_thrust", "D per thrust work (d_s / eps)"),
]


def mse(v):
    """mean and standard error over the finite values of v (nan if fewer than two)"""
    v = [x for x in v if math.isfinite(x)]
    if not v:
        return float("nan"), float("nan"), 0
    m = st.mean(v)
    return m, (st.stdev(v) / math.sqrt(len(v)) if len(v) > 1 else float("nan")), len(v)


DELTAS = None  # --deltas: the shifts analysed (None: every one in the data)


def read_csv(p):
    """the rows of a CSV file ([] if there is none), each file parsed once
    (summary.csv and energy.csv serve several tables), rows of a delta outside
    DELTAS left out; rows are shared, not to be modified"""
    if not os.path.exists(p):
        return []
    s = os.stat(p)
    rows = _read_csv(p, s.st_mtime_ns, s.st_size)
    if DELTAS is None or not rows or "delta" not in rows[0]:
        return rows
    return [r for r in rows if float(r["delta"]) in DELTAS]


@functools.lru_cache(maxsize=None)  # keyed by the file's path, time and size
def _read_csv(p, mtime, size):
    with open(p) as f:
        return list(csv.DictReader(f))


def geometry_of(d):
    """(family, width, depth, extra, R) from a collected scenario.toml"""
    with open(os.path.join(d, "scenario.toml"), "rb") as f:
        sc = tomllib.load(f)
    cr = sc.get("cruiser", {})
    pk = sc.get("packing", {})
    ns, nl = pk.get("n_small", 2048), pk.get("n_large", 2048)
    ds, dl = pk.get("d_small", 1.0), pk.get("d_large", 1.4)
    phi = pk.get("packing_fraction", 0.833)
    side = math.sqrt(math.pi / 4 * (ns * ds**2 + nl * dl**2) / phi)
    r = cr.get("radius_fraction", 0.1) * side
    extra = cr.get("notch_bottom_width", cr.get("notch_arc_segments", ""))
    return cr.get("notch_shape", "rectangle"), cr.get("notch_width", 2.0), cr.get("notch_depth", 2.0), extra, r


def pocket_vertices(family, w, dp, extra, r):
    """the indentation's walls as the engine builds them (src/model/indentation.rs):
    vertices (u, x) from the -x mouth corner to the +x one, u along the heading
    from the cruiser's centre, in d_s; the rounded pocket is the polyline of
    `extra` (default 16) walls on the half ellipse, as the cruiser has it. The one
    definition of each shape here: its area and the shape model use it."""
    hw, u1, u0 = w / 2, math.sqrt(r * r - w * w / 4), r - dp
    if family == "rectangle":
        return [(u1, -hw), (u0, -hw), (u0, hw), (u1, hw)]
    if family == "v":
        return [(u1, -hw), (u0, 0.0), (u1, hw)]
    if family == "trapezoid":
        hb = float(extra) / 2
        return [(u1, -hw), (u0, -hb), (u0, hb), (u1, hw)]
    if family == "rounded":
        n, a = int(extra or 16), u1 - u0
        return [(u1 - a * math.sin(math.pi * k / n), -hw * math.cos(math.pi * k / n)) for k in range(n + 1)]
    raise ValueError("unknown indentation family %r" % family)


def pocket_area(family, w, dp, extra, r):
    """area of the indentation closed by its mouth chord, d_s^2 (shoelace)"""
    v = pocket_vertices(family, w, dp, extra, r)
    return abs(sum(a[0] * b[1] - b[0] * a[1] for a, b in zip(v, v[1:] + v[:1]))) / 2


def crossings(v, u):
    """the sorted x where the line at u crosses the polygon v closed by its mouth
    chord: a point (u, x) is inside when an odd number of them lie below x"""
    out = []
    for (ua, xa), (ub, xb) in zip(v, v[1:] + v[:1]):
        if (ua > u) != (ub > u):
            out.append(xa + (u - ua) * (xb - xa) / (ub - ua))
    return sorted(out)


@functools.lru_cache(maxsize=None)  # pure; push_alignment and the per-geometry table ask for the same points
def geometric_alignment(family, w, dp, extra, r, delta, grain_radius=0.6, n=300):
    """the alignment the pocket's shape alone predicts for the push just after the
    shift: grain centres spread evenly over the pocket (the indentation up to the
    rim), each moved by -(R + delta) along the heading as the protocol's shift
    does, each pushing the cruiser along the line from its centre with a force
    proportional to its overlap with the body (R + a - distance, a the mean grain
    radius); the ratio of the summed forward push to the summed magnitudes.
    Leaves out the grains' contacts with each other and the packing's load on
    the body, so it is a model of the ordering, not of the measured values.
    Returns (alignment, area of the points used), the area to check the shape."""
    um = math.sqrt(r * r - w * w / 4)  # the mouth chord
    walls = pocket_vertices(family, w, dp, extra, r)
    du, dw = dp / n, w / n
    push = total = area = 0.0
    for i in range(n):
        u = r - dp + (i + 0.5) * du
        cut = crossings(walls, u)
        for j in range(n):
            x = -w / 2 + (j + 0.5) * dw
            if u * u + x * x > r * r or (u < um and bisect.bisect(cut, x) % 2 == 0):
                continue
            area += du * dw
            us = u - (r + delta)
            d = math.hypot(us, x)
            ov = r + grain_radius - d
            if ov > 0:
                push += ov * (-us) / d
                total += ov
    return (push / total if total > 0 else float("nan")), area


def per_configuration(d, at=None):
    """{delta: {configuration: measures}} for the runs that reached N (`at`, or
    N_max, the largest ejection in the data), over their ejections 1..N; N; and
    {delta: runs that stopped before N} (a failure such as the cruiser reaching
    the box wall: leaving them out biases D low, so they are counted)"""
    rows = read_csv(os.path.join(d, "summary.csv"))
    erows = read_csv(os.path.join(d, "energy.csv"))
    energy = {(r["configuration"], r["delta"], r["ejection"]): float(r["shift_total"]) for r in erows}
    thrust = {(r["configuration"], r["delta"], r["ejection"]): float(r.get("cruiser_work_positive", "nan")) for r in erows}
    runs = {}
    for r in rows:
        runs.setdefault((int(r["configuration"]), float(r["delta"])), []).append(r)
    n_max = at or max((int(r["ejection"]) for r in rows), default=0)
    out, short = {}, {}
    for (k, delta), rs in runs.items():
        rs = sorted((r for r in rs if int(r["ejection"]) <= n_max), key=lambda r: int(r["ejection"]))
        if not rs or int(rs[-1]["ejection"]) != n_max:
            short[delta] = short.get(delta, 0) + 1
            continue
        D = float(rs[-1]["displacement"])
        n = sum(int(r["ejected"]) for r in rs)
        e = [energy.get((r["configuration"], r["delta"], r["ejection"]), float("nan")) for r in rs]
        E = sum(e)
        W = sum(thrust.get((r["configuration"], r["delta"], r["ejection"]), float("nan")) for r in rs)
        out.setdefault(delta, {})[k] = {
            "D": D,
            "D_per_ejection": D / n_max,
            "D_per_particle": D / n if n > 0 else float("nan"),
            "D_per_energy": D / E if E > 0 else float("nan"),
            "empty": sum(int(r["ejected"]) == 0 for r in rs) / len(rs),
            "n_per_ejection": n / len(rs),
            "limit": sum(r["converged"] != "true" for r in rs),
            "thrust_share": W / E if E > 0 else float("nan"),
            "D_per_thrust": D / W if W > 0 else float("nan"),
        }
    return out, n_max, short


def analyse(data, at=None):
    geoms = {}
    for name in sorted(os.listdir(data)):
        d = os.path.join(data, name)
        if not os.path.exists(os.path.join(d, "summary.csv")):
            continue
        fam, w, dp, extra, r = geometry_of(d)
        per, n_max, short = per_configuration(d, at)
        geoms[name] = {"family": fam, "width": w, "depth": dp, "extra": extra, "R": r, "area": pocket_area(fam, w, dp, extra, r), "per": per, "n_max": n_max, "short": short}
    if not geoms:
        sys.exit(f"{data}: no geometry with a summary.csv")
    n_max = max(g["n_max"] for g in geoms.values())
    results, against = [], []
    for name, g in geoms.items():
        for delta, per in sorted(g["per"].items()):
            row = {"geometry": name, "family": g["family"], "width": g["width"], "depth": g["depth"], "extra": g["extra"], "area": g["area"], "delta": delta, "n_max": g["n_max"], "configurations": len(per), "short": g["short"].get(delta, 0), "limit": sum(p["limit"] for p in per.values())}
            for m, _ in MEASURES:
                row[m], row[m + "_se"], _ = mse([p[m] for p in per.values()])
            results.append(row)
            sq = geoms.get(SQUARE, {}).get("per", {}).get(delta)
            if sq is None or name == SQUARE:
                continue
            for m, _ in MEASURES:
                common = sorted(set(per) & set(sq))
                diff = [per[k][m] - sq[k][m] for k in common]
                pm, pse, pn = mse(diff)
                a, ase, _ = mse([p[m] for p in per.values()])
                b, bse, _ = mse([p[m] for p in sq.values()])
                use = math.hypot(ase, bse)
                against.append({"geometry": name, "delta": delta, "measure": m, "difference": pm, "paired_se": pse, "paired_z": pm / pse if pse > 0 else float("nan"), "pairs": pn, "unpaired_difference": a - b, "unpaired_se": use, "unpaired_z": (a - b) / use if use > 0 else float("nan")})
    return geoms, results, against, n_max


def thrust_by_count(data, at=None):
    """per geometry, delta and number ejected n >= 1, over the ejections 1..`at`
    (all if None): the pooled thrust share (sum of cruiser_work_positive over sum
    of shift_total), the number of ejections and the mean stored energy per
    ejection (energy.csv), and the mean step (the displacement that ejection
    made, summary.csv `step_displacement`) with its standard error over those
    ejections. If the steps of all geometries agree at a given n, the shape acts
    only through how many grains it shifts at once."""
    out = []
    for name in sorted(os.listdir(data)):
        rows = read_csv(os.path.join(data, name, "energy.csv"))
        acc = {}
        for r in rows:
            n = int(r.get("ejected", 0))
            if n < 1 or "cruiser_work_positive" not in r or (at and int(r["ejection"]) > at):
                continue
            a = acc.setdefault((float(r["delta"]), n), [0.0, 0.0, 0])
            a[0] += float(r["cruiser_work_positive"])
            a[1] += float(r["shift_total"])
            a[2] += 1
        steps = {}
        for r in read_csv(os.path.join(data, name, "summary.csv")):
            if int(r["ejected"]) >= 1 and not (at and int(r["ejection"]) > at):
                steps.setdefault((float(r["delta"]), int(r["ejected"])), []).append(float(r["step_displacement"]))
        for (delta, n), (w, e, c) in sorted(acc.items()):
            sm, sse, _ = mse(steps.get((delta, n), []))
            out.append({"geometry": name, "delta": delta, "ejected": n, "ejections": c, "thrust_share": w / e if e > 0 else float("nan"), "energy_per_ejection": e / c, "step": sm, "step_se": sse})
    return out


def push_alignment(data):
    """per stress-map set (data/stress*/<geometry>/, written by stress_pair.sh) the
    push on the cruiser just after the shift (surface_load.csv, boundary
    after_shift, averaged over the maps' ejections): its component along the
    heading F_e, the sum over the 10-degree arc bins of the bins' force magnitudes,
    and their ratio, the alignment (1: every bin pushes straight ahead; the
    sideways rest cancels left against right and is lost to the thrust). Summing
    bin vectors before the magnitudes makes this an upper bound of the per-contact
    ratio. Also the mean count ejected (SUMMARY.txt), the delta (0.5, or the one
    a -d<delta> suffix of the maps' directory names) and, where the geometry's
    runs are in DATA too, the alignment its shape alone predicts
    (geometric_alignment)."""
    out = []
    for sub in sorted(x for x in os.listdir(data) if x.startswith("stress")):
        root = os.path.join(data, sub)
        for name in sorted(os.listdir(root)):
            rows = [r for r in read_csv(os.path.join(root, name, "surface_load.csv")) if r["boundary"] == "after_shift"]
            if not rows:
                continue
            fe = sum(float(r["force_u"]) for r in rows)
            mag = sum(math.hypot(float(r["force_u"]), float(r["force_w"])) for r in rows)
            ejected = float("nan")
            try:
                for line in open(os.path.join(root, name, "SUMMARY.txt")):
                    if "mean particles ejected" in line:
                        ejected = float(line.split("mean particles ejected")[1].split()[0])
                        break
            except FileNotFoundError:
                pass
            delta = float(sub.rsplit("-d", 1)[1]) if "-d" in sub else 0.5
            predicted = float("nan")
            if os.path.exists(os.path.join(data, name, "scenario.toml")):
                predicted, _ = geometric_alignment(*geometry_of(os.path.join(data, name)), delta, n=200)
            out.append({"maps": sub, "geometry": name, "delta": delta, "ejected": ejected, "force_e": fe, "force_sum": mag, "alignment": fe / mag if mag > 0 else float("nan"), "shape_model": predicted})
    return out


def coast_by_count(data, at=None):
    """per delta and number ejected n >= 1, every geometry's ejections 1..`at`
    pooled (summary.csv): the mean peak speed of the cruiser after the shift
    (`peak_velocity`) and the mean step, with standard errors, and the step over
    the squared mean peak speed. A peak speed proportional to n says each grain
    gives the cruiser the same impulse; a step proportional to the squared speed
    says it coasts against a resistance that does not grow with its speed (a
    viscous drag would make the step proportional to the speed)."""
    acc = {}
    for name in sorted(os.listdir(data)):
        for r in read_csv(os.path.join(data, name, "summary.csv")):
            n = int(r["ejected"])
            if n < 1 or "peak_velocity" not in r or (at and int(r["ejection"]) > at):
                continue
            a = acc.setdefault((float(r["delta"]), n), ([], []))
            a[0].append(float(r["peak_velocity"]))
            a[1].append(float(r["step_displacement"]))
    out = []
    for (delta, n), (v, st_) in sorted(acc.items()):
        vm, vse, c = mse(v)
        sm, sse, _ = mse(st_)
        out.append({"delta": delta, "ejected": n, "ejections": c, "peak_velocity": vm, "peak_velocity_se": vse, "step": sm, "step_se": sse, "step_over_peak2": sm / vm**2 if vm > 0 else float("nan")})
    return out


def write(path, rows):
    if not rows:
        return
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)


def fmt(m, se, digits=3):
    if not math.isfinite(m):
        return "-"
    return f"{m:.{digits}f} ± {se:.{digits}f}" if math.isfinite(se) else f"{m:.{digits}f}"


def runner_up(geoms, delta, measure="D"):
    """the best and second-best geometry by the mean of `measure` (D, or e.g.
    D_per_energy, the paper's "propelling efficiency") at delta, and their paired
    difference in it"""
    ranked = []
    for name, g in geoms.items():
        per = g["per"].get(delta, {})
        m, _, n = mse([p[measure] for p in per.values()])
        if n > 0 and math.isfinite(m):
            ranked.append((m, name))
    if len(ranked) < 2:
        return None
    ranked.sort(reverse=True)
    a, b = geoms[ranked[0][1]]["per"][delta], geoms[ranked[1][1]]["per"][delta]
    common = sorted(set(a) & set(b))
    pm, pse, pn = mse([a[k][measure] - b[k][measure] for k in common])
    return {"measure": measure, "best": ranked[0][1], "second": ranked[1][1], "difference": pm, "paired_se": pse, "paired_z": pm / pse if pse > 0 else float("nan"), "pairs": pn}


def delta_ordering(geoms):
    """per geometry, the paper's ordering: D at the strongest shift (the smallest
    delta) minus D at the weakest, paired over the configurations that reached N
    at both (positive: the stronger shift travels further, as the paper claims)"""
    out = []
    for name in sorted(geoms):
        per = geoms[name]["per"]
        if len(per) < 2:
            continue
        lo, hi = min(per), max(per)
        common = sorted(set(per[lo]) & set(per[hi]))
        m, se, n = mse([per[lo][k]["D"] - per[hi][k]["D"] for k in common])
        out.append({"geometry": name, "strong": lo, "weak": hi, "difference": m, "paired_se": se, "paired_z": m / se if se > 0 else float("nan"), "pairs": n})
    return out


def markdown(geoms, results, against, n_max):
    print(f"## Efficiency per geometry (N = {n_max}; mean ± standard error over the configurations that reached N; (short): runs that stopped before N, left out)\n")
    for delta in sorted({r["delta"] for r in results}):
        print(f"### delta = {delta}\n")
        print("| geometry | area | configs (short) | D | D/N | D/n | D/E | empty | n/N | W/E | D/W | limit |")
        print("|---|---|---|---|---|---|---|---|---|---|---|---|")
        for r in sorted((r for r in results if r["delta"] == delta), key=lambda r: -r["D"] if math.isfinite(r["D"]) else 0):
            sh = f" ({r['short']})" if r["short"] else ""
            print(f"| {r['geometry']} | {r['area']:.2f} | {r['configurations']}{sh} | {fmt(r['D'], r['D_se'])} | {fmt(r['D_per_ejection'], r['D_per_ejection_se'], 4)} | {fmt(r['D_per_particle'], r['D_per_particle_se'], 4)} | {fmt(r['D_per_energy'], r['D_per_energy_se'], 4)} | {fmt(r['empty'], r['empty_se'], 2)} | {fmt(r['n_per_ejection'], r['n_per_ejection_se'], 2)} | {fmt(r['thrust_share'], r['thrust_share_se'], 4)} | {fmt(r['D_per_thrust'], r['D_per_thrust_se'], 3)} | {r['limit']} |")
        print()
        rows = [a for a in against if a["delta"] == delta and a["measure"] == "D"]
        if rows:
            best = max(rows, key=lambda a: a["difference"] if math.isfinite(a["difference"]) else -1e300)
            worst = min(rows, key=lambda a: a["difference"] if math.isfinite(a["difference"]) else 1e300)
            # When every geometry beats the square, the square is the worst (said
            # below), not the least good of the others.
            for label, a in [("best", best)] + ([("worst", worst)] if worst["difference"] <= 0 else []):
                rough = " (rough: fewer than 5 configurations)" if a["pairs"] < 5 else ""
                print(f"- {label} against the square at delta = {delta}: {a['geometry']}, D differs by {fmt(a['difference'], a['paired_se'])} d_s, {a['paired_z']:.1f} paired standard errors over {a['pairs']} configurations ({a['unpaired_z']:.1f} unpaired){rough}")
            if worst["difference"] > 0:
                print(f"- every geometry measured at delta = {delta} travels further than the square: the square is the worst")
            ru = runner_up(geoms, delta)
            if ru:
                print(f"- best against the runner-up at delta = {delta}: {ru['best']} - {ru['second']}, D differs by {fmt(ru['difference'], ru['paired_se'])} d_s, {ru['paired_z']:.1f} paired standard errors over {ru['pairs']} configurations")
            ru = runner_up(geoms, delta, "D_per_energy")
            if ru:
                print(f"- best against the runner-up in D per stored energy at delta = {delta}: {ru['best']} - {ru['second']}, D/E differs by {fmt(ru['difference'], ru['paired_se'], 5)} d_s/eps, {ru['paired_z']:.1f} paired standard errors over {ru['pairs']} configurations")
            print()


def save(fig, out, name):
    """write fig as NAME.svg and NAME.png; the SVG without its date and with fixed
    ids (svg.hashsalt, set where matplotlib is imported), so a rerun on the same
    data rewrites the same bytes"""
    for ext in ("svg", "png"):
        fig.savefig(os.path.join(out, f"{name}.{ext}"), dpi=110, metadata={"Date": None} if ext == "svg" else None)


def figures(geoms, results, against, out):
    try:
        import matplotlib
        matplotlib.use("Agg")
        matplotlib.rcParams["svg.hashsalt"] = "cruiser"  # stable ids: a rerun on the same data rewrites the same SVG
        import matplotlib.pyplot as plt
    except ImportError:
        print("(matplotlib missing: no figures)")
        return
    deltas = sorted({r["delta"] for r in results})
    colours = {"rectangle": "tab:blue", "v": "tab:orange", "rounded": "tab:green", "trapezoid": "tab:red", "polygon": "tab:purple"}
    styles = ["-", "--", ":", "-."]
    depths = sorted({r["depth"] for r in results})
    fig, axes = plt.subplots(len(MEASURES), len(deltas), figsize=(5.2 * len(deltas), 2.6 * len(MEASURES)), squeeze=False)
    for j, delta in enumerate(deltas):
        for i, (m, label) in enumerate(MEASURES):
            ax = axes[i][j]
            for fam in colours:
                for k, dp in enumerate(depths):
                    rs = sorted((r for r in results if r["delta"] == delta and r["family"] == fam and r["depth"] == dp), key=lambda r: r["width"])
                    rs = [r for r in rs if fam != "trapezoid"]  # two points, drawn as markers below
                    if rs:
                        ax.errorbar([r["width"] for r in rs], [r[m] for r in rs], yerr=[r[m + "_se"] if math.isfinite(r[m + "_se"]) else 0 for r in rs], color=colours[fam], ls=styles[k % 4], marker="o", ms=3, capsize=2, label=f"{fam}, depth {dp:g}")
            for r in results:
                if r["delta"] == delta and r["family"] == "trapezoid":
                    ax.errorbar([r["width"]], [r[m]], yerr=[r[m + "_se"] if math.isfinite(r[m + "_se"]) else 0], color=colours["trapezoid"], marker="s", ms=4, capsize=2, label=f"trapezoid {r['geometry']}")
            for r in results:
                if r["delta"] == delta and r["geometry"] == SQUARE:
                    ax.axhline(r[m], color="k", lw=0.6, ls=":")
            ax.set_xlabel("mouth width (d_s)")
            ax.set_ylabel(label, fontsize=8)
            if i == 0:
                ax.set_title(f"delta = {delta:g} (dotted: the paper's square)")
    handles, labels = axes[0][0].get_legend_handles_labels()
    uniq = dict(zip(labels, handles))
    fig.legend(uniq.values(), uniq.keys(), loc="lower center", ncol=4, fontsize=7)
    fig.tight_layout(rect=(0, 0.06, 1, 1))
    save(fig, out, "efficiency_vs_width")
    plt.close(fig)

    fams = [f for f in ("rectangle", "v", "rounded") if any(r["family"] == f for r in results)]
    if fams:
        fig, axes = plt.subplots(len(deltas), len(fams), figsize=(4.2 * len(fams), 3.4 * len(deltas)), squeeze=False)
        for i, delta in enumerate(deltas):
            for j, fam in enumerate(fams):
                ax = axes[i][j]
                rs = [r for r in results if r["delta"] == delta and r["family"] == fam]
                ws = sorted({r["width"] for r in rs})
                ds = sorted({r["depth"] for r in rs})
                grid = [[float("nan")] * len(ws) for _ in ds]
                for r in rs:
                    grid[ds.index(r["depth"])][ws.index(r["width"])] = r["D"]
                im = ax.imshow(grid, origin="lower", cmap="viridis", aspect="auto")
                ax.set_xticks(range(len(ws)), [f"{w:g}" for w in ws])
                ax.set_yticks(range(len(ds)), [f"{d:g}" for d in ds])
                for r in rs:
                    ax.text(ws.index(r["width"]), ds.index(r["depth"]), f"{r['D']:.2f}\n±{r['D_se']:.2f}", ha="center", va="center", fontsize=7, color="w")
                ax.set_xlabel("mouth width (d_s)")
                ax.set_ylabel("depth (d_s)")
                ax.set_title(f"{fam}, delta = {delta:g}: D (d_s)", fontsize=9)
                fig.colorbar(im, ax=ax)
        fig.tight_layout()
        save(fig, out, "heatmap_D")
        plt.close(fig)

    rows = [a for a in against if a["measure"] == "D"]
    if rows:
        fig, axes = plt.subplots(1, len(deltas), figsize=(5.5 * len(deltas), 0.28 * len(geoms) + 1.5), squeeze=False)
        for j, delta in enumerate(deltas):
            ax = axes[0][j]
            rs = sorted((a for a in rows if a["delta"] == delta), key=lambda a: a["difference"] if math.isfinite(a["difference"]) else -1e300)
            ax.errorbar([a["difference"] for a in rs], range(len(rs)), xerr=[a["paired_se"] if math.isfinite(a["paired_se"]) else 0 for a in rs], fmt="o", ms=3, capsize=2)
            ax.set_yticks(range(len(rs)), [a["geometry"] for a in rs], fontsize=7)
            ax.axvline(0, color="k", lw=0.6)
            ax.set_xlabel("D - D(square), paired over configurations (d_s)")
            ax.set_title(f"delta = {delta:g}")
        fig.tight_layout()
        save(fig, out, "ranking")
        plt.close(fig)


def thrust_figure(rows, out):
    """per number ejected, one curve per geometry (points from at least 5
    ejections), one column per delta: the pooled thrust share (top) and the mean
    step with one standard error (bottom)"""
    try:
        import matplotlib
        matplotlib.use("Agg")
        matplotlib.rcParams["svg.hashsalt"] = "cruiser"  # stable ids: a rerun on the same data rewrites the same SVG
        import matplotlib.pyplot as plt
    except ImportError:
        return
    deltas = sorted({r["delta"] for r in rows})
    if not deltas:
        return
    fig, axes = plt.subplots(2, len(deltas), figsize=(5.2 * len(deltas), 7.2), squeeze=False)
    for j, delta in enumerate(deltas):
        for g in sorted({r["geometry"] for r in rows}):
            rs = [r for r in rows if r["geometry"] == g and r["delta"] == delta and r["ejections"] >= 5]
            if not rs:
                continue
            style = dict(marker="o", ms=3, lw=2 if g == SQUARE else 1, color="k" if g == SQUARE else None, label=g)
            axes[0][j].plot([r["ejected"] for r in rs], [100 * r["thrust_share"] for r in rs], **style)
            axes[1][j].errorbar([r["ejected"] for r in rs], [r["step"] for r in rs], yerr=[r["step_se"] if math.isfinite(r["step_se"]) else 0 for r in rs], capsize=2, **style)
        axes[0][j].set_ylabel("thrust work / stored energy (%)")
        axes[0][j].set_title(f"delta = {delta:g} (pooled over ejections with that n; >= 5 of them)", fontsize=8)
        axes[1][j].set_ylabel("step of the ejection (d_s)")
        axes[1][j].set_xlabel("grains ejected in the ejection, n")
    axes[0][-1].legend(fontsize=7)
    fig.tight_layout()
    save(fig, out, "thrust_by_count")
    plt.close(fig)


def self_test():
    """analyse a synthetic sweep whose every figure is known by hand; exit 1 on a miss"""
    import tempfile
    head = "configuration,delta,ejection,ejected,displacement,converged\n"
    with tempfile.TemporaryDirectory() as t:
        # Square: configurations 0, 1, 2 reach D = 1, 2, 3 after 2 ejections of
        # n = (1, 1) each, shift energy 0.5 per ejection. V: D = 2, 4, 3 with
        # n = (0, 2): one empty pocket in two, energy 1 per ejection.
        for name, shape, D, n, e in [(SQUARE, "rectangle", [1, 2, 3], (1, 1), 0.5), ("v_w2_d2", "v", [2, 4, 3], (0, 2), 1.0)]:
            d = os.path.join(t, name)
            os.makedirs(d)
            with open(os.path.join(d, "scenario.toml"), "w") as f:
                f.write(f'version = 1\n[cruiser]\nnotch_shape = "{shape}"\nnotch_width = 2.0\nnotch_depth = 2.0\n')
            with open(os.path.join(d, "summary.csv"), "w") as f, open(os.path.join(d, "energy.csv"), "w") as g:
                f.write(head)
                g.write("configuration,delta,ejection,shift_total,cruiser_work_positive\n")
                for k, dk in enumerate(D):
                    for j in (1, 2):
                        f.write(f"{k},0.5,{j},{n[j - 1]},{dk * j / 2},true\n")
                        g.write(f"{k},0.5,{j},{e},{e / 4}\n")
                if name == SQUARE:
                    # A fourth run that stopped after ejection 1 (the wall, say), at D = 2.5.
                    f.write("3,0.5,1,1,2.5,true\n")
                    g.write(f"3,0.5,1,{e},{e / 4}\n")
        geoms, results, against, n_max = analyse(t)
        _, at1, _, _ = analyse(t, at=1)
        # A delta-3.5 run added to the square (the file changes, so it is read
        # again): --deltas 0.5 gives the results above, without it a 3.5 row.
        with open(os.path.join(t, SQUARE, "summary.csv"), "a") as f, open(os.path.join(t, SQUARE, "energy.csv"), "a") as g:
            f.write("0,3.5,1,1,7.0,true\n0,3.5,2,1,9.0,true\n")
            g.write("0,3.5,1,0.5,0.1\n0,3.5,2,0.5,0.1\n")
        _, with35, _, _ = analyse(t)
        global DELTAS
        DELTAS = {0.5}
        _, only05, _, _ = analyse(t)
        DELTAS = None
        d = os.path.join(t, "by_count", "g")
        os.makedirs(d)
        with open(os.path.join(d, "energy.csv"), "w") as g:
            # n = 2 twice (shares 0.1 and 0.3 of energies 1 and 3: pooled 1.0 / 4),
            # n = 0 once (left out), n = 1 once.
            g.write("configuration,delta,ejection,ejected,shift_total,cruiser_work_positive\n0,2,1,2,1,0.1\n0,2,2,2,3,0.9\n0,2,3,0,0,0\n0,2,4,1,2,0.5\n")
        with open(os.path.join(d, "summary.csv"), "w") as g:
            # Steps 0.2 and 0.4 for n = 2 (mean 0.3, standard error 0.1), 0.5 for n = 1.
            g.write("configuration,delta,ejection,ejected,step_displacement\n0,2,1,2,0.2\n0,2,2,2,0.4\n0,2,3,0,0.0\n0,2,4,1,0.5\n")
        cb_dir = os.path.join(t, "coast", "g")
        os.makedirs(cb_dir)
        with open(os.path.join(cb_dir, "summary.csv"), "w") as g:
            # n = 2: peak speeds 0.1 and 0.3 (mean 0.2), steps 1 and 3 (mean 2):
            # step over squared speed 2 / 0.04 = 50; ejection 3 is past --at 2.
            g.write("configuration,delta,ejection,ejected,step_displacement,peak_velocity\n0,0.5,1,2,1,0.1\n0,0.5,2,2,3,0.3\n0,0.5,3,2,9,0.9\n0,0.5,4,0,0,0\n")
        cb = coast_by_count(os.path.join(t, "coast"), at=2)
        tb = {(x["ejected"]): x for x in thrust_by_count(os.path.join(t, "by_count"))}
        tb2 = {(x["ejected"]): x for x in thrust_by_count(os.path.join(t, "by_count"), at=2)}
        d = os.path.join(t, "align", "stress", "g")
        os.makedirs(d)
        with open(os.path.join(d, "surface_load.csv"), "w") as g:
            # After the shift two bins push (3, 4) and (3, -4): F_e = 6 of 10, 0.6;
            # the before-shift row is left out.
            g.write("boundary,part,lo,hi,length,contacts,force_u,force_w,load_normal,load_tangential\n"
                    "before_shift,body,0,10,1,1,100,0,0,0\nafter_shift,body,0,10,1,1,3,4,0,0\nafter_shift,body,10,20,1,1,3,-4,0,0\n")
        with open(os.path.join(d, "SUMMARY.txt"), "w") as g:
            g.write("delta 0.5: 10 ejection(s) averaged, mean particles ejected 2.50 (0 with an empty pocket)\n")
        al = push_alignment(os.path.join(t, "align"))
    # The shape model: a narrow slot pushes straight ahead; the square's points
    # cover its area up to the chord plus the cap between the chord and the rim
    # (the midpoint grid's error is below 1e-3 at n = 300).
    slot, _ = geometric_alignment("rectangle", 0.02, 2.0, "", 7.56, 0.5)
    ga_sq, area_sq = geometric_alignment("rectangle", 2.0, 2.0, "", 7.56, 0.5)
    um = math.sqrt(7.56**2 - 1)
    cap = 7.56**2 * math.asin(1 / 7.56) - um  # circle segment beyond the 2-wide chord
    _, area_v = geometric_alignment("v", 2.0, 2.0, "", 7.56, 0.5)
    # Every family's walls against its closed-form area (mouth 3, depth 2, h the
    # depth below the chord; the rounded polyline of n walls on the half ellipse
    # is n triangles of area (w/2) h sin(pi/n) / 2), and the shape model's points
    # against the same area plus the cap beyond the 3-wide chord.
    h3 = math.sqrt(7.56**2 - 2.25) - (7.56 - 2.0)
    closed = {"rectangle": ("", 3.0 * h3), "v": ("", 1.5 * h3), "trapezoid": ("1.5", 2.25 * h3), "rounded": ("8", 4 * math.sin(math.pi / 8) * 1.5 * h3)}
    cap3 = 7.56**2 * math.asin(1.5 / 7.56) - 1.5 * math.sqrt(7.56**2 - 2.25)
    areas_ok = all(abs(pocket_area(f, 3.0, 2.0, e, 7.56) - a) < 1e-12 and abs(geometric_alignment(f, 3.0, 2.0, e, 7.56, 0.5)[1] - a - cap3) < 2e-3 for f, (e, a) in closed.items())
    r = {x["geometry"]: x for x in results}
    ru = runner_up(geoms, 0.5)
    rue = runner_up(geoms, 0.5, "D_per_energy")
    # Differences 3 - 1 = 2 and 5 - 2 = 3: mean 2.5, standard error 0.5; the
    # one-delta geometry is left out.
    do = delta_ordering({"g": {"per": {2.0: {0: {"D": 1.0}, 1: {"D": 2.0}}, 0.5: {0: {"D": 3.0}, 1: {"D": 5.0}, 2: {"D": 9.0}}}}, "h": {"per": {0.5: {0: {"D": 1.0}}}}})
    r1 = {x["geometry"]: x for x in at1}
    a = {x["measure"]: x for x in against}
    close = lambda x, y: abs(x - y) < 1e-12
    R_PAPER = 0.1 * math.sqrt(math.pi / 4 * 2048 * (1.0 + 1.96) / 0.833)
    checks = [
        ("N_max", n_max == 2),
        ("D mean", close(r[SQUARE]["D"], 2.0) and close(r["v_w2_d2"]["D"], 3.0)),
        ("D standard error", close(r[SQUARE]["D_se"], 1 / math.sqrt(3))),
        ("D per ejection", close(r[SQUARE]["D_per_ejection"], 1.0)),
        ("D per particle", close(r[SQUARE]["D_per_particle"], 1.0) and close(r["v_w2_d2"]["D_per_particle"], 1.5)),
        ("D per energy", close(r[SQUARE]["D_per_energy"], 2.0) and close(r["v_w2_d2"]["D_per_energy"], 1.5)),
        # Thrust work a quarter of the stored energy in every ejection; D over it:
        # square D / (2 x 0.125) = 4 D, mean 8; V D / (2 x 0.25) = 2 D, mean 6.
        ("thrust share", close(r[SQUARE]["thrust_share"], 0.25) and close(r["v_w2_d2"]["thrust_share"], 0.25)),
        ("D per thrust work", close(r[SQUARE]["D_per_thrust"], 8.0) and close(r["v_w2_d2"]["D_per_thrust"], 6.0)),
        ("empty pockets", close(r[SQUARE]["empty"], 0.0) and close(r["v_w2_d2"]["empty"], 0.5)),
        # Paired differences 1, 2, 0: mean 1, standard error 1/sqrt(3).
        ("paired difference", close(a["D"]["difference"], 1.0) and close(a["D"]["paired_se"], 1 / math.sqrt(3)) and a["D"]["pairs"] == 3),
        # The stopped run: left out and counted at N = 2, inside at N = 1 (D 0.5, 1, 1.5, 2.5).
        ("short run", r[SQUARE]["short"] == 1 and r[SQUARE]["configurations"] == 3 and r["v_w2_d2"]["short"] == 0),
        ("--deltas", only05 == results and any(x["delta"] == 3.5 and close(x["D"], 9.0) for x in with35)),
        ("--at N", r1[SQUARE]["short"] == 0 and r1[SQUARE]["configurations"] == 4 and close(r1[SQUARE]["D"], 1.375) and close(r1[SQUARE]["D_per_ejection"], 1.375)),
        ("thrust by count", set(tb) == {1, 2} and close(tb[2]["thrust_share"], 0.25) and tb[2]["ejections"] == 2 and close(tb[1]["thrust_share"], 0.25)),
        # Up to ejection 2 only the two n = 2 ejections count.
        ("by count up to N", set(tb2) == {2} and close(tb2[2]["step"], 0.3) and tb2[2]["ejections"] == 2),
        ("step by count", close(tb[2]["step"], 0.3) and close(tb[2]["step_se"], 0.1) and close(tb[2]["energy_per_ejection"], 2.0) and close(tb[1]["step"], 0.5)),
        # The V (mean 3) is best, the square runner-up: the same pairs as against the square.
        ("runner-up", ru["best"] == "v_w2_d2" and ru["second"] == SQUARE and close(ru["difference"], 1.0) and ru["pairs"] == 3),
        # By D per energy (square D / 1: 1, 2, 3; V D / 2: 1, 2, 1.5) the square leads:
        # paired differences 0, 0, 1.5, mean 0.5, standard error 0.5.
        ("runner-up in D/E", rue["best"] == SQUARE and rue["second"] == "v_w2_d2" and close(rue["difference"], 0.5) and close(rue["paired_se"], 0.5)),
        ("unpaired standard error", close(a["D"]["unpaired_se"], math.hypot(1 / math.sqrt(3), 1 / math.sqrt(3)))),
        # The paper's cruiser R = 0.1 L: the 2 x 2 square's area up to its mouth chord.
        ("push alignment", len(al) == 1 and close(al[0]["force_e"], 6.0) and close(al[0]["force_sum"], 10.0) and close(al[0]["alignment"], 0.6) and close(al[0]["ejected"], 2.5)),
        ("shape model", slot > 0.9999 and abs(area_sq - (pocket_area("rectangle", 2.0, 2.0, "", 7.56) + cap)) < 1e-3
                         and abs(area_v - (pocket_area("v", 2.0, 2.0, "", 7.56) + cap)) < 1e-2 and ga_sq < slot),
        ("one definition of each shape", areas_ok),
        ("coast by count", len(cb) == 1 and cb[0]["ejected"] == 2 and cb[0]["ejections"] == 2 and close(cb[0]["peak_velocity"], 0.2) and close(cb[0]["step"], 2.0) and close(cb[0]["peak_velocity_se"], 0.1) and close(cb[0]["step_over_peak2"], 50.0)),
        ("delta ordering", len(do) == 1 and do[0]["strong"] == 0.5 and close(do[0]["difference"], 2.5) and close(do[0]["paired_se"], 0.5) and do[0]["pairs"] == 2),
        ("square area", close(r[SQUARE]["area"], 2.0 * (math.sqrt(R_PAPER**2 - 1) - (R_PAPER - 2.0)))),
    ]
    bad = [c for c, ok in checks if not ok]
    print("analyze.py self-test: " + ("all %d checks pass" % len(checks) if not bad else "FAILED: " + ", ".join(bad)))
    sys.exit(1 if bad else 0)


def main(argv):
    if argv == ["--self-test"]:
        self_test()
    data = os.path.join(HERE, "data", "horizontal")
    out, at = None, None
    it = iter(argv)
    for a in it:
        if a == "--out":
            out = next(it)
        elif a == "--at":
            at = int(next(it))
        elif a == "--deltas":
            global DELTAS
            DELTAS = {float(x) for x in next(it).split(",")}
        else:
            data = a
    data = os.path.abspath(data)
    out = out or os.path.join(os.path.dirname(data), f"analysis-{os.path.basename(data)}")
    os.makedirs(out, exist_ok=True)
    geoms, results, against, n_max = analyse(data, at)
    write(os.path.join(out, "results.csv"), results)
    write(os.path.join(out, "against_square.csv"), against)
    by_count = thrust_by_count(data, at)
    write(os.path.join(out, "thrust_by_count.csv"), by_count)
    markdown(geoms, results, against, n_max)
    coast = coast_by_count(data, at)
    write(os.path.join(out, "coast_by_count.csv"), coast)
    if coast:
        print(f"## Peak speed and step per number ejected, every geometry pooled (ejections 1..{n_max})\n")
        print("| delta | n | ejections | peak speed | step | step / peak speed^2 |\n|---|---|---|---|---|---|")
        for c in coast:
            if c["ejections"] >= 10:
                print(f"| {c['delta']} | {c['ejected']} | {c['ejections']} | {fmt(c['peak_velocity'], c['peak_velocity_se'], 4)} | {fmt(c['step'], c['step_se'], 3)} | {c['step_over_peak2']:.1f} |")
        print()
    order = delta_ordering(geoms)
    write(os.path.join(out, "delta_ordering.csv"), order)
    if order:
        print(f"## The paper's ordering per geometry (N = {n_max}): D at the strongest shift minus D at the weakest, paired\n")
        print("| geometry | D(strong) - D(weak) | paired SE |\n|---|---|---|")
        for o in sorted(order, key=lambda o: -o["paired_z"] if math.isfinite(o["paired_z"]) else 0):
            print(f"| {o['geometry']} | {fmt(o['difference'], o['paired_se'], 2)} | {o['paired_z']:.1f} |")
        print()
    figures(geoms, results, against, out)
    thrust_figure(by_count, out)
    model = []
    for name in sorted(os.listdir(data)):
        if os.path.exists(os.path.join(data, name, "scenario.toml")):
            g = geometry_of(os.path.join(data, name))
            model.append({"geometry": name, **{f"delta_{dl}": geometric_alignment(*g, dl, n=200)[0] for dl in (0.5, 2.0)}})
    write(os.path.join(out, "shape_model_alignment.csv"), model)
    align = push_alignment(data)
    write(os.path.join(out, "push_alignment.csv"), align)
    if align:
        print("\n## The push just after the shift (stress maps: delta 0.5, or the delta a -d<delta> suffix names)\n")
        print("| maps | geometry | delta | ejected | F_e | sum of bin forces | alignment | shape model |\n|---|---|---|---|---|---|---|---|")
        for a in align:
            print(f"| {a['maps']} | {a['geometry']} | {a['delta']} | {a['ejected']:.2f} | {a['force_e']:.2f} | {a['force_sum']:.2f} | {a['alignment']:.3f} | {a['shape_model']:.3f} |")
    if model:
        print("\nThe shape model's alignment for every geometry (geometric_alignment; shape_model_alignment.csv):\n")
        print("| geometry | delta 0.5 | delta 2 |\n|---|---|---|")
        for m in model:
            print(f"| {m['geometry']} | {m['delta_0.5']:.3f} | {m['delta_2.0']:.3f} |")
    # Relative to the repository, so the printed tables do not depend on where it ran.
    print(f"(tables and figures in {os.path.relpath(os.path.abspath(out), os.path.join(HERE, '..', '..'))})")


if __name__ == "__main__":
    main(sys.argv[1:])
