#!/bin/bash
# Two-thread speed-up of cpm on the peer plate (cpm_plate_jc.toml): 1 and 2
# threads interleaved, Gauss and nodal, REPS repetitions; each run starts
# once the 1-minute load is <= 0.7 (up to 5 minutes). Prints one line per
# run: load before, wall / user / sys seconds, ns per particle-step
# (timing.json), load after. docs/performance.md quotes its output.
#   CPM  : the cpm release binary (default target/release/cpm)
#   WORK : scratch folder (default /tmp/cpm_two_threads)
set -u
HERE="$(cd "$(dirname "$0")" && pwd)"
CPM="${CPM:-$HERE/../../target/release/cpm}"
WORK="${WORK:-/tmp/cpm_two_threads}"
REPS="${REPS:-3}"
mkdir -p "$WORK"
wait_load() {
  for _ in $(seq 1 20); do
    l=$(cut -d' ' -f1 /proc/loadavg)
    awk -v l="$l" 'BEGIN{exit !(l<=0.7)}' && break
    sleep 15
  done
  cut -d' ' -f1 /proc/loadavg
}
for rep in $(seq 1 "$REPS"); do
  for integ in gauss nodal; do
    if [ "$integ" = gauss ]; then end=1.6e-4; else end=4.0e-4; fi
    for th in 1 2; do
      l=$(wait_load)
      out="$WORK/run_${integ}_$th"
      r=$( { RAYON_NUM_THREADS=$th /usr/bin/time -f "%e %U %S" "$CPM" run "$HERE/cpm_plate_jc.toml" \
             --force --out "$out" -q --set "discretization.integration=\"$integ\"" \
             --set "time.end=$end" > /dev/null; } 2>&1 | tail -1)
      ns=$(python3 -c "import json,sys; print(round(json.load(open(sys.argv[1]))['ns_per_particle_step'], 1))" "$out/timing.json")
      echo "rep $rep $integ threads $th load_before $l wall_user_sys $r ns_per_particle_step $ns load_after $(cut -d' ' -f1 /proc/loadavg)"
    done
  done
done
