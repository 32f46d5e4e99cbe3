"""``casnav bench depth``: BT-DP against OpenCV StereoSGBM on real pairs with ground truth.

For every pair (Motorcycle, Aloe, Cones) and width, each method runs on the same images in the
same process, calls interleaved round-robin so machine noise hits all alike; times are medians.
Every method's holes are filled the same way (``postprocess.fill_holes``) before scoring.
Each round also times the host yardstick (``bench.host``): an ideally parallel job as long as one
BT-DP call, on one and on two threads, so the 2-thread speed-ups can be read against what this
host gave any 2-thread code in the same rounds. And it times two independent one-thread BT-DP
calls run at once on two threads: their throughput over one call's is the ceiling of splitting
one call over two threads for a kernel with this memory traffic on this host (the shared caches
and memory, and a second vCPU the hypervisor may be lending elsewhere: "steal" time).
"""

from __future__ import annotations

import json
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import replace
from pathlib import Path

import numpy as np

from casnav.stereo.params import DepthParams

SGBM_MODES = ("sgbm", "3way")
TIME_TARGET_RATIO = 0.8  # BT-DP 1-thread time / SGBM (MODE_SGBM) 1-thread time must be <= this
THREAD_TARGET_SPEEDUP = 1.7  # BT-DP 1-thread / 2-thread time must be >= this


def _configs(ndisp: int, base: DepthParams) -> dict:
    bt = replace(base, method="bt-dp", ndisp=ndisp)
    out = {"bt-dp": bt}
    for mode in SGBM_MODES:
        out[f"sgbm-{mode}"] = replace(base, method="sgbm", ndisp=ndisp, sgbm_mode=mode)
    return out


def bench_pair(pair, repeat: int = 5, base: DepthParams = DepthParams(), threads=(1, 2)) -> dict:
    """Time and score every method on one ``GTPair``. Returns {method: row dict}."""
    from casnav.bench.host import ThreadYardstick
    from casnav.evaluate.depth_metrics import disparity_metrics
    from casnav.stereo.disparity import BTDPMatcher, compute_disparity
    from casnav.stereo.pairs import ndisp_for

    nd = ndisp_for(pair)
    configs = _configs(nd, base)
    runners = {}
    for name, p in configs.items():
        for t in threads:
            pt = replace(p, threads=t)
            matcher = BTDPMatcher(pt) if pt.method == "bt-dp" else None
            runners[name, t] = (pt, matcher)
    outputs, times, cpus = {}, {k: [] for k in runners}, {k: [] for k in runners}
    host = []  # (ms 1t, ms 2t) of the ideally parallel job, one per round
    both = []  # ms of two independent 1-thread BT-DP calls at once, one per round
    yardstick = twin = twin_pool = None
    try:
        for k, (pt, m) in runners.items():  # warm-up (compiles / loads the numba cache)
            outputs[k] = compute_disparity(pair.left, pair.right, pt, matcher=m)[0]
        if len(threads) > 1:  # the yardstick's job lasts about one BT-DP call on one thread
            pt, m = runners["bt-dp", threads[0]]
            t0 = time.perf_counter()
            compute_disparity(pair.left, pair.right, pt, matcher=m)
            yardstick = ThreadYardstick((time.perf_counter() - t0) * 1e3)
            twin, twin_pool = BTDPMatcher(pt), ThreadPoolExecutor(1)
            compute_disparity(pair.left, pair.right, pt, matcher=twin)
        for _ in range(max(1, repeat)):
            for k, (pt, m) in runners.items():
                c0, t0 = time.process_time(), time.perf_counter()
                compute_disparity(pair.left, pair.right, pt, matcher=m)
                times[k].append((time.perf_counter() - t0) * 1e3)
                cpus[k].append((time.process_time() - c0) * 1e3)
            if yardstick is not None:
                host.append(yardstick.sample())
            if twin is not None:
                pt, m = runners["bt-dp", threads[0]]
                t0 = time.perf_counter()
                other = twin_pool.submit(compute_disparity, pair.left, pair.right, pt, matcher=twin)
                compute_disparity(pair.left, pair.right, pt, matcher=m)
                other.result()
                both.append((time.perf_counter() - t0) * 1e3)
    finally:
        for _, m in runners.values():
            if m is not None:
                m.close()
        if yardstick is not None:
            yardstick.close()
        if twin is not None:
            twin.close()
            twin_pool.shutdown(wait=True)
    rows = {}
    for name in configs:
        scores = disparity_metrics(outputs[name, threads[0]], pair.gt_px, pair.nonocc)
        row = {"pair": pair.name, "width": int(pair.left.shape[1]), "height": int(pair.left.shape[0]),
               "ndisp": nd, "method": name, "scores": scores}
        for t in threads:
            row[f"ms_{t}t"] = float(np.median(times[name, t]))
            row[f"cpu_ms_{t}t"] = float(np.median(cpus[name, t]))  # process CPU time (all threads)
        if len(threads) > 1:
            row["speedup_threads"] = row[f"ms_{threads[0]}t"] / row[f"ms_{threads[-1]}t"]
        rows[name] = row
        rows[name]["_disp"] = outputs[name, threads[0]]
    if host:
        h1, h2 = np.median(np.array(host), axis=0)
        rows["host"] = {"pair": pair.name, "method": "host", "ms_1t": float(h1), f"ms_{threads[-1]}t": float(h2),
                        "speedup_threads": float(h1 / h2)}
    if both:  # two calls' work in the time of ms_both: throughput over one call's, as a speed-up
        one, two = rows["bt-dp"][f"ms_{threads[0]}t"], float(np.median(both))
        rows["twin"] = {"pair": pair.name, "method": "bt-dp-twin", "ms_1t": one, "ms_both": two,
                        "speedup_threads": 2.0 * one / two}
    return rows


def verdict(rows: dict) -> dict:
    """The issue's targets for one pair/size."""
    bt = rows["bt-dp"]
    best_sgbm = min(rows[f"sgbm-{m}"]["scores"]["all"]["bad2"] for m in SGBM_MODES)
    ratio = bt["ms_1t"] / rows["sgbm-sgbm"]["ms_1t"]
    cpu_ratio = bt["cpu_ms_1t"] / max(rows["sgbm-sgbm"]["cpu_ms_1t"], 1e-9)
    bt_bad2 = float(bt["scores"]["all"]["bad2"])
    out = {"bt_bad2": bt_bad2, "best_sgbm_bad2": float(best_sgbm), "quality_ok": bool(bt_bad2 <= best_sgbm),
           "time_ratio_vs_sgbm_1t": float(ratio), "time_ok": bool(ratio <= TIME_TARGET_RATIO),
           "cpu_ratio_vs_sgbm_1t": float(cpu_ratio)}
    if "speedup_threads" in bt:
        out["bt_speedup_2t"] = float(bt["speedup_threads"])
        out["threads_ok"] = bool(bt["speedup_threads"] >= THREAD_TARGET_SPEEDUP)
    if "host" in rows:  # the ceiling this host gave any 2-thread code in the same rounds
        out["host_ideal_speedup_2t"] = rows["host"]["speedup_threads"]
        out["sgbm_3way_speedup_2t"] = float(rows["sgbm-3way"]["speedup_threads"])
    if "twin" in rows:  # ... and any split of one BT-DP call, given its memory traffic
        out["bt_independent_speedup_2t"] = rows["twin"]["speedup_threads"]
    return out


def run_bench(pairs=("motorcycle", "aloe", "cones"), widths=(320, 640), repeat: int = 5,
              out_dir: str | Path = "bench", base: DepthParams = DepthParams(), log=sys.stderr) -> dict:
    """Library call behind the command. Writes out_dir/bench_depth.json and bench_depth.png."""
    from casnav.stereo.pairs import named_pair, scale_pair

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    results, panels = [], []
    for name in pairs:
        full = named_pair(name)
        for w in widths:
            pair = scale_pair(full, w)
            if log:
                print(f"bench depth: {pair.name} ({pair.left.shape[1]}x{pair.left.shape[0]}) ...",
                      file=log, flush=True)
            rows = bench_pair(pair, repeat, base)
            v = verdict(rows)
            host = rows.pop("host", None)
            twin = rows.pop("twin", None)
            if w == min(widths):
                panels.append((pair, {k: r["_disp"] for k, r in rows.items()}))
            for r in rows.values():
                r.pop("_disp")
            results.append({"pair": pair.name, "rows": list(rows.values()), "host": host, "twin": twin,
                            "verdict": v})
    report = {"repeat": repeat, "params": base.__dict__, "results": results,
              "all_quality_ok": all(r["verdict"]["quality_ok"] for r in results),
              "all_time_ok": all(r["verdict"]["time_ok"] for r in results),
              "all_threads_ok": all(r["verdict"].get("threads_ok", False) for r in results)}
    (out_dir / "bench_depth.json").write_text(json.dumps(report, indent=1))
    if panels:
        _write_panels(out_dir / "bench_depth.png", panels)
    return report


def _write_panels(path: Path, panels) -> None:
    import cv2

    from casnav.viz.disparity import colorize_disparity

    strips = []
    for pair, disps in panels:
        mx = pair.max_gt_px
        tiles = [cv2.cvtColor(pair.left, cv2.COLOR_GRAY2BGR), colorize_disparity(pair.gt_px, mx)]
        tiles += [colorize_disparity(disps[k], mx) for k in ("bt-dp", "sgbm-sgbm", "sgbm-3way")]
        for t, label in zip(tiles, ("left", "GT", "BT-DP", "SGBM", "SGBM 3way")):
            cv2.putText(t, f"{pair.name} {label}" if label == "left" else label, (4, 16),
                        cv2.FONT_HERSHEY_SIMPLEX, 0.45, (255, 255, 255), 1, cv2.LINE_AA)
        strips.append(np.hstack(tiles))
    width = max(s.shape[1] for s in strips)
    strips = [np.pad(s, ((0, 0), (0, width - s.shape[1]), (0, 0))) for s in strips]
    cv2.imwrite(str(path), np.vstack(strips))


def format_table(report: dict) -> str:
    """The whole table as text (one line per pair, size and method, then the verdicts)."""
    head = (f"{'pair':<16}{'ndisp':>6} {'method':<11}{'ms 1t':>8}{'cpu 1t':>8}{'ms 2t':>8}{'x2t':>6}"
            f"{'bad1':>7}{'bad2':>7}{'bad4':>7}{'MAE':>7}{'dens':>6} |{'bad1':>7}{'bad2':>7}{'bad4':>7}"
            f"{'MAE':>7}{'dens':>6}")
    lines = [" " * 57 + "all pixels" + " " * 29 + "non-occluded", head, "-" * len(head)]
    for res in report["results"]:
        for r in res["rows"]:
            a, n = r["scores"]["all"], r["scores"]["nonocc"]
            lines.append(
                f"{r['pair']:<16}{r['ndisp']:>6} {r['method']:<11}{r['ms_1t']:>8.2f}{r['cpu_ms_1t']:>8.2f}"
                f"{r.get('ms_2t', float('nan')):>8.2f}"
                f"{r.get('speedup_threads', float('nan')):>6.2f}{a['bad1']:>7.2f}{a['bad2']:>7.2f}{a['bad4']:>7.2f}"
                f"{a['mae_px']:>7.3f}{a['density']:>6.1f} |{n['bad1']:>7.2f}{n['bad2']:>7.2f}{n['bad4']:>7.2f}"
                f"{n['mae_px']:>7.3f}{n['density']:>6.1f}")
        v = res["verdict"]
        lines.append(f"  -> bad-2 BT-DP {v['bt_bad2']:.2f} vs best SGBM {v['best_sgbm_bad2']:.2f} "
                     f"[{'ok' if v['quality_ok'] else 'MISSED'}]; time BT-DP/SGBM (1t) "
                     f"{v['time_ratio_vs_sgbm_1t']:.2f} (target <= {TIME_TARGET_RATIO}; CPU "
                     f"{v['cpu_ratio_vs_sgbm_1t']:.2f}) "
                     f"[{'ok' if v['time_ok'] else 'MISSED'}]; BT-DP 2-thread speed-up "
                     f"{v.get('bt_speedup_2t', float('nan')):.2f} (target >= {THREAD_TARGET_SPEEDUP}) "
                     f"[{'ok' if v.get('threads_ok') else 'MISSED'}]")
        if "host_ideal_speedup_2t" in v:
            twin = (f", two independent BT-DP calls at once {v['bt_independent_speedup_2t']:.2f} (the ceiling "
                    f"for its memory traffic)" if "bt_independent_speedup_2t" in v else "")
            lines.append(f"     2-thread speed-up in the same rounds: an ideally parallel job "
                         f"{v['host_ideal_speedup_2t']:.2f} (this host's ceiling){twin}, SGBM_3WAY "
                         f"{v['sgbm_3way_speedup_2t']:.2f}, BT-DP {v['bt_speedup_2t']:.2f}")
    return "\n".join(lines)


def register(bsub) -> None:
    p = bsub.add_parser("depth", help="BT-DP vs OpenCV SGBM: time (1 and 2 threads) and accuracy on real pairs")
    p.add_argument("--pairs", default="motorcycle,aloe,cones", help="comma-separated pair names")
    p.add_argument("--widths", default="320,640", help="comma-separated widths, px")
    p.add_argument("--repeat", type=int, default=7, help="timed calls per method (median)")
    p.add_argument("--out", default="bench", help="folder for bench_depth.json and bench_depth.png")
    p.add_argument("--json", action="store_true", help="print the JSON report instead of the table")
    p.set_defaults(func=_run)


def _run(args) -> int:
    from casnav.errors import CasnavError

    try:
        widths = tuple(int(w) for w in args.widths.split(","))
    except ValueError:
        raise CasnavError(f"--widths must be comma-separated integers, got {args.widths!r}") from None
    report = run_bench(tuple(args.pairs.split(",")), widths, args.repeat, args.out)
    if args.json:
        print(json.dumps(report, indent=1))
    else:
        print(format_table(report))
        print(f"written: {Path(args.out) / 'bench_depth.json'}, {Path(args.out) / 'bench_depth.png'}")
    return 0
