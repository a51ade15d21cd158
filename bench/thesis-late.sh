#!/usr/bin/env bash
# The thesis' 44 s WBA and DBA runs (configs/wba.yaml, configs/dba.yaml) timed late in the spray, where the
# bed carries thousands of bridges (issue "Performance": measured on >= 4 s late in the spray, projected).
# bench/wet.sh times 0.05 s at the spray's start (tens of bridges): a lower bound. This times WINDOW s of
# simulated time from a checkpoint at or after START s, on THREADS threads, nothing else should run.
#
# Where the checkpoint comes from: --wba RUN / --dba RUN name run folders of those configurations (a full
# run under way, e.g. `granulate run configs/wba.yaml --out runs/wba`); the folder is copied, never
# touched. Without them the script first runs the configuration from t = 0 to START into OUT/SYS-approach
# (about an hour to 8 s on two cores) and reuses that folder on the next call. The window runs in
# OUT/SYS-window, a copy replaced at each call (the bench's scratch, never the run given).
#
# Prints per system the window (start, end, steps, wall time, particle-steps/s, bridges at both ends, the
# time split), the projection of the whole 44 s at the window's rate, and on its last line
#   thesis 44 s projected: WBA H h, DBA H h (late spray: W s windows from T s)
# The projection is 44 s x (window wall time / window length): the first 2 s (no spray, no bridges) run
# faster than that rate and the end of the spray (more bridges) may run slower; it is the measured rate
# late in the spray applied to the whole run, not a bound either way.
#
# Usage: bench/thesis-late.sh [--window 4] [--start 8] [--threads 2] [--wba RUN] [--dba RUN]
#        [--only wba|dba] [OUT]   (OUT default bench/out/thesis-late)
set -euo pipefail
cd "$(dirname "$0")/.."
window=4 start=8 threads=2 wba_src="" dba_src="" only="" out=bench/out/thesis-late
while [ $# -gt 0 ]; do
  case "$1" in
    --window) window="$2"; shift 2 ;;
    --start) start="$2"; shift 2 ;;
    --threads) threads="$2"; shift 2 ;;
    --wba) wba_src="$2"; shift 2 ;;
    --dba) dba_src="$2"; shift 2 ;;
    --only) only="$2"; shift 2 ;;
    -h|--help) sed -n '2,21p' "$0"; exit 0 ;;
    -*) echo "thesis-late.sh: unknown option $1" >&2; exit 2 ;;
    *) out="$1"; shift ;;
  esac
done
case "$only" in ""|wba|dba) ;; *) echo "thesis-late.sh: --only takes wba or dba, not '$only'" >&2; exit 2 ;; esac
scripts/build.sh > /dev/null
mkdir -p "$out"
bin="$out/granulate"
cp build/app/granulate "$bin"  # (a frozen copy: a rebuild while this runs changes nothing)
py=/usr/bin/python3

declare -A projected
for sys in wba dba; do
  [ -n "$only" ] && [ "$only" != "$sys" ] && { projected[$sys]="n/a"; continue; }
  cfg="configs/$sys.yaml"
  src_var="${sys}_src"
  src="${!src_var}"
  if [ -z "$src" ]; then
    src="$out/$sys-approach"
    if [ ! -f "$src/checkpoint.bin" ]; then
      echo "$sys: no run given (--$sys RUN): running $cfg from t = 0 to $start s into $src first (hours)"
      "$bin" run "$cfg" --out "$src" --end-time "$start" --threads "$threads" --quiet
    fi
  fi
  [ -f "$src/checkpoint.bin" ] && [ -f "$src/run.h5" ] || { echo "$sys: $src holds no checkpoint.bin and run.h5" >&2; exit 2; }
  win="$out/$sys-window"
  rm -rf "$win"
  cp -r "$src" "$win"
  # A checkpoint before START (a run given that is not that far yet): advanced to START first, untimed.
  # (An end time before the checkpoint is refused by the program, exit 2: then the window starts later.)
  if "$bin" run "$cfg" --resume "$win" --end-time "$start" --threads "$threads" --quiet > "$out/$sys-advance.txt" 2>&1; then
    echo "$sys: at t = $start s"
  elif ! grep -q "after end_time" "$out/$sys-advance.txt"; then
    cat "$out/$sys-advance.txt" >&2; exit 1
  fi
  mark=$(wc -l < "$win/run.log")
  w0=$(date +%s.%N)
  "$bin" run "$cfg" --resume "$win" --end-time "+$window" --threads "$threads" --quiet
  w1=$(date +%s.%N)
  seg=$(tail -n +"$((mark + 1))" "$win/run.log")
  from=$(sed -n 's/.*from the checkpoint at t = \([^ ]*\) s (step \([0-9]*\)).*/\1 \2/p' <<< "$seg" | tail -1)
  done_line=$(grep "done: t = " <<< "$seg" | tail -1)
  split=$(grep "time split" <<< "$seg" | tail -1 | sed 's/.*time split (s): //')
  wet=$(grep "wet model:" <<< "$seg" | tail -1 | sed 's/.*time (s): //')
  "$py" - "$sys" "$win/run.h5" "$w0" "$w1" "$from" "$done_line" "$split" "$wet" "$threads" > "$out/$sys.txt" <<'EOF'
import sys, re, h5py, numpy as np
sysname, h5, w0, w1, frm, done, split, wet, threads = sys.argv[1:]
wall = float(w1) - float(w0)
t_a = float(frm.split()[0])  # (the checkpoint's time; its step follows it in the log line)
m = re.search(r"done: t = ([0-9.e+-]+) s, (\d+) steps in .*\(([0-9.e+-]+) particle-steps/s\)", done)
t_b, steps, rate = float(m.group(1)), int(m.group(2)), float(m.group(3))
with h5py.File(h5, "r") as f:
    t = f["timeseries/time"][:]
    b = f["timeseries/bridges"][:]
    n = f["timeseries/particle_count"][:]
ia = int(np.argmin(abs(t - t_a)))
ib = int(np.argmin(abs(t - t_b)))
hours = 44.0 * wall / (t_b - t_a) / 3600
print(f"{sysname.upper()}: window t = {t_a:g} -> {t_b:g} s ({steps} steps) on {threads} threads: {wall:.0f} s wall, "
      f"{rate:.3g} particle-steps/s; bridges {int(b[ia])} -> {int(b[ib])} (mean {b[ia:ib+1].mean():.0f}), "
      f"particles {int(n[ia])} -> {int(n[ib])}")
print(f"{sysname.upper()}: time split (s): {split}; wet: {wet}")
print(f"{sysname.upper()}: 44 s at this rate: {hours:.1f} h ({wall / (t_b - t_a) / 60:.1f} min of wall time per simulated second)")
print(f"PROJECTED {hours:.1f}")
EOF
  grep -v "^PROJECTED" "$out/$sys.txt"
  projected[$sys]="$(sed -n 's/^PROJECTED //p' "$out/$sys.txt") h"
done
echo "thesis 44 s projected: WBA ${projected[wba]}, DBA ${projected[dba]} (late spray: $window s windows from $start s)"
