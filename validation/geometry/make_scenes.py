#!/usr/bin/env python3
"""Write the scene files of the optimal-indentation sweep (issue 16, part 3).

Usage: make_scenes.py [--base SCENE.toml] [--out DIR] [NAME ...]

Each geometry of geometries.csv (all, or the NAMEs given) becomes DIR/NAME.toml:
the base scene (default scenarios/horizontal.toml, the paper's horizontal scene)
with the [cruiser] notch keys of that geometry and protocol.deltas = [0.5, 2.0];
a paper-size base also gets 10 configurations and 20 ejections. The committed
validation/geometry/scenes/*.toml are this script's output for the default base
(`make_scenes.py`); run_sweep.sh calls it for the vertical scenes and the smoke test.
"""
import csv, os, sys, tomllib

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.abspath(os.path.join(HERE, "..", ".."))


def geometries():
    with open(os.path.join(HERE, "geometries.csv")) as f:
        return list(csv.DictReader(f))


def lit(v):
    """a TOML literal for the scalar or list `v`"""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(float(v)) if isinstance(v, float) else str(v)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, list):
        return "[" + ", ".join(lit(x) for x in v) + "]"
    raise TypeError(v)


def write_toml(doc, header):
    out = [header.rstrip(), ""]
    top = {k: v for k, v in doc.items() if not isinstance(v, dict)}
    out += [f"{k} = {lit(v)}" for k, v in top.items()]
    for k, v in doc.items():
        if isinstance(v, dict):
            out += ["", f"[{k}]"] + [f"{a} = {lit(b)}" for a, b in v.items()]
    return "\n".join(out) + "\n"


def scene(base_path, g):
    with open(base_path, "rb") as f:
        doc = tomllib.load(f)
    if any(isinstance(v, dict) for t in doc.values() if isinstance(t, dict) for v in t.values()):
        sys.exit(f"{base_path}: nested tables are not supported by this script")
    base_name = doc.get("name", os.path.splitext(os.path.basename(base_path))[0])
    doc["name"] = f"{base_name}-{g['name']}"
    doc["description"] = f"{doc.get('description', base_name)}; indentation {g['name']}: {g['role']}"
    cr = doc.setdefault("cruiser", {})
    cr["notch_shape"] = g["shape"]
    cr["notch_width"] = float(g["width"])
    cr["notch_depth"] = float(g["depth"])
    if g["bottom_width"]:
        cr["notch_bottom_width"] = float(g["bottom_width"])
    if g["arc_segments"]:
        cr["notch_arc_segments"] = int(g["arc_segments"])
    pr = doc.setdefault("protocol", {})
    pr["deltas"] = [0.5, 2.0]
    paper = "packing" not in doc and "radius_fraction" not in cr
    if paper:
        pr["configurations"] = 10
        pr["ejections"] = 20
    rel = os.path.relpath(base_path, ROOT)
    header = (
        f"# Optimal-indentation sweep (issue 16): {rel} with the indentation\n"
        f"# {g['name']} ({g['role']}).\n"
        f"# Written by validation/geometry/make_scenes.py from geometries.csv; do not edit.\n"
    )
    return write_toml(doc, header)


def main(argv):
    base = os.path.join(ROOT, "scenarios", "horizontal.toml")
    out = os.path.join(HERE, "scenes")
    names = []
    it = iter(argv)
    for a in it:
        if a == "--base":
            base = next(it)
        elif a == "--out":
            out = next(it)
        else:
            names.append(a)
    gs = geometries()
    known = {g["name"] for g in gs}
    bad = [n for n in names if n not in known]
    if bad:
        sys.exit(f"unknown geometries {bad}; geometries.csv has {sorted(known)}")
    os.makedirs(out, exist_ok=True)
    for g in gs:
        if names and g["name"] not in names:
            continue
        with open(os.path.join(out, f"{g['name']}.toml"), "w") as f:
            f.write(scene(base, g))
    print(f"{len(names) or len(gs)} scene(s) in {out}")


if __name__ == "__main__":
    main(sys.argv[1:])
