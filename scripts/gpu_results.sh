#!/usr/bin/env bash
# The GPU runs behind results/ and benchmarks/results/, batched for a 10-minute device call.
# Usage (repo root, wheels installed, $OUT set): bash scripts/gpu_results.sh A|M|S|L|B
# Trainings of one stage run as parallel processes sharing the GPU, so that their (CPU-bound)
# compilations overlap; benchmarks run afterwards, alone, so their timings are not shared.
set -u
export PYTHONUNBUFFERED=1 XLA_PYTHON_CLIENT_MEM_FRACTION=${MEM_FRACTION:-0.15}
nvidia-smi -L
LOGS=/tmp/logs; mkdir -p $LOGS
# $OUT takes at most 8 files: logs go into one, runs into one tarball.
trap 'for f in $LOGS/*.log; do echo "=== $f"; cat "$f"; done > "$OUT/logs.txt"' EXIT
sweep() {  # name timeout args...
  local name=$1 limit=$2; shift 2
  timeout -k 40 "$limit" python3 -m inforl_jax.sweep --out /tmp/runs --name "$name" --quiet \
    --checkpoint-every ${CKPT_EVERY:-10} "$@" > "$LOGS/$name.log" 2>&1
  echo "== $name rc=$?"; tail -6 "$LOGS/$name.log"
}
# Benchmarks run alone, with the whole GPU: no memory-fraction cap (a subshell keeps the export
# for the trainings that may follow).
bench() {  # timeout args... (benchmarks/throughput.py)
  local limit=$1; shift
  (unset XLA_PYTHON_CLIENT_MEM_FRACTION
   timeout "$limit" python3 benchmarks/throughput.py --out "$OUT" "$@" > "$LOGS/bench.log" 2>&1)
  echo "== bench rc=$?"; tail -8 "$LOGS/bench.log"
}
svs() {  # timeout (benchmarks/sweep_vs_separate.py, 8 seeds x 512 envs)
  (unset XLA_PYTHON_CLIENT_MEM_FRACTION
   timeout "$1" python3 benchmarks/sweep_vs_separate.py --out "$OUT" > "$LOGS/svs.log" 2>&1)
  echo "== svs rc=$?"; tail -4 "$LOGS/svs.log"
}
evalall() {  # timeout: evaluate every point of a previous call's tarball (.gpu_in/runs.tar.gz),
             # one process per sweep in parallel; the evaluated points come back as one tarball
  mkdir -p /tmp/ev && tar xzf .gpu_in/runs.tar.gz -C /tmp/ev || return
  for sw in /tmp/ev/packed/*/; do
    timeout "$1" bash -c 'for d in "$0"*/; do python3 -m inforl_jax.evaluate "$d" --quiet \
      && echo "evaluated $d"; done' "$sw" > "$LOGS/eval_$(basename "$sw").log" 2>&1 &
  done
  wait
  grep -h evaluated $LOGS/eval_*.log | wc -l
  tar czf "$OUT/evaluated.tar.gz" -C /tmp/ev packed; ls -la "$OUT/evaluated.tar.gz"
}
pack() {  # every point exported params-only (1/3 the size) plus the sweep tables, one tarball
  python3 - <<'PY'
import glob, os, shutil
from inforl_jax.export import export_run
for cfg in glob.glob("/tmp/runs/*/*/config.json"):
  src = os.path.dirname(cfg)
  dst = src.replace("/tmp/runs", "/tmp/packed")
  try:
    export_run(src, dst)
  except Exception as e:  # a point killed before its first checkpoint
    print("not exported:", src, type(e).__name__, e)
for f in glob.glob("/tmp/runs/*/sweep.*"):
  os.makedirs(os.path.dirname(f.replace("/tmp/runs", "/tmp/packed")), exist_ok=True)
  shutil.copy2(f, f.replace("/tmp/runs", "/tmp/packed"))
PY
  tar czf "$OUT/runs.tar.gz" -C /tmp packed; ls -la "$OUT/runs.tar.gz"
}
benchmarks_c2() {
  bench 190 --env humanoid_speed fetch_reach_2goal
  (unset XLA_PYTHON_CLIENT_MEM_FRACTION
   timeout 80 python3 benchmarks/throughput.py --out "$OUT" --env ant_direction \
     --tag scaling --skip brax ours0 --scaling 512 4096 16384 > "$LOGS/scaling.log" 2>&1)
  echo "== scaling rc=$?"; tail -12 "$LOGS/scaling.log"
}
case "$1" in
  A)
    sweep ant 220 --env ant_direction --total-steps 30000000 --posterior-weights 0 1 5 &
    sweep walker 220 --env walker2d_speed --total-steps 30000000 --posterior-weights 0 1 5 &
    for n in 2 3 4; do
      sweep fetch$n 220 --env fetch_reach_${n}goal --total-steps 6000000 --posterior-weights 0 1 &
    done
    wait
    pack
    bench 180 --env ant_direction --num-envs 4096
    svs 130
    ;;
  M)  # a ~8-minute call: the sweep measurement first (it is small), then short trainings of five
      # envs, then the ant benchmark alone; what a cut-off call loses first is the benchmark
    svs 100
    sweep ant 180 --env ant_direction --total-steps 30000000 --posterior-weights 0 5 &
    sweep walker 180 --env walker2d_speed --total-steps 30000000 --posterior-weights 0 5 &
    for n in 2 3 4; do
      sweep fetch$n 180 --env fetch_reach_${n}goal --total-steps 5000000 --posterior-weights 0 1 &
    done
    wait
    pack
    bench 150 --env ant_direction --num-envs 4096
    ;;
  S)  # the two benchmarks alone, for a call of ~5 minutes
    svs 100
    bench 170 --env ant_direction --num-envs 4096
    ;;
  L)  # what fits a short lease: lambda 0 against one lambda, then our throughput against raw
    sweep ant 170 --env ant_direction --posterior-weights 0 5 &
    sweep walker 170 --env walker2d_speed --posterior-weights 0 5 &
    sweep fetch2 170 --env fetch_reach_2goal --total-steps 6000000 --posterior-weights 0 1 &
    wait
    pack
    bench 75 --env ant_direction --num-envs 4096 --skip brax ours0
    ;;
  B)
    sweep humanoid 330 --env humanoid_speed --total-steps 60000000 --posterior-weights 0 3 &
    wait
    pack
    bench 220 --env humanoid_speed fetch_reach_2goal
    ;;
  C1)  # a 10-minute call: the sweep measurement alone, then every env's trainings in parallel,
       # each as long as the call allows (TRAIN_S seconds, then SIGTERM: it checkpoints and stops)
    svs 150
    for e in "ant ant_direction 0 1 5" "walker walker2d_speed 0 1 5" "humanoid humanoid_speed 0 3"; do
      set -- $e
      sweep $1 ${TRAIN_S:-360} --env $2 --total-steps 200000000 --posterior-weights ${@:3} &
    done
    for n in 4; do  # fetch_reach_2goal and 3goal: trained on the CPU (results/)
      sweep fetch$n ${TRAIN_S:-360} --env fetch_reach_${n}goal --total-steps 20000000 --posterior-weights 0 1 &
    done
    wait
    pack
    ;;
  C2)  # a 5-minute call of benchmarks alone: humanoid and Fetch against Brax, then the num_envs
       # scaling of raw MJX against ours on ant
       # (stage E evaluates a call's trainings on the GPU instead of this machine's CPU)
    benchmarks_c2
    ;;
  D)  # a 7-minute call of the benchmarks alone: C1's sweep measurement, then C2
    svs 140
    benchmarks_c2
    ;;
  E) evalall 150 ;;
esac
ls -la "$OUT"
