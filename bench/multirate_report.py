#!/usr/bin/python3
"""Multi-rate stepping, accuracy against cost: the report of bench/multirate.sh.

For each scene and setting (simulation.bulk_steps N, several seeds each) it compares with the reference
(N = 1, the same seeds):
  - every SPEC §7 diagnostic of run.h5's time series, averaged over the early (0.2-0.35 s) and the late
    (0.35-0.5 s) half of the quick scenes' spray;
  - the water and binder balance errors (largest |error| over the run);
  - the coupling statistics of part 1 in kernels.h5 (the run's own compartments): beta of the 2 mm class
    pair in each compartment and the exchange rates, in the first (0.2-0.3 s) and the last (0.4-0.5 s)
    window.
A quantity passes when the setting's seed mean differs from the reference's seed mean by at most 2 sigma,
sigma being the reference's seed-to-seed standard deviation (the issue's criterion); z = difference / sigma
is printed beside it. A quantity that is zero in every reference seed (a rare event, no spread to compare
with) passes when the number of the setting's seeds in which it is not zero is consistent with none of the
reference's (two-sided Fisher exact test, p > 0.05). A balance passes below 1e-12. A setting passes when
every quantity of both scenes passes (a scene without reference runs leaves the verdict "not judged").
Wall times are the runs' own (bench/multirate.sh runs them two at a time, one thread each).

Writes OUT/multirate.md and OUT/multirate.csv; last line
  "multirate: fastest passing setting bulk_steps N (speed-up S x)", "multirate: no setting passes", or
  "multirate: not judged: no reference runs (bulk_steps 1) for SCENE".
Usage: multirate_report.py OUT [MORE ...]   (the runs of every folder, e.g. batches with other seeds made
       with the same binary; the report goes into OUT)
"""
import csv
import math
import os
import re
import sys
from collections import defaultdict

import h5py
import numpy as np
import yaml  # python3-yaml (scripts/install-deps.sh): the run's configured output interval

DIAGNOSTICS = [  # (run.h5 timeseries name, label); SPEC §7 and the list
    ("fraction_high_viscosity", "APIs of high viscosity (fraction)"),
    ("fraction_low_viscosity", "APIs of low viscosity (fraction)"),
    ("fraction_dry", "dry APIs (fraction)"),
    ("viscosity_mean", "mean viscosity of wet APIs (Pa s)"),
    ("liquid_external_fraction", "liquid on surfaces / sprayed"),
    ("liquid_internal_fraction", "liquid in pores / sprayed (penetration)"),
    ("liquid_droplets_fraction", "liquid in droplets / sprayed"),
    ("liquid_bridges_fraction", "liquid in bridges / sprayed"),
    ("bridges_per_api", "bridges per API"),
    ("collision_frequency_dry", "collisions of dry APIs (1/s)"),
    ("collision_frequency_low", "collisions of low-viscosity APIs (1/s)"),
    ("collision_frequency_high", "collisions of high-viscosity APIs (1/s)"),
    ("capillary_number_mean", "capillary number (mean)"),
    ("bridge_force_per_api", "bridge force per API (N)"),
    ("undissolved_binder_fraction", "undissolved binder (fraction)"),
    ("mean_speed", "mean speed (m/s)"),
    ("kinetic_energy", "kinetic energy (J)"),
    ("impeller_torque", "impeller torque (N m)"),
]
PHASES = {"early": (0.2, 0.35), "late": (0.35, 0.5 + 1e-9)}
BALANCES = ["water_balance_error", "binder_balance_error"]


def fisher_two_sided(k1, n1, k2, n2):
    """Two-sided Fisher exact test of equal rates, k1 of n1 against k2 of n2: the probability, given the
    margins, of a table at most as likely as the one seen."""
    K, N = k1 + k2, n1 + n2
    def prob(a):  # a of the K events in the first group
        return math.comb(n1, a) * math.comb(n2, K - a) / math.comb(N, K)
    p0 = prob(k1)
    return min(1.0, sum(prob(a) for a in range(max(0, K - n2), min(K, n1) + 1) if prob(a) <= p0 * (1 + 1e-9)))


def configured_interval(f):
    """output.interval of the run's own resolved configuration (run.h5 /config), in s."""
    cfg = f["config"][()]
    cfg = yaml.safe_load(cfg.decode() if isinstance(cfg, bytes) else cfg)
    interval = float(cfg["output"]["interval"])
    if not interval > 0:
        raise SystemExit(f"error: {f.filename}: output.interval = {interval} in /config; expected > 0")
    return interval


def run_quantities(path):
    """Every compared quantity of one run: {name: value}."""
    q = {}
    with h5py.File(os.path.join(path, "run.h5"), "r") as f:
        ts = f["timeseries"]
        t = ts["time"][()]
        # Each sample at its nominal output time k x output.interval: a run writes at the first step at or
        # after k x interval, so its times lie up to a step late, and which samples fall inside a phase's
        # bounds would then depend on the step (at bulk_steps 2 the spray's start sample, t = 0.2000020,
        # entered the early phase). The interval is the run's own configured one (run.h5 /config): an
        # interval estimated from the samples (their median spacing, 2026-12-21) is off by up to a step /
        # interval, which multiplied by k moved the phase bounds by a sample at some steps and not at others
        # (0.35003 at bulk_steps 1, 2, 8 fell out of the early phase, 0.34984 at 4 stayed in): a false bias
        # of 2-9 sigma at bulk_steps 3-4 only (docs/performance.md "The report's sample sets").
        interval = configured_interval(f)
        t = np.round(t / interval) * interval
        for name, _ in DIAGNOSTICS:
            if name not in ts:
                continue
            y = ts[name][()]
            for ph, (a, b) in PHASES.items():
                m = (t > a + 1e-9) & (t <= b + 1e-9)
                if m.any():
                    q[f"{name} ({ph})"] = float(np.mean(y[m]))
        for name in BALANCES:
            q[name] = float(np.max(np.abs(ts[name][()])))
    kp = os.path.join(path, "kernels.h5")
    if os.path.exists(kp):
        with h5py.File(kp, "r") as f:
            ws = sorted(f["windows"].keys())
            for label, w in (("first window", ws[0]), ("last window", ws[-1])):
                g = f["windows"][w]
                for c in sorted(k for k in g.keys() if re.fullmatch(r"c\d+", k)):
                    q[f"beta_11 {c} ({label})"] = float(g[c]["beta"][1, 1])
                ex = g["exchange"][()]
                for i in range(ex.shape[0]):
                    for j in range(ex.shape[1]):
                        if i != j:
                            q[f"exchange {i}->{j} ({label})"] = float(ex[i, j])
    return q


def main(folders):
    # The runs of every folder given (e.g. two batches with other seeds, made with the same binary), the
    # report written into the first.
    out = folders[0]
    walls, where = {}, {}
    for folder in folders:
        with open(os.path.join(folder, "walltimes.txt")) as f:
            for line in f:
                name, sec = line.split()
                if name in where:
                    sys.exit(f"error: run {name} is in both {where[name]} and {folder}; give each seed once")
                walls[name], where[name] = float(sec), folder
    runs = defaultdict(dict)  # (scene, N) -> seed -> quantities
    for name in sorted(walls):
        m = re.fullmatch(r"(.+)-n(\d+)-s(\d+)", name)
        scene, n, seed = m.group(1), int(m.group(2)), int(m.group(3))
        runs[(scene, n)][seed] = run_quantities(os.path.join(where[name], "runs", name))
    scenes = sorted({s for s, _ in runs})
    settings = sorted({n for _, n in runs})
    rows = []
    verdict = {}  # N -> passes (all scenes)
    speed = {}
    md = ["# Multi-rate stepping: accuracy against cost", "",
          f"Produced by `bench/multirate.sh` into {', '.join(f'`{x}`' for x in folders)}. Reference: bulk_steps 1 (every particle at 2.70734e-6 s). A quantity "
          "passes when the setting's seed mean is within 2 sigma of the reference's seed mean (sigma: the "
          "reference's seed-to-seed standard deviation); z = (setting - reference) / sigma. Balances: largest |error| "
          "over the run, passing below 1e-12. Wall time: median over the seeds, one thread, two runs at a time. "
          "(The difference of two n-seed means scatters by sqrt(2/n) sigma, 0.63 sigma at 5 seeds and 0.45 at 10, so "
          "|z| > 2 is more than 3.2 of its standard errors: a bias, not noise. A quantity that is zero in every "
          "reference seed is compared by the seeds in which it is not: k/n seeds and the two-sided Fisher exact "
          "test's p of equal rates, passing above 0.05.)", ""]
    for scene in scenes:
        ref = runs.get((scene, 1))
        if not ref:  # (a batch of settings alone: its reference is in another folder, to be named too)
            md += [f"## {scene}: no reference runs (bulk_steps 1) in the folders given; its settings are not judged", ""]
            continue
        seeds = sorted(ref)
        ref_wall = np.median([walls[f"{scene}-n1-s{s}"] for s in seeds])
        md += [f"## {scene} ({len(seeds)} seeds)", ""]
        header = "| quantity | reference mean | sigma |" + "".join(f" N={n} z |" for n in settings if n > 1)
        md += [header, "|" + "---|" * (3 + sum(1 for n in settings if n > 1))]
        names = sorted(set().union(*[set(v) for v in ref.values()]), key=lambda k: (k.startswith(("beta", "exchange")), k))
        fails = defaultdict(list)
        for qn in names:
            r = np.array([ref[s][qn] for s in seeds if qn in ref[s]])
            mu, sig = float(np.mean(r)), float(np.std(r, ddof=1)) if len(r) > 1 else 0.0
            # A quantity the seeds leave unchanged (e.g. the sprayed solution's viscosity, 0.05 Pa s on every
            # wet API) scatters by round-off only: its spread is floored at 1e-9 of its value.
            sig = max(sig, 1e-9 * abs(mu))
            line = f"| {qn} | {mu:.4g} | {sig:.3g} |"
            for n in settings:
                if n == 1:
                    continue
                got = runs.get((scene, n), {})
                v = np.array([got[s][qn] for s in sorted(got) if qn in got[s]])
                if len(v) == 0:
                    line += " - |"
                    continue
                m = float(np.mean(v))
                if qn in BALANCES:
                    ok = m < 1e-12
                    cell = f"{m:.1e}"
                elif mu == 0 and not np.any(r):
                    # Zero in every reference seed (a rare event: e.g. one API past 0.02 Pa s in the last
                    # samples of one DBA seed): no spread to compare with, so the seeds in which it happens
                    # are compared, by a two-sided Fisher exact test of equal rates at 5 %.
                    k = int(np.count_nonzero(v))
                    pv = fisher_two_sided(k, len(v), 0, len(r))
                    ok = pv > 0.05
                    cell = "0" if k == 0 else f"{k}/{len(v)} seeds (p {pv:.2f})"
                else:
                    d = m - mu
                    ok = abs(d) <= 2 * sig if sig > 0 else abs(d) <= 1e-12 * max(1.0, abs(mu))
                    cell = f"{d / sig:+.2f}" if sig > 0 else ("0" if ok else "inf")
                if not ok:
                    fails[n].append(qn)
                line += f" {cell}{'' if ok else ' FAIL'} |"
                rows.append({"scene": scene, "quantity": qn, "bulk_steps": n, "reference_mean": mu, "reference_sigma": sig,
                             "setting_mean": m, "passes": int(ok)})
            md.append(line)
        md += [""]
        for n in settings:
            if n == 1 or (scene, n) not in runs:
                continue
            w = np.median([walls[f"{scene}-n{n}-s{s}"] for s in sorted(runs[(scene, n)])])
            speed.setdefault(n, []).append(ref_wall / w)
            verdict[n] = verdict.get(n, True) and not fails[n]
            md.append(f"- bulk_steps {n}: wall {w:.0f} s against {ref_wall:.0f} s (x{ref_wall / w:.2f}); "
                      + ("every quantity within 2 sigma" if not fails[n] else f"{len(fails[n])} outside 2 sigma: " + ", ".join(fails[n])))
        md += [""]
    with open(os.path.join(out, "multirate.csv"), "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0].keys()) if rows else ["scene"])
        w.writeheader()
        w.writerows(rows)
    passing = [n for n in sorted(verdict) if verdict[n]]
    unjudged = [sc for sc in scenes if (sc, 1) not in runs]
    if unjudged:
        last = "multirate: not judged: no reference runs (bulk_steps 1) for " + ", ".join(unjudged)
    elif passing:
        n = max(passing)
        last = f"multirate: fastest passing setting bulk_steps {n} (speed-up {min(speed[n]):.2f} x)"
    else:
        last = "multirate: no setting passes"
    md += [last, ""]
    with open(os.path.join(out, "multirate.md"), "w") as f:
        f.write("\n".join(md))
    print("\n".join(md[:-2]))
    print(last)


if __name__ == "__main__":
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    main(sys.argv[1:])
