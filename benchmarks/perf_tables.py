#!/usr/bin/env python3
"""Markdown tables for docs/performance.md from the benchmarks' JSON output.

Run the binaries with --benchmark_repetitions=N --benchmark_report_aggregates_only=true
--benchmark_out=<dir>/<binary>.json --benchmark_out_format=json, then:

    python3 benchmarks/perf_tables.py <dir>

Every figure is the median over the repetitions of the CPU time per iteration (Google
Benchmark's "CPU" column); the ratios are taken within one run. The exceptions are the per-stage
times of ObstacleAvoider::process() (bench_avoider): they are Decision::timings, wall clock
inside process(), as the benchmark's counters give them (median over the repetitions of the mean
over the iterations). Standard library only.
"""

import json
import math
import os
import sys

SIZES = ["640x480", "320x240", "160x120"]


def load(directory, binary):
    path = os.path.join(directory, binary + ".json")
    if not os.path.exists(path):
        return {}, {}
    with open(path) as f:
        data = json.load(f)
    median, cv = {}, {}
    for b in data["benchmarks"]:
        agg = b.get("aggregate_name")
        name = b.get("run_name", b["name"])
        if name.endswith("/real_time"):  # UseRealTime() benchmarks (tracker, pipeline)
            name = name[: -len("/real_time")]
        if agg == "median" or (agg is None and name not in median):
            median[name] = b
        elif agg == "cv":
            cv[name] = b
    return median, cv


def us(b):
    """CPU time of one iteration in microseconds."""
    scale = {"ns": 1e-3, "us": 1.0, "ms": 1e3, "s": 1e6}[b.get("time_unit", "ns")]
    return b["cpu_time"] * scale


def fmt_us(v):
    if v is None:
        return "–"
    if v >= 100:
        return f"{v:.0f}"
    if v >= 10:
        return f"{v:.1f}"
    if v >= 1:
        return f"{v:.2f}"
    return f"{v:.3f}"


def fmt_ratio(v):
    if v is None or not math.isfinite(v):
        return "–"
    if v >= 100:
        return f"{v:.0f}×"
    return f"{v:.2f}×"


def cv_pct(cv, name):
    b = cv.get(name)
    return f"{100 * b['cpu_time']:.1f} %" if b else "–"


def speck_table(directory):
    med, cv = load(directory, "bench_speck_filter")
    if not med:
        return ""
    out = ["| input | size | copy (µs) | remove_specks 8-conn (µs) | 4-conn (µs) | cv::filterSpeckles (µs) | "
           "**8-conn / cv** | 4-conn / cv | 8-conn, run path forced (µs) | 8-conn, per-pixel path forced (µs) | "
           "pixels removed (8 / 4 / cv) | CV of the 8-conn, cv times |",
           "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---|---|"]
    for prefix, label in [("", "SGBM motorcycle"), ("comb/", "comb"), ("noise/", "noise")]:
        for s in SIZES:
            t = prefix + s
            names = [f"copy/{s}", f"remove_specks/8-connected/{t}", f"remove_specks/4-connected/{t}",
                     f"cv_filterSpeckles/{t}"]
            if not all(n in med for n in names):
                continue
            c, e, f, o = (us(med[n]) for n in names)
            runs, pixels = (med.get(f"remove_specks_{k}/8-connected/{t}") for k in ("runs", "pixels"))
            removed = " / ".join(str(int(med[n]["removed_px"])) for n in names[1:])
            out.append(f"| {label} | {s} | {fmt_us(c)} | {fmt_us(e)} | {fmt_us(f)} | {fmt_us(o)} | "
                       f"**{fmt_ratio(e / o)}** | {fmt_ratio(f / o)} | {fmt_us(us(runs)) if runs else '–'} | "
                       f"{fmt_us(us(pixels)) if pixels else '–'} | {removed} | "
                       f"{cv_pct(cv, names[1])}, {cv_pct(cv, names[3])} |")
    return "\n".join(out)


def sky_table(directory):
    med, _ = load(directory, "bench_sky_detector")
    if not med:
        return ""
    out = ["| size | copy (µs) | detect_sky gray (µs) | detect_sky BGR (µs) | "
           "gray + require_top_connected (µs) | sky px (gray / BGR / top-connected) |",
           "|---|---|---|---|---|---|"]
    for s in SIZES:
        names = [f"copy/{s}", f"detect_sky/gray/{s}", f"detect_sky/bgr/{s}",
                 f"detect_sky/gray/top_connected/{s}"]
        if not all(n in med for n in names):
            continue
        t = [fmt_us(us(med[n])) for n in names]
        px = " / ".join(str(int(med[n]["sky_px"])) for n in names[1:])
        out.append(f"| {s} | " + " | ".join(t) + f" | {px} |")
    return "\n".join(out)


def pyramid_table(directory):
    med, _ = load(directory, "bench_pyramid")
    if not med:
        return ""
    out = ["| size | top level 5 (µs) | deepest useful top level | that level (µs) | "
           "padded px at the deepest |", "|---|---|---|---|---|"]
    for s in SIZES:
        top5 = med.get(f"pyramid_build/top5/{s}")
        deep = [b for n, b in med.items() if n.startswith("pyramid_build/top") and
                n.endswith("/" + s) and n != f"pyramid_build/top5/{s}"]
        if top5 is None or not deep:
            continue
        d = deep[0]
        out.append(f"| {s} | {fmt_us(us(top5))} | {int(d['top_level'])} | {fmt_us(us(d))} | "
                   f"{int(d['padded_px'])} |")
    return "\n".join(out)


def levels_of(med, prefix):
    """The pyramid levels benchmarked under prefix, e.g. [5, 8]."""
    levels = set()
    for n in med:
        if n.startswith(prefix + "pyramid_top"):
            levels.add(int(n[len(prefix + "pyramid_top"):]))
    return sorted(levels)


def corridor_tables(directory):
    med, _ = load(directory, "bench_corridor")
    if not med:
        return "", ""
    one = ["| scene | size | ray | pyramid top 5 (µs) | pyramid deepest (µs) | brute force (µs) | "
           "brute / top 5 | brute / deepest | cells visited (top 5 / deepest / brute) | free | "
           "obstacle (m, brute) |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    grid = ["| scene | size | queries | free fraction | pyramid top 5 (µs/query) | "
            "pyramid deepest (µs/query) | brute force (µs/query) | brute / top 5 | "
            "brute / deepest | mean cells visited (top 5 / deepest) |",
            "|---|---|---|---|---|---|---|---|---|---|"]
    for scene in ["middlebury", "wall_gap", "poles"]:
        for s in SIZES:
            for ray in ["free", "blocked"]:
                prefix = f"corridor/{scene}/{s}/{ray}/"
                lv = levels_of(med, prefix)
                brute = med.get(prefix + "brute_force")
                if brute is None or not lv:
                    continue
                p5 = med.get(prefix + "pyramid_top5")
                pd = med.get(prefix + f"pyramid_top{lv[-1]}")
                cells = " / ".join(str(int(b["cells_visited"])) for b in (p5, pd, brute))
                one.append(
                    f"| {scene} | {s} | {ray} | {fmt_us(us(p5))} | {fmt_us(us(pd))} (top {lv[-1]}) | "
                    f"{fmt_us(us(brute))} | {fmt_ratio(us(brute) / us(p5))} | "
                    f"{fmt_ratio(us(brute) / us(pd))} | {cells} | "
                    f"{'yes' if brute['free'] else 'no'} | {brute['obstacle_m']:.2f} |")
            prefix = f"corridor_grid/{scene}/{s}/"
            lv = levels_of(med, prefix)
            brute = med.get(prefix + "brute_force")
            if brute is None or not lv:
                continue
            p5 = med.get(prefix + "pyramid_top5")
            pd = med.get(prefix + f"pyramid_top{lv[-1]}")
            n = brute["queries"]
            per = [us(b) / n for b in (p5, pd, brute)]
            grid.append(
                f"| {scene} | {s} | {int(n)} | {brute['free_fraction']:.2f} | {fmt_us(per[0])} | "
                f"{fmt_us(per[1])} (top {lv[-1]}) | {fmt_us(per[2])} | "
                f"{fmt_ratio(per[2] / per[0])} | {fmt_ratio(per[2] / per[1])} | "
                f"{p5['cells_visited']:.1f} / {pd['cells_visited']:.1f} |")
    return "\n".join(one), "\n".join(grid)


AVOIDER_SCENES = ["middlebury", "tree", "tree_sgbm", "forest", "forest_sgbm"]
AVOIDER_CASES = ["v_free", "v_blocked", "v_blocked_reset"]
STAGES = ["prepare_us", "speck_us", "sky_us", "pyramid_us", "tracking_us", "select_us"]
PROCESS_GOAL_US = 2000.0  # process() at 640x480 on one core


def matcher_pair(scene):
    """The stereo pair a scene's frame comes from (tree_sgbm is tree's pair matched)."""
    return scene.replace("_sgbm", "")


def avoider_tables(directory):
    """Per-size tables of process() by stage, and the matcher table with the ratios."""
    med, cv = load(directory, "bench_avoider")
    if not med:
        return []
    tables = []
    for s in SIZES:
        out = ["| scene | case | tracking | step | prepare | speck | sky | pyramid | tracking | "
               "select | stages, wall (µs) | **CPU (µs)** | CV of CPU | CPU / SGBM | CPU / BM |",
               "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
        for scene in AVOIDER_SCENES:
            sgbm = med.get(f"matcher/{matcher_pair(scene)}/{s}/sgbm")
            bm = med.get(f"matcher/{matcher_pair(scene)}/{s}/bm")
            for case in AVOIDER_CASES:
                for tracking in ["on", "off"]:
                    name = f"process/{scene}/{s}/{case}/tracking_{tracking}"
                    b = med.get(name)
                    if b is None:
                        continue
                    stages = " | ".join(fmt_us(b[k]) for k in STAGES)
                    cpu = us(b)
                    goal = "" if s != "640x480" or cpu <= PROCESS_GOAL_US else " ✗"
                    out.append(
                        f"| {scene} | {case} | {tracking} | {b.get('label', '?')} | {stages} | "
                        f"{fmt_us(b['total_us'])} | **{fmt_us(cpu)}**{goal} | {cv_pct(cv, name)} | "
                        f"{fmt_pct(cpu / us(sgbm)) if sgbm else '–'} | "
                        f"{fmt_pct(cpu / us(bm)) if bm else '–'} |")
        if len(out) > 2:
            tables.append((f"ObstacleAvoider::process() at {s}, per stage (µs, wall clock)",
                           "\n".join(out)))
    out = ["| pair | size | cv::StereoSGBM (µs) | cv::StereoBM (µs) | SGBM disparities / block | "
           "BM disparities / block | valid px (SGBM / BM) | process() CPU, all cases (µs) | "
           "process / SGBM | process / BM |", "|---|---|---|---|---|---|---|---|---|---|"]
    for pair in ["middlebury", "tree", "forest"]:
        for s in SIZES:
            sgbm = med.get(f"matcher/{pair}/{s}/sgbm")
            bm = med.get(f"matcher/{pair}/{s}/bm")
            if sgbm is None or bm is None:
                continue
            procs = [us(b) for n, b in med.items()
                     if n.startswith("process/") and n.split("/")[2] == s and
                     matcher_pair(n.split("/")[1]) == pair]
            lo, hi = (min(procs), max(procs)) if procs else (None, None)
            out.append(
                f"| {pair} | {s} | {fmt_us(us(sgbm))} | {fmt_us(us(bm))} | "
                f"{int(sgbm['num_disparities'])} / {int(sgbm['block_size'])} | "
                f"{int(bm['num_disparities'])} / {int(bm['block_size'])} | "
                f"{100 * sgbm['valid_fraction']:.0f} % / {100 * bm['valid_fraction']:.0f} % | "
                f"{fmt_us(lo)}–{fmt_us(hi)} | "
                f"{fmt_pct(lo / us(sgbm)) if procs else '–'}–{fmt_pct(hi / us(sgbm)) if procs else '–'} | "
                f"{fmt_pct(lo / us(bm)) if procs else '–'}–{fmt_pct(hi / us(bm)) if procs else '–'} |")
    if len(out) > 2:
        tables.append(("stereo matchers (one thread) beside process()", "\n".join(out)))
    return tables


SOURCES = ["goal", "velocity", "tracked", "ring", "quadtree", "hover"]


def model_tables(directory):
    """The safe model beside the paper model: corridor_model* (bench_corridor) and
    process_model* (bench_avoider)."""
    tables = []
    med, _ = load(directory, "bench_corridor")
    one = ["| scene | size | ray | paper (µs) | safe (µs) | safe brute force (µs) | safe: free | "
           "safe: unseen share (bound) | brute / safe |", "|---|---|---|---:|---:|---:|---|---:|---:|"]
    grid = ["| scene | size | queries | paper (µs/query) | safe (µs/query) | free share, paper | "
            "free share, safe |", "|---|---|---:|---:|---:|---:|---:|"]
    for scene in ["middlebury", "wall_gap", "poles"]:
        for s in SIZES:
            for ray in ["free", "blocked"]:
                prefix = f"corridor_model/{scene}/{s}/{ray}/"
                a, b, c = (med.get(prefix + m) for m in ("paper", "safe", "safe_brute_force"))
                if not (a and b and c):
                    continue
                one.append(f"| {scene} | {s} | {ray} | {fmt_us(us(a))} | {fmt_us(us(b))} | {fmt_us(us(c))} | "
                           f"{'yes' if b['free'] else 'no'} | {b['unseen_fraction']:.3f} | "
                           f"{fmt_ratio(us(c) / us(b))} |")
            prefix = f"corridor_model_grid/{scene}/{s}/"
            a, b = med.get(prefix + "paper"), med.get(prefix + "safe")
            if a and b:
                n = a["queries"]
                grid.append(f"| {scene} | {s} | {int(n)} | {fmt_us(us(a) / n)} | {fmt_us(us(b) / n)} | "
                            f"{a['free_fraction']:.2f} | {b['free_fraction']:.2f} |")
    if len(one) > 2:
        tables.append(("corridor query, paper and safe model", "\n".join(one)))
    if len(grid) > 2:
        tables.append(("corridor grid, paper and safe model", "\n".join(grid)))
    med, _ = load(directory, "bench_avoider")
    rows = ["| scene / case | paper: step | paper (µs) | pyramid (µs) | select (µs) | safe: step | safe (µs) | "
            "pyramid (µs) | select (µs) | safe / paper |", "|---|---|---:|---:|---:|---|---:|---:|---:|---:|"]
    for name in sorted({k.rsplit("/", 1)[0] for k in med if k.startswith("process_model/")}):
        a, b = med.get(name + "/paper"), med.get(name + "/safe")
        if not (a and b):
            continue
        rows.append(f"| {name[len('process_model/'):]} | {SOURCES[int(a['source'])]} | {us(a):.0f} | "
                    f"{a['pyramid_us']:.0f} | {a['select_us']:.0f} | {SOURCES[int(b['source'])]} | {us(b):.0f} | "
                    f"{b['pyramid_us']:.0f} | {b['select_us']:.0f} | {us(b) / us(a):.2f} |")
    if len(rows) > 2:
        tables.append(("process(), paper and safe model", "\n".join(rows)))
    return tables


def fmt_pct(v):
    if v is None or not math.isfinite(v):
        return "–"
    return f"{100 * v:.1f} %"


STAGE_NAMES = ["prepare", "speck", "sky", "pyramid", "tracking", "select"]


def where_the_time_goes(directory):
    """The median process() case per size (default, safe model, tracking on where given) and its
    stages as shares of the frame: the cases are process/* (paper model) and process_model/*/safe."""
    med, _ = load(directory, "bench_avoider")
    if not med:
        return []
    out = ["| size | cases | median CPU (µs) | goal | the median case | " +
           " | ".join(STAGE_NAMES) + " |", "|---|---:|---:|---|---|" + "---:|" * len(STAGE_NAMES)]
    goals = {"640x480": 1000.0, "320x240": 300.0}
    for s in SIZES:
        cases = sorted(((us(b), n, b) for n, b in med.items()
                        if n.startswith("process/") and n.split("/")[2] == s), key=lambda t: t[0])
        if not cases:
            continue
        cpu, name, b = cases[len(cases) // 2]
        total = sum(b[k] for k in STAGES)
        shares = " | ".join(f"{100 * b[k] / total:.0f} %" for k in STAGES) if total > 0 else ""
        goal = goals.get(s)
        verdict = "–" if goal is None else (f"≤ {goal:.0f}: met" if cpu <= goal else f"≤ {goal:.0f}: **not met**")
        out.append(f"| {s} | {len(cases)} | **{fmt_us(cpu)}** | {verdict} | {name[len('process/'):]} | {shares} |")
    return [("where the time goes: the median process() case per size (shares of the stages' wall time)",
             "\n".join(out))]


def first_frame_table(directory):
    """first_frame/* (a new avoider's first frame) beside the same frame warm."""
    med, _ = load(directory, "bench_avoider")
    out = ["| scene | size | model | step | first frame (µs) | warm (µs) | first / warm | tracking, first (µs) | "
           "tracking, warm (µs) |", "|---|---|---|---|---:|---:|---:|---:|---:|"]
    for name in sorted(k for k in med if k.startswith("first_frame/")):
        _, scene, s, model = name.split("/")
        b = med[name]
        warm = med.get(f"process/{scene}/{s}/v_free/tracking_on") if model == "paper" else \
            med.get(f"process_model/{scene}/{s}/v_free/safe")
        out.append(f"| {scene} | {s} | {model} | {b.get('label', '?')} | {fmt_us(us(b))} | "
                   f"{fmt_us(us(warm)) if warm else '–'} | {fmt_ratio(us(b) / us(warm)) if warm else '–'} | "
                   f"{fmt_us(b['tracking_us'])} | {fmt_us(warm['tracking_us']) if warm else '–'} |")
    return [("the first frame of a new avoider beside the same frame warm", "\n".join(out))] if len(out) > 2 else []


def worst_table(directory):
    med, _ = load(directory, "bench_avoider")
    out = ["| size | scene | budget | CPU (µs) | dark cells | corridors tested | budget spent | speck | sky | "
           "pyramid | select (µs, wall) |", "|---|---|---|---:|---:|---:|---|---:|---:|---:|---:|"]
    for s in SIZES:
        for scene in ["lines", "points"]:
            for budget in ["budget", "no_budget"]:
                b = med.get(f"worst/{s}/{scene}/{budget}")
                if b is None:
                    continue
                out.append(f"| {s} | {scene} | {'default' if budget == 'budget' else 'none'} | **{fmt_us(us(b))}** | "
                           f"{int(b['dark_cells'])} | {int(b['corridors'])} | {'yes' if b['budget_spent'] else 'no'} | "
                           f"{fmt_us(b['speck_us'])} | {fmt_us(b['sky_us'])} | {fmt_us(b['pyramid_us'])} | "
                           f"{fmt_us(b['select_us'])} |")
    return [("the worst case and the budget", "\n".join(out))] if len(out) > 2 else []


def tracker_table(directory):
    med, _ = load(directory, "bench_tracker")
    out = ["| size | work | ours (µs) | cv::calcOpticalFlowPyrLK (µs) | OpenCV, 1 thread (µs) | ours / OpenCV |",
           "|---|---|---:|---:|---:|---:|"]
    for s in ["640x480", "320x240"]:
        for work in ["push_track", "push", "track"]:
            a, b, c = (med.get(f"tracker/{who}/{work}/{s}") for who in ("ours", "opencv", "opencv_1thread"))
            if a is None:
                continue
            # UseRealTime: the tracker benchmarks are timed on the wall clock.
            wall = lambda x: x["real_time"] * {"ns": 1e-3, "us": 1.0, "ms": 1e3}[x.get("time_unit", "ns")]
            out.append(f"| {s} | {work} | {fmt_us(wall(a))} | {fmt_us(wall(b)) if b else '–'} | "
                       f"{fmt_us(wall(c)) if c else '–'} | {fmt_ratio(wall(a) / wall(b)) if b else '–'} |")
    return [("the tracker (wall clock)", "\n".join(out))] if len(out) > 2 else []


def pipeline_table(directory):
    med, _ = load(directory, "bench_pipeline")
    out = ["| matcher | size | matcher alone (fps) | process() alone (fps) | sequential (fps) | pipelined (fps) | "
           "speed-up | dropped |", "|---|---|---:|---:|---:|---:|---:|---:|"]
    for a in ["sgbm", "bm"]:
        for s in ["320x240", "640x480"]:
            b = med.get(f"paired/{a}/{s}")
            if b is None:
                continue
            out.append(f"| {a.upper()} | {s} | {b['matcher_fps']:.1f} | {b['process_fps']:.0f} | "
                       f"{b['sequential_fps']:.1f} | {b['pipelined_fps']:.1f} | {b['speedup']:.2f}× | "
                       f"{b['pipelined_dropped_pct']:.0f} % |")
    for s in ["320x240", "640x480"]:
        for wait in ["1ms", "5ms"]:
            b = med.get(f"device/{s}/wait_{wait}")
            if b is None:
                continue
            out.append(f"| device, next() waits {wait} | {s} | – | – | {b['sequential_fps']:.1f} | "
                       f"{b['pipelined_fps']:.1f} | {b['speedup']:.2f}× | {b['pipelined_dropped_pct']:.0f} % |")
    return [("the pipelined runner (paired runs, wall clock)", "\n".join(out))] if len(out) > 2 else []


def main():
    directory = sys.argv[1] if len(sys.argv) > 1 else "."
    one, grid = corridor_tables(directory)
    tables = [("remove_specks vs cv::filterSpeckles", speck_table(directory)),
              ("detect_sky", sky_table(directory)),
              ("DisparityPyramid::build", pyramid_table(directory)),
              ("corridor, one query", one), ("corridor, 16-px grid of rays", grid)]
    extra = (where_the_time_goes(directory) + first_frame_table(directory) + worst_table(directory) +
             tracker_table(directory) + pipeline_table(directory))
    for title, table in tables + avoider_tables(directory) + model_tables(directory) + extra:
        if table:
            print(f"### {title}\n\n{table}\n")


if __name__ == "__main__":
    main()
