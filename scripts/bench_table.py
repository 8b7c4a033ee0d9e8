#!/usr/bin/env python3
"""Markdown tables from criterion's results of `cargo bench --bench update`
(target/criterion) and, if present, of the OctoMap project
(benches/octomap/target/criterion).

    python3 scripts/bench_table.py [CRITERION_DIR ...]

For every case: mean time (ns), touched cells (criterion's throughput
elements), ns per touched cell, and the ratio of each baseline's time to
cpm's time *from the same run* (same criterion directory). Ratios > 1 mean
cpm is faster.
"""

import json
import os
import sys
from collections import defaultdict

IMPLS = ["cpm", "raycast", "nopattern", "floor", "floor_eq5", "octomap", "octomap_lazy"]


def load(root):
    """{(group, case, param, impl): (mean_ns, lo_ns, hi_ns, elements)}"""
    out = {}
    for dirpath, _dirs, files in os.walk(root):
        if os.path.basename(dirpath) != "new" or "benchmark.json" not in files:
            continue
        with open(os.path.join(dirpath, "benchmark.json")) as f:
            bench = json.load(f)
        with open(os.path.join(dirpath, "estimates.json")) as f:
            est = json.load(f)
        mean = est["mean"]
        elements = (bench.get("throughput") or {}).get("Elements")
        group = bench["group_id"]
        func = bench.get("function_id") or ""
        param = bench.get("value_str") or ""
        if group == "merge":
            case, impl = func, param
            param = ""
        else:
            impl = next((i for i in sorted(IMPLS, key=len, reverse=True) if func.endswith("_" + i)), None)
            if impl is None:
                continue
            case = func[: -len(impl) - 1]
        out[(group, case, param, impl)] = (
            mean["point_estimate"],
            mean["confidence_interval"]["lower_bound"],
            mean["confidence_interval"]["upper_bound"],
            elements,
        )
    return out


def fmt_ns(ns):
    if ns >= 1e6:
        return f"{ns / 1e6:.2f} ms"
    if ns >= 1e3:
        return f"{ns / 1e3:.2f} µs"
    return f"{ns:.0f} ns"


def table(results, group, impls, title):
    rows = defaultdict(dict)
    for (g, case, param, impl), v in results.items():
        if g == group:
            rows[(case, param)][impl] = v
    if not rows:
        return
    present = [i for i in impls if any(i in r for r in rows.values())]
    print(f"\n### {title}\n")
    head = ["case"]
    for i in present:
        head += [f"{i} time", f"{i} cells", "ns/cell"]
        if i != "cpm":
            head.append(f"{i}/cpm")
    print("| " + " | ".join(head) + " |")
    print("|" + "---|" * len(head))

    def key(k):
        case, param = k
        return (case, param)

    for (case, param) in sorted(rows, key=key):
        r = rows[(case, param)]
        cells = [f"{case} {param}".strip()]
        base = r.get("cpm")
        for i in present:
            v = r.get(i)
            if v is None:
                cells += ["", "", ""] + ([""] if i != "cpm" else [])
                continue
            ns, _lo, _hi, el = v
            cells.append(fmt_ns(ns))
            cells.append(str(el) if el else "")
            cells.append(f"{ns / el:.1f}" if el else "")
            if i != "cpm":
                cells.append(f"{ns / base[0]:.1f}×" if base else "")
        print("| " + " | ".join(cells) + " |")


def main():
    roots = sys.argv[1:] or [
        d for d in ["target/criterion", "benches/octomap/target/criterion"] if os.path.isdir(d)
    ]
    for root in roots:
        results = load(root)
        print(f"\n## {root}")
        table(results, "rig_cycle", IMPLS, "rig_cycle: one 8-sonar cycle")
        table(results, "reading", IMPLS, "reading: one reading")
        table(results, "pattern_build", ["cpm"], "pattern_build")
        table(results, "thin_beam", IMPLS, "thin_beam: one 1°, 10 m beam")
        table(results, "laser_log", IMPLS, "laser_log: 50 scans of a real laser log")
        table(results, "off_map", IMPLS, "off_map: an 81.8 m cone and the map's edge")
        if any(k[0] == "merge" for k in results):
            print("\n### merge\n")
            print("| case | impl | time | cells | ns/cell | /cpm |")
            print("|---|---|---|---|---|---|")
            for (g, case, _p, impl), (ns, _lo, _hi, el) in sorted(results.items()):
                if g != "merge":
                    continue
                base = results.get((g, case, "", "cpm"))
                ratio = f"{ns / base[0]:.2f}×" if base else ""
                print(f"| {case} | {impl} | {fmt_ns(ns)} | {el} | {ns / el:.2f} | {ratio} |")


if __name__ == "__main__":
    main()
