#!/usr/bin/env bash
# Granulate side by side with LIGGGHTS 3.8 on the same scene (issue "Performance"; docs/performance.md
# "Side by side with LIGGGHTS"). Installs LIGGGHTS from the Debian package if it is missing, then:
#   1. settles the dry-mix bed (configs/dry-mix.yaml: 5180 API + 278 binder spheres, r = 2 mm, table 2.4
#      materials, steel walls) for 0.2 s in the generated granulator with the bowl and lid as a triangle
#      mesh (granulator.bowl_contact: mesh), the impeller at rest, and exports bowl.stl and impeller.stl;
#   2. loads that bed into both codes (granulate: particles.from_file run.h5; LIGGGHTS: read_data of the
#      same positions and velocities, bench/liggghts.py) with the same two STL files as walls (the
#      impeller turning at 443 rpm from t = 0), Hertz-Mindlin with tangential history and constant-
#      directional-torque rolling friction, dt = 1e-5 s, skin 0.5 mm, gravity 9.81 m/s^2;
#   3. runs TIME s (default 0.3) in each code alternately, ROUNDS times (default 3): granulate 1 thread,
#      LIGGGHTS 1 process, granulate 2 threads, LIGGGHTS mpirun -np 2;
#   4. prints the table (median particle-steps/s of each; window means of kinetic energy, mean speed and
#      impeller torque) and the last line
#        liggghts ratio: dry R (2 threads), R1 (1 thread); wet W (2 threads)
# The same material data in both codes: E = 2 G (1 + nu) from the shear moduli (LIGGGHTS takes Young's
# modulus), restitution 0.575, sliding friction 0.176 for every pair and the walls. Rolling friction: our
# torque is mu_r F_n,el R_i on each sphere (EDEM type A, docs/physics.md); LIGGGHTS' cdt uses
# R_i R_j / (R_i + R_j) between particles (R at walls), so it gets 2 mu_r between equal spheres (0.02) and
# mu_r at the walls (0.01): the same torque. Differences that stay: our Coulomb cap uses the elastic normal
# force (LIGGGHTS: the total), our rolling moment cannot reverse the relative rotation within a step.
# The wet variant: the same settled bed with a uniform surface film of FILM x each sphere's volume (water:
# surface tension 0.0741 N/m, viscosity 8.9e-4 Pa s, density 1000 kg/m^3, contact angle 1.0487 rad), pair
# bridges only (LIGGGHTS 3.8's cohesion models take no walls: liquid.wall_bridges false here), no
# penetration (washburn_constant 0) and the viscous forces at every capillary number; LIGGGHTS with
# `cohesion easo/capillary/viscous`. How its inputs are matched to ours (its source, 3.8): the bridge volume
# is Shi & McCarthy's as ours and the rupture distance Lian's as ours if surfaceLiquidContentInitial is the
# film's volume over the sphere's (its code scales the volume by 1000 and the distance by 0.1 = 1000^(-1/3);
# read as a per cent, as its manual says, every bridge would hold 100x the liquid); its effective contact
# angle is 0.5 theta_i theta_j (a product), so each type gets sqrt(2 x 1.0487) rad = 82.98 deg; its
# neighbour cut-off is maxSeparationDistanceRatio x the radius (1.15: a 0.6 mm gap, beyond the 0.54 mm
# rupture distance of the default film). The capillary (ours: SPEC section 4; its: Soulie) and viscous
# (ours: lubrication + Goldman; its: Nase at a fixed minimum separation) laws differ: the bench compares
# cost and reports both; bridges: ours counted, LIGGGHTS' not exposed (pairs within the rupture distance
# at the end, from a dump, bound it). Wet runs: 2 threads / 2 processes, alternately, ROUNDS times.
# usage: bench/compare-liggghts.sh [--time T] [--rounds N] [--settle S] [--bowl-segments B] [--film F] [--no-wet] [OUT]
#        (defaults 0.3, 3, 0.2, 72 (4 B triangles in bowl and lid), 0.01, bench/out/liggghts; a short --settle and --time only check the pipeline)
set -euo pipefail
cd "$(dirname "$0")/.."
time_s=0.3 rounds=3 settle=0.2 segments=72 film=0.01 wet=1
while [ $# -gt 0 ]; do
  case $1 in
    --film) film=$2; shift 2 ;;
    --no-wet) wet=0; shift ;;
    --time) time_s=$2; shift 2 ;;
    --rounds) rounds=$2; shift 2 ;;
    --settle) settle=$2; shift 2 ;;
    --bowl-segments) segments=$2; shift 2 ;;
    -*) echo "bench/compare-liggghts.sh: unknown option $1" >&2; exit 2 ;;
    *) break ;;
  esac
done
out=${1:-bench/out/liggghts}
if ! command -v liggghts > /dev/null; then
  echo "installing LIGGGHTS 3.8 (Debian package liggghts)" >&2
  sudo=""; [ "$(id -u)" = 0 ] || sudo=sudo
  $sudo apt-get update -qq && DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq liggghts > /dev/null
fi
[ -x build/app/granulate ] || scripts/build.sh > /dev/null
if [ -e "$out" ]; then echo "bench/compare-liggghts.sh: $out exists (remove it, or name another OUT)" >&2; exit 2; fi
mkdir -p "$out"
cp build/app/granulate "$out/granulate"
bin=$(realpath "$out")/granulate
steps=$(/usr/bin/python3 -c "print(round($time_s / 1e-5))")

# 1. The shared bed: dry-mix's insertion and materials, the mesh bowl, the impeller at rest, SETTLE s.
sed -e "s/^  end_time: .*/  end_time: $settle/" -e "s/^  lid: true/  lid: true\n  bowl_contact: mesh\n  bowl_segments: $segments/" \
    -e 's/^    start_time: 0.2 .*/    start_time: 1.0e9/' -e "s/^  interval: 0.01/  interval: $settle/" \
    -e 's/^  checkpoint_interval: .*/  checkpoint_interval: 0/' configs/dry-mix.yaml > "$out/settle.yaml"
echo "settling the bed ($settle s, 2 threads)" >&2
OMP_NUM_THREADS=2 "$bin" run "$out/settle.yaml" --out "$out/settle" --quiet > "$out/settle.out" 2>&1 ||
  { echo "settling failed: $out/settle.out" >&2; exit 1; }
/usr/bin/python3 bench/liggghts.py data "$out/settle/run.h5" "$out/bed.data"

# 2a. granulate's scene: the same granulator (its meshes are the exported STL files), the settled bed.
cat > "$out/granulate-dry.yaml" <<EOF
# bench/compare-liggghts.sh: the settled dry-mix bed, $time_s s at 443 rpm (the LIGGGHTS side: in.dry)
simulation: {end_time: $time_s, timestep: 1.0e-5, seed: 2024}
materials:
  - {name: api, density: 1557, shear_modulus: 1.0e6, poisson_ratio: 0.3, radius: 0.002}
  - {name: binder, density: 1210, shear_modulus: 1.0e6, poisson_ratio: 0.33, radius: 0.002}
interactions:
  default: {restitution: 0.575, sliding_friction: 0.176, rolling_friction: 0.01}
neighbor: {skin: 0.0005}
granulator:
  bowl_radius: 0.062
  bowl_height: 0.083
  lid: true
  bowl_contact: mesh
  bowl_segments: $segments
  export_stl: false
  impeller: {tip_radius: 0.05256, clearance: 0.008, rpm: 443, start_time: 0}
particles:
  from_file:
    - file: settle/run.h5
output: {interval: 0.01, snapshots: false, checkpoint_interval: 0}
EOF

# 2b. LIGGGHTS' scene. Types: 1 api, 2 binder, 3 steel (walls).
E=$(/usr/bin/python3 -c "print(' '.join('%.10g' % (2 * g * (1 + n)) for g, n in ((1e6, 0.3), (1e6, 0.33), (7.9e10, 0.3))))")
period=$(/usr/bin/python3 -c "print('%.10g' % (60 / 443))")
cat > "$out/in.dry" <<EOF
# bench/compare-liggghts.sh: the settled dry-mix bed, $time_s s at 443 rpm (the granulate side: granulate-dry.yaml)
atom_style granular
atom_modify map array
boundary f f f
newton off
communicate single vel yes
units si
processors * * 1
read_data ../bed.data
neighbor 0.0005 bin
neigh_modify delay 0
soft_particles yes
hard_particles yes
fix m1 all property/global youngsModulus peratomtype $E
fix m2 all property/global poissonsRatio peratomtype 0.3 0.33 0.3
fix m3 all property/global coefficientRestitution peratomtypepair 3 0.575 0.575 0.575 0.575 0.575 0.575 0.575 0.575 0.575
fix m4 all property/global coefficientFriction peratomtypepair 3 0.176 0.176 0.176 0.176 0.176 0.176 0.176 0.176 0.176
fix m5 all property/global coefficientRollingFriction peratomtypepair 3 0.02 0.02 0.01 0.02 0.02 0.01 0.01 0.01 0.01
pair_style gran model hertz tangential history rolling_friction cdt
pair_coeff * *
timestep 1.0e-5
fix gravi all gravity 9.81 vector 0.0 0.0 -1.0
fix bowl all mesh/surface file ../bowl.stl type 3
fix imp all mesh/surface/stress file ../impeller.stl type 3 reference_point 0.0 0.0 0.0
fix walls all wall/gran model hertz tangential history rolling_friction cdt mesh n_meshes 2 meshes bowl imp
fix spin all move/mesh mesh imp rotate origin 0.0 0.0 0.0 axis 0.0 0.0 1.0 period $period
fix integr all nve/sphere
variable spd atom sqrt(vx*vx+vy*vy+vz*vz)
compute ms all reduce ave v_spd
compute kin all ke
thermo_style custom step atoms c_kin c_ms f_imp[6]
thermo 1000
thermo_modify lost ignore norm no
run $steps
EOF
# 2c. The wet variant of both (the film as a liquid mass per sphere for granulate: rho_l x FILM x volume).
mfilm=$(/usr/bin/python3 -c "import math; print('%.10g' % (1000 * $film * 4 / 3 * math.pi * 0.002 ** 3))")
ca=$(/usr/bin/python3 -c "import math; print('%.6g' % (math.degrees(math.sqrt(2 * 1.0487))))")
sed -e "s|^# bench/compare-liggghts.sh: the settled dry-mix bed.*|# bench/compare-liggghts.sh: the settled dry-mix bed with a film of $film x the volume, $time_s s at 443 rpm (the LIGGGHTS side: in.wet)|" \
    -e 's|^  - {name: api, density: 1557, |  - {name: api, kind: api, washburn_constant: 0, density: 1557, |' \
    -e 's|^  - {name: binder, density: 1210, |  - {name: binder, kind: api, washburn_constant: 0, density: 1210, |' \
    -e "s|^    - file: settle/run.h5|    - {file: settle/run.h5, liquid: $mfilm}|" \
    -e "s|^output: {interval: 0.01, snapshots: false, checkpoint_interval: 0}|output: {interval: 0.01, snapshots: true, snapshot_interval: $time_s, checkpoint_interval: 0}|" "$out/granulate-dry.yaml" > "$out/granulate-wet.yaml"
echo "liquid: {density: 1000, contact_angle: 1.0487, wall_bridges: false, viscous_capillary_number: 0}" >> "$out/granulate-wet.yaml"
sed -e "s|^# bench/compare-liggghts.sh: the settled dry-mix bed.*|# bench/compare-liggghts.sh: the settled dry-mix bed with a film of $film x the volume, $time_s s at 443 rpm (the granulate side: granulate-wet.yaml)|" \
    -e "s|^pair_style gran model hertz tangential history rolling_friction cdt|pair_style gran model hertz tangential history cohesion easo/capillary/viscous rolling_friction cdt|" \
    -e "s|^run $steps|run $steps\nwrite_dump all custom end.dump id type radius x y z modify sort id|" \
    "$out/in.dry" > "$out/in.wet"
sed -i "s|^fix m5 all|fix w1 all property/global surfaceLiquidContentInitial scalar $film\nfix w2 all property/global surfaceTension scalar 0.0741\nfix w3 all property/global fluidViscosity scalar 8.9e-4\nfix w4 all property/global contactAngle peratomtype $ca $ca $ca\nfix w5 all property/global minSeparationDistanceRatio scalar 1.01\nfix w6 all property/global maxSeparationDistanceRatio scalar 1.15\nfix m5 all|" "$out/in.wet"
# ASCII copies for LIGGGHTS (its reader takes a binary STL for text; granulate reads either and builds the
# same meshes from its granulator section).
for m in bowl impeller; do /usr/bin/python3 bench/liggghts.py stl-ascii "$out/settle/$m.stl" "$out/$m.stl"; done

# 3. Alternating runs.
run_granulate() {  # THREADS ROUND
  local d=$out/granulate-dry-$1-r$2
  OMP_NUM_THREADS=$1 "$bin" run "$out/granulate-dry.yaml" --out "$d" > "$d.out" 2>&1 || echo "granulate ($1 threads, round $2) failed: $d.out" >&2
  grep -h "^.*done:" "$d.out" | sed "s|^|granulate $1 thread(s), round $2: |" >&2 || true
}
run_liggghts() {  # PROCESSES ROUND [CASE]
  local case=${3:-dry}
  local d=$out/liggghts-$case-$1-r$2
  mkdir -p "$d"
  if [ "$1" = 1 ]; then
    (cd "$d" && OMP_NUM_THREADS=1 liggghts -in "../in.$case" -log log.liggghts -echo none > screen.txt 2>&1) || echo "LIGGGHTS ($case, 1 process, round $2) failed: $d/log.liggghts" >&2
  else
    (cd "$d" && OMP_NUM_THREADS=1 mpirun --allow-run-as-root --oversubscribe -np "$1" liggghts -in "../in.$case" -log log.liggghts -echo none > screen.txt 2>&1) ||
      echo "LIGGGHTS ($case, $1 processes, round $2) failed: $d/log.liggghts" >&2
  fi
  grep -h "^Loop time" "$d/log.liggghts" | sed "s|^|LIGGGHTS $case $1 process(es), round $2: |" >&2 || true
}
run_granulate_wet() {  # THREADS ROUND
  local d=$out/granulate-wet-$1-r$2
  OMP_NUM_THREADS=$1 "$bin" run "$out/granulate-wet.yaml" --out "$d" > "$d.out" 2>&1 || echo "granulate (wet, $1 threads, round $2) failed: $d.out" >&2
  grep -h "^.*done:" "$d.out" | sed "s|^|granulate wet $1 thread(s), round $2: |" >&2 || true
}
for k in $(seq 1 "$rounds"); do
  run_granulate 1 "$k"
  run_liggghts 1 "$k"
  run_granulate 2 "$k"
  run_liggghts 2 "$k"
done
if [ "$wet" = 1 ]; then
  for k in $(seq 1 "$rounds"); do
    run_granulate_wet 2 "$k"
    run_liggghts 2 "$k" wet
  done
fi
/usr/bin/python3 bench/liggghts.py report "$out" | tee "$out/report.md"
