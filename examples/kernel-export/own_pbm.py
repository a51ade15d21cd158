#!/usr/bin/python3
"""A population balance of its own, on a kernel exported by `granulate export-kernel` (docs/kernels.md).

Uses only numpy, scipy and h5py (Debian packages python3-numpy, python3-scipy, python3-h5py) and no code
of Granulate: it reads the exported HDF5 kernel (beta per pair, `--per-pair`), integrates the sectional
aggregation equation with the fixed-pivot method (Kumar & Ramkrishna 1996: each aggregate of volume v is
shared between the two pivots around it so that number and volume are kept; an aggregate beyond the top
edge leaves the grid; between the last pivot and the top edge it is kept as v / x_last particles on the
last pivot), from N0 particles in one class, and compares the zeroth moment with `granulate pbm`'s run on
the same kernel and start (pbm.h5). Writes a figure of both; the last line printed is
"max relative M0 difference: X".

usage: own_pbm.py KERNEL.h5 --number N0 --cls K --end T [--compare pbm.h5] [--png FILE]
"""
import argparse
import sys

import h5py
import numpy as np
from scipy.integrate import solve_ivp


def fixed_pivot_tables(edges, pivots):
    """Target pivot and share of each pair (j, q), q <= j, as the fixed-pivot method places v = x_j + x_q."""
    n = len(pivots)
    target = np.full((n, n), n, dtype=int)  # n: leaves the grid
    share = np.zeros((n, n))
    for j in range(n):
        for q in range(j + 1):
            v = pivots[j] + pivots[q]
            if v >= edges[-1]:
                continue
            cell = int(np.searchsorted(edges, v, side="right")) - 1  # edges[cell] <= v < edges[cell + 1]
            low = cell if v >= pivots[cell] else cell - 1
            if low + 1 >= n:
                target[j, q], share[j, q] = n - 1, v / pivots[n - 1]
            else:
                target[j, q] = low
                share[j, q] = (pivots[low + 1] - v) / (pivots[low + 1] - pivots[low])
    return target, share


def rhs_factory(beta, edges, pivots):
    n = len(pivots)
    target, share = fixed_pivot_tables(edges, pivots)

    def rhs(_t, N):
        d = np.zeros(n)
        for j in range(n):
            if N[j] == 0:
                continue
            for q in range(j + 1):
                w = (0.5 if j == q else 1.0) * beta[j, q] * N[j] * N[q]  # aggregation events per second
                d[j] -= w
                d[q] -= w
                t = target[j, q]
                if t >= n:
                    continue
                if t + 1 >= n:
                    d[t] += w * share[j, q]
                else:
                    d[t] += w * share[j, q]
                    d[t + 1] += w * (1 - share[j, q])
        return d

    return rhs


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("kernel")
    ap.add_argument("--number", type=float, required=True, help="initial number N0")
    ap.add_argument("--cls", type=int, required=True, help="class holding them (0-based)")
    ap.add_argument("--end", type=float, required=True, help="end time, s")
    ap.add_argument("--compare", help="pbm.h5 of granulate pbm on the same kernel and start")
    ap.add_argument("--png", help="figure to write")
    a = ap.parse_args()
    with h5py.File(a.kernel, "r") as f:
        if f.attrs.get("format", b"") not in (b"granulate-kernel", "granulate-kernel"):
            sys.exit(f"{a.kernel}: not an exported granulate kernel")
        unit = f.attrs["beta_unit"]
        unit = unit.decode() if isinstance(unit, bytes) else unit
        if not unit.startswith("1/s per pair"):
            sys.exit(f"{a.kernel}: beta is in {unit}; export it with --per-pair for numbers per compartment")
        beta = np.array(f["collision_frequency"])
        edges, pivots = np.array(f["edges"]), np.array(f["pivots"])
    n = len(pivots)
    if beta.shape != (n, n) or not np.allclose(beta, beta.T, rtol=1e-9, atol=0):
        sys.exit(f"{a.kernel}: beta must be a symmetric {n} x {n} matrix")
    N0 = np.zeros(n)
    N0[a.cls] = a.number
    times = np.linspace(0, a.end, 41)
    sol = solve_ivp(rhs_factory(beta, edges, pivots), (0, a.end), N0, method="LSODA", t_eval=times, rtol=1e-10, atol=1e-10 * a.number)
    if not sol.success:
        sys.exit("integration failed: " + sol.message)
    M0 = sol.y.sum(axis=0)
    print(f"{n} classes, beta from {a.kernel}; M0 from {a.number:g} to {M0[-1]:.6g} in {a.end:g} s")
    diff = float("nan")
    if a.compare:
        with h5py.File(a.compare, "r") as f:
            t_g = np.array(f["times"])
            M0_g = np.array(f["moments"])[:, 0, 0]
        M0_here = np.interp(t_g, sol.t, M0)
        # Compare at the granulate output times inside the span this script integrated.
        diff = float(np.max(np.abs(M0_here - M0_g) / M0_g))
        print(f"granulate pbm: M0 from {M0_g[0]:g} to {M0_g[-1]:.6g} at {len(t_g)} output times")
    if a.png:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(1, 2, figsize=(10, 4))
        ax[0].plot(sol.t, M0, label="own_pbm.py (scipy, fixed pivot)")
        if a.compare:
            ax[0].plot(t_g, M0_g, "o", ms=4, mfc="none", label="granulate pbm")
        ax[0].set_xlabel("t (s)")
        ax[0].set_ylabel("M0 (number)")
        ax[0].legend()
        ax[1].semilogx(pivots, sol.y[:, 0], "k:", label="t = 0")
        ax[1].semilogx(pivots, sol.y[:, -1], "k-", label=f"t = {a.end:g} s")
        ax[1].set_xlabel("solid volume pivot (m$^3$)")
        ax[1].set_ylabel("number per class")
        ax[1].legend()
        fig.tight_layout()
        fig.savefig(a.png, dpi=120)
        print(f"figure: {a.png}")
    print(f"max relative M0 difference: {diff:.3g}")


if __name__ == "__main__":
    main()
