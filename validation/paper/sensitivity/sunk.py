#!/usr/bin/env python3
"""How deep the settled packing presses grains into the cruiser's body (issue 15):
for each prepared state, the cruiser's height y (its start is y = 0 in the scenes of
this study, so -y is how far it sank) and the grains whose disc
overlaps the body's circle (centre distance < R + d_i/2), counted outside the notch's
channel (the strip |w| < notch_width / 2 ahead of the centre, u > 0, where the notch
law, not the body law, acts), with their mean and largest overlap.

Usage: sunk.py PREPARED_DIR ...   (e.g. output/sensitivity/large/prepared; the states
       are not committed, rerun the variant's preparation to have them)
       sunk.py --self-test
"""
import csv, glob, math, os, statistics as st, sys


def sunk(path):
    """(cruiser y, grains overlapping the body outside the channel, mean overlap, max)"""
    with open(path) as f:
        rows = list(csv.DictReader(l for l in f if not l.startswith("#")))
    c = next(r for r in rows if r["kind"] == "cruiser")
    cx, cy, R = float(c["x"]), float(c["y"]), float(c["diameter"]) / 2
    ex, ey = float(c["heading_x"]), float(c["heading_y"])
    half = float(c["notch_width"]) / 2
    ov = []
    for r in rows:
        if r["kind"] != "particle":
            continue
        dx, dy = float(r["x"]) - cx, float(r["y"]) - cy
        u, w = dx * ex + dy * ey, -dx * ey + dy * ex
        if u > 0 and abs(w) < half:
            continue
        o = R + float(r["diameter"]) / 2 - math.hypot(dx, dy)
        if o > 0:
            ov.append(o)
    return cy, len(ov), (st.mean(ov) if ov else 0.0), max(ov, default=0.0)


def self_test():
    import tempfile
    head = "kind,id,diameter,mass,x,y,vx,vy,heading_x,heading_y,notch_width,notch_depth,fixed\n"
    with tempfile.TemporaryDirectory() as t:
        p = f"{t}/config_000.csv"
        with open(p, "w") as f:
            f.write("# cruiser-state 1\n" + head)
            # Cruiser R = 5 at (0, -3) heading +x. Grains: behind it at distance 5
            # (overlap 0.5), beside it at 5.2 (0.3), in the channel (excluded), and
            # one clear of the body.
            f.write("cruiser,0,10,1,0,-3,0,0,1,0,2,2,false\n")
            f.write("particle,1,1,1,-5,-3,0,0,,,,,\n")
            f.write("particle,2,1,1,0,2.2,0,0,,,,,\n")
            f.write("particle,3,1,1,4.5,-3,0,0,,,,,\n")
            f.write("particle,4,1,1,-6,-3,0,0,,,,,\n")
        y, n, m, mx = sunk(p)
    checks = [("depth", y == -3.0), ("count", n == 2), ("mean", abs(m - 0.4) < 1e-12), ("max", abs(mx - 0.5) < 1e-12)]
    bad = [c for c, ok in checks if not ok]
    print("sunk.py self-test: " + ("all %d checks pass" % len(checks) if not bad else "FAILED: " + ", ".join(bad)))
    sys.exit(1 if bad else 0)


if __name__ == "__main__":
    if sys.argv[1:] == ["--self-test"]:
        self_test()
    for d in sys.argv[1:]:
        res = [sunk(p) for p in sorted(glob.glob(os.path.join(d, "config_*[0-9].csv")))]
        if not res:
            print(f"{d}: no prepared states")
            continue
        ys, ns, ms, xs = zip(*res)
        print(f"{d}: {len(res)} states; cruiser y {st.mean(ys):.1f} ({min(ys):.1f} to {max(ys):.1f}); "
              f"grains pressed into the body {st.mean(ns):.0f} ({min(ns)}-{max(ns)}), by {st.mean(ms):.2f} d_s on average, up to {max(xs):.2f}")
