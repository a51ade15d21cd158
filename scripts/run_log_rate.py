#!/usr/bin/python3
"""Wall time per simulated second of a DEM run, read from its run.log (docs/output.md), segment by segment.

A long run (the thesis' 44 s scenes) is run in pieces: resumed segments, on different thread counts, with
pauses. This reads the time-stamped progress lines ("t = T / END s ...") and the segment headers
("granulate running|resuming", "N threads", "from the checkpoint at t = T s"), and prints for each
segment and for each BIN seconds of simulated time the wall minutes per simulated second. A gap between
two progress lines longer than --gap seconds (a paused or stopped process) is left out of the wall time
and counted separately, so the rates are those of the running process.

Usage: scripts/run_log_rate.py RUN_DIR|run.log [--bin 1.0] [--gap 30] [--end 44]
The last line projects the wall time to --end s from the last segment's rate ("at the last rate").
"""
import argparse
import datetime
import os
import re
import sys


def parse(path):
    stamp = re.compile(r"^(\d{4}-\d\d-\d\d \d\d:\d\d:\d\d) (.*)$")
    prog = re.compile(r"^t = ([0-9.eE+-]+) / ([0-9.eE+-]+) s")
    segments = []
    with open(path) as f:
        for line in f:
            m = stamp.match(line.rstrip("\n"))
            if not m:
                continue
            when = datetime.datetime.strptime(m.group(1), "%Y-%m-%d %H:%M:%S")
            text = m.group(2)
            if text.startswith("granulate running") or text.startswith("granulate resuming"):
                segments.append({"start": when, "kind": text.split()[1], "threads": "?", "from": None, "points": []})
                continue
            if not segments:
                continue
            seg = segments[-1]
            th = re.match(r"\d+ particles, \d+ walls, (\d+) threads", text)
            if th:
                seg["threads"] = th.group(1)
            fr = re.match(r"from the checkpoint at t = ([0-9.eE+-]+) s", text)
            if fr:
                seg["from"] = float(fr.group(1))
            pm = prog.match(text)
            if pm:
                seg["points"].append((when, float(pm.group(1))))
    return segments


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("run")
    ap.add_argument("--bin", type=float, default=1.0, help="simulated seconds per row of the table")
    ap.add_argument("--gap", type=float, default=30.0, help="wall seconds between progress lines counted as a pause")
    ap.add_argument("--end", type=float, default=None, help="simulated end time to project to (default: the run's)")
    a = ap.parse_args()
    path = os.path.join(a.run, "run.log") if os.path.isdir(a.run) else a.run
    if not os.path.exists(path):
        sys.exit(f"run_log_rate.py: {path} does not exist")
    segments = parse(path)
    if not segments:
        sys.exit(f"run_log_rate.py: {path} holds no 'granulate running/resuming' line")
    last_rate = None
    t_last = 0.0
    print(f"{'segment':>7} {'threads':>7} {'t from':>8} {'t to':>8} {'wall (min)':>10} {'paused (min)':>12} {'min / s':>8}")
    rows = []
    for k, seg in enumerate(segments):
        pts = seg["points"]
        if len(pts) < 2:
            continue
        run = paused = span = 0.0
        for (w0, t0), (w1, t1) in zip(pts, pts[1:]):
            dw = (w1 - w0).total_seconds()
            if dw > a.gap:  # (the simulated time of a pause's interval is left out with its wall time)
                paused += dw
                continue
            run += dw
            span += t1 - t0
            rows.append((t0, t1, dw, seg["threads"]))
        t_from = seg["from"] if seg["from"] is not None else pts[0][1]
        rate = run / 60 / span if span > 0 else float("nan")
        print(f"{k + 1:>7} {seg['threads']:>7} {t_from:>8.3f} {pts[-1][1]:>8.3f} {run / 60:>10.1f} {paused / 60:>12.1f} {rate:>8.2f}")
        last_rate = rate
        t_last = pts[-1][1]
    # Per simulated bin (all segments; overlapping re-runs of the same interval counted where they ran last).
    bins = {}
    for t0, t1, dw, th in rows:
        b = int(t0 // a.bin)
        bins.setdefault((b, th), [0.0, 0.0])
        bins[(b, th)][0] += dw
        bins[(b, th)][1] += t1 - t0
    print(f"\n{'t (s)':>13} {'threads':>7} {'min / s':>8}")
    for (b, th) in sorted(bins):
        w, s = bins[(b, th)]
        if s > 0:
            print(f"{b * a.bin:>6.1f}-{(b + 1) * a.bin:<6.1f} {th:>7} {w / 60 / s:>8.2f}")
    end = a.end
    if end is None:
        m = re.search(r"/ ([0-9.eE+-]+) s", open(path).read().split("t = ")[-1])
        end = float(m.group(1)) if m else t_last
    if last_rate is not None and end > t_last:
        print(f"\nat the last rate ({last_rate:.2f} min per simulated s): {(end - t_last) * last_rate / 60:.1f} h more to t = {end:g} s")


if __name__ == "__main__":
    main()
