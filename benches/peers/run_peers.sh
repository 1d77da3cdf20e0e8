#!/usr/bin/env bash
# Peer benchmark driver: cpm (EFG, Gauss and nodal) vs LAMMPS SMD tlsph, 1 thread / 1 rank each,
# interleaved, 3 repetitions per configuration. Every run records the 1-minute load before and
# after it and its CPU time / wall time; a run is "contended" when CPU / wall < 0.95 (the one
# thread did not get its core) or the load before it was above 1.2 (another job was running).
# The summary at the end takes, per configuration, the best *uncontended* run and quotes the
# LAMMPS / cpm ratios from those only (or says that a configuration had none). See README.md.
#   CPM   : the cpm release binary            (default /work/dev/peers/cpm)
#   LMP   : a LAMMPS with MACHDYN             (default /work/dev/peers/venv/bin/lmp, PyPI wheel)
#   WORK  : scratch folder for outputs        (default /work/dev/peers/bench)
#   MPILIB: folder with libmpi.so.12 -> Debian libmpich.so.12 (the wheel's lmp links libmpi.so.12)
set -u
HERE="$(cd "$(dirname "$0")" && pwd)"
CPM="${CPM:-/work/dev/peers/cpm}"
LMP="${LMP:-/work/dev/peers/venv/bin/lmp}"
WORK="${WORK:-/work/dev/peers/bench}"
REPS="${REPS:-3}"
LMP_STEPS="${LMP_STEPS:-1000}"
mkdir -p "$WORK"
export RAYON_NUM_THREADS=1 OMP_NUM_THREADS=1
export LD_LIBRARY_PATH="${MPILIB:-/work/dev/peers/mpilib}${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"

wait_load() {   # wait (20 s at a time, WAIT_TRIES times, default 15: ~5 min) until the 1-minute load is <= 0.7
  local i l
  for i in $(seq 1 "${WAIT_TRIES:-15}"); do
    l=$(cut -d' ' -f1 /proc/loadavg)
    awk -v l="$l" 'BEGIN{exit !(l<=0.7)}' && break
    sleep 20
  done
  cut -d' ' -f1 /proc/loadavg
}

# timed OUTFILE CMD...: runs CMD, writes "wall_s cpu_s load1_after" to OUTFILE.
timed() {
  local f="$1"; shift
  python3 - "$f" "$@" <<'PY'
import resource, subprocess, sys, time
f, cmd = sys.argv[1], sys.argv[2:]
t0 = time.monotonic()
subprocess.run(cmd, check=False)
wall = time.monotonic() - t0
r = resource.getrusage(resource.RUSAGE_CHILDREN)
load = open("/proc/loadavg").read().split()[0]
open(f, "w").write(f"{wall:.3f} {r.ru_utime + r.ru_stime:.3f} {load}\n")
PY
}

RES="$WORK/results.tsv"
printf 'config\trep\tload1_before\tload1_after\tcpu_over_wall\tcontended\tns_per_particle_step\tloop_s\tsteps\tparticles\tdt_s\tneigh\n' > "$RES"
for rep in $(seq 1 "$REPS"); do
  for integ in gauss nodal; do
    if [ "$integ" = gauss ]; then end=1.6e-4; else end=4.0e-4; fi
    load=$(wait_load); out="$WORK/cpm_${integ}_$rep"
    timed "$WORK/time_cpm_${integ}_$rep" "$CPM" run "$HERE/cpm_plate_jc.toml" --out "$out" --force -q \
        --set "discretization.integration=\"$integ\"" --set "time.end=$end"
    python3 - "$out" "$integ" "$rep" "$load" "$WORK/time_cpm_${integ}_$rep" >> "$RES" <<'PY'
import json, sys
out, integ, rep, load, tf = sys.argv[1:]
wall, cpu, after = open(tf).read().split()
cw = float(cpu) / float(wall); busy = cw < 0.95 or float(load) > 1.2
t = json.load(open(out + "/timing.json")); s = json.load(open(out + "/summary.json")); sc = s["scene"]
print(f"cpm_{integ}\t{rep}\t{load}\t{after}\t{cw:.3f}\t{'yes' if busy else 'no'}\t{t['ns_per_particle_step']:.1f}\t{t['loop_seconds']:.3f}\t{s['steps']}\t{sc['particles']}\t{sc['dt']:.4e}\t"
      f"per_particle={sc['neighbours_per_particle']:.2f};per_point={sc['neighbours_per_point']:.2f}")
PY
  done
  load=$(wait_load); out="$WORK/lmp_$rep"; mkdir -p "$out"
  ( cd "$out" && timed "$WORK/time_lmp_$rep" "$LMP" -in "$HERE/lammps_smd_plate.in" -var nsteps "$LMP_STEPS" \
      -var thermo_every 250 -log log.lammps > screen.txt 2>&1 )
  python3 - "$out" "$rep" "$load" "$WORK/time_lmp_$rep" >> "$RES" <<'PY'
import re, sys
out, rep, load, tf = sys.argv[1:]
wall, cpu, after = open(tf).read().split()
cw = float(cpu) / float(wall); busy = cw < 0.95 or float(load) > 1.2
try:
    txt = open(out + "/log.lammps").read()
except OSError:
    sys.exit(f"lammps_tlsph rep {rep}: no log.lammps in {out} (is LMP={sys.argv[0]} a LAMMPS with MACHDYN?)")
m = re.search(r"Loop time of ([0-9.eE+-]+) on (\d+) procs for (\d+) steps with (\d+) atoms", txt)
X, P, N, M = float(m[1]), int(m[2]), int(m[3]), int(m[4])
nl = re.search(r"Ave neighs/atom = ([0-9.]+)", txt)[1]
tl = re.search(r"average # of neighbors/particle in group tlsph = ([0-9.]+)", txt)[1]
rows = re.findall(r"^\s+\d+\s+([0-9.eE+-]+)\s+[0-9.eE+-]+\s+[0-9.eE+-]+\s+[0-9.eE+-]+\s+[0-9.eE+-]+\s*$", txt, re.M)
dt_ms = float(rows[-1])
print(f"lammps_tlsph\t{rep}\t{load}\t{after}\t{cw:.3f}\t{'yes' if busy else 'no'}\t{X*1e9/(N*M):.1f}\t{X:.3f}\t{N}\t{M}\t{dt_ms*1e-3:.4e}\t"
      f"tlsph_partners={tl};neighlist_half_with_skin={nl}")
PY
done
cat "$RES"
# Summary from the uncontended runs only.
python3 - "$RES" <<'PY'
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1]), delimiter="\t"))
best = {}
for r in rows:
    if r["contended"] == "no":
        v = float(r["ns_per_particle_step"])
        best[r["config"]] = min(best.get(r["config"], v), v)
for c in sorted({r["config"] for r in rows}):
    n = sum(1 for r in rows if r["config"] == c)
    k = sum(1 for r in rows if r["config"] == c and r["contended"] == "no")
    print(f"{c}: {k} of {n} runs uncontended" + (f", best {best[c]:.1f} ns per particle-step" if c in best else " (no figure)"))
l = best.get("lammps_tlsph")
for c in ("cpm_gauss", "cpm_nodal"):
    if l and c in best:
        print(f"LAMMPS / {c} per particle-step: {l / best[c]:.2f}")
    else:
        print(f"LAMMPS / {c}: no ratio (a configuration had no uncontended run)")
PY
