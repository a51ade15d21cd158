#!/usr/bin/python3
"""Fuzz smoke test: mutated copies of the shipped configurations through `granulate check` and, for the
population balances, `granulate pbm`. Every outcome must be a clean exit (0, 2, 3 or 4; 130 is not
expected): a signal, an internal error (1) or a hang past the time limit fails the script.

usage: scripts/fuzz_smoke.py BINARY [--cases N] [--seed S] [--timeout T]
Deterministic for a given seed; run by scripts/sanitize.sh under AddressSanitizer + UBSan.
"""
import argparse
import glob
import os
import random
import re
import shutil
import subprocess
import sys
import tempfile

EXTREMES = ["0", "-1", "-0.0", "1e308", "-1e308", "1e-300", "5e-324", "nan", ".inf", "-.inf", "1e400", "''", "[]", "{}",
            "[1, 2]", "null", "true", "x" * 5000, "18446744073709551616", "-9223372036854775809", "1.23xyz", "0x10", "1e9"]
NUMBER = re.compile(r"(?<![\w.])-?\d+(\.\d+)?([eE][-+]?\d+)?(?![\w.])")


def mutate(text, rng):
    lines = text.splitlines()
    for _ in range(rng.randint(1, 3)):
        kind = rng.random()
        if not lines:
            break
        k = rng.randrange(len(lines))
        if kind < 0.55:  # replace one number by an extreme value
            nums = list(NUMBER.finditer(lines[k]))
            if nums:
                m = rng.choice(nums)
                lines[k] = lines[k][:m.start()] + rng.choice(EXTREMES) + lines[k][m.end():]
        elif kind < 0.7:  # drop a line
            del lines[k]
        elif kind < 0.8:  # duplicate a line (duplicate keys)
            lines.insert(k, lines[k])
        elif kind < 0.9:  # scale a number by a large factor
            nums = list(NUMBER.finditer(lines[k]))
            if nums:
                m = rng.choice(nums)
                lines[k] = lines[k][:m.start()] + repr(float(m.group(0)) * rng.choice([1e-30, 1e-6, 1e6, 1e30])) + lines[k][m.end():]
        else:  # break the structure
            lines[k] = rng.choice(["---", "  - ", ": :", "\t", "key_that_does_not_exist: 1", lines[k][: len(lines[k]) // 2]])
    return "\n".join(lines) + "\n"


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("binary")
    ap.add_argument("--cases", type=int, default=120)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--timeout", type=float, default=60)
    a = ap.parse_args()
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    sources = sorted(glob.glob(os.path.join(root, "configs", "*.yaml")) + glob.glob(os.path.join(root, "examples", "*.yaml")))
    rng = random.Random(a.seed)
    work = tempfile.mkdtemp(prefix="granulate-fuzz-")
    bad = []
    counts = {}
    for case in range(a.cases):
        src = rng.choice(sources)
        text = mutate(open(src).read(), rng)
        path = os.path.join(work, f"case{case:04d}.yaml")
        with open(path, "w") as f:
            f.write(text)
        if os.path.dirname(src).endswith("examples"):  # relative file names (STL meshes) resolve there
            for extra in glob.glob(os.path.join(os.path.dirname(src), "*.stl")):
                shutil.copy(extra, work)
        commands = [["check", path]]
        if "pbm" in os.path.basename(src):
            commands.append(["pbm", path, "--out", os.path.join(work, f"out{case:04d}")])
        for cmd in commands:
            try:
                r = subprocess.run([a.binary] + cmd, capture_output=True, text=True, timeout=a.timeout)
                code = r.returncode
                tail = (r.stderr or "")[-600:]
            except subprocess.TimeoutExpired:
                code, tail = "timeout", ""
            counts[code] = counts.get(code, 0) + 1
            if code not in (0, 2, 3, 4):
                bad.append((case, os.path.basename(src), cmd[0], code, tail))
    shutil.rmtree(work, ignore_errors=True)
    print("fuzz smoke: %d cases, exit codes %s" % (a.cases, dict(sorted(counts.items(), key=str))))
    for case, src, cmd, code, tail in bad:
        print(f"FAILED case {case} ({src}, {cmd}): exit {code}\n{tail}")
    passed = sum(v for k, v in counts.items() if k in (0, 2, 3, 4))
    print(f"{passed} passed, {len(bad)} failed")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
