#!/usr/bin/env bash
# The GPU runs behind results/ and benchmarks/results/, batched for a 10-minute device call.
# Usage (repo root, wheels installed, $OUT set): bash scripts/gpu_results.sh STAGE...
# (C1 C2 C3 C4 G B U P R S E)
# Trainings of one stage run as parallel processes sharing the GPU, so that their (CPU-bound)
# compilations overlap; benchmarks run afterwards, alone, so their timings are not shared.
set -u
export PYTHONUNBUFFERED=1 XLA_PYTHON_CLIENT_MEM_FRACTION=${MEM_FRACTION:-0.15}
nvidia-smi -L
LOGS=/tmp/logs; mkdir -p $LOGS
# $OUT takes at most 8 files: logs go into one, runs into one tarball.
trap 'for f in $LOGS/*.log; do echo "=== $f"; cat "$f"; done > "$OUT/logs.txt"' EXIT
skipped() {  # name: listed in $SKIP (e.g. SKIP="humanoid fetch4" for a shorter call)
  case " ${SKIP:-} " in *" $1 "*) return 0 ;; esac; return 1
}
put() {  # name tar-args...: a tarball into $OUT, in 15 MB parts where it is larger (each file
        # of $OUT comes back only up to 16 MiB; here: cat NAME.part-* | tar xz)
  local name=$1; shift
  tar czf "/tmp/$name" "$@" || return
  if [ "$(stat -c %s "/tmp/$name")" -gt 15000000 ]; then
    split -b 15M "/tmp/$name" "$OUT/$name.part-"
  else
    cp "/tmp/$name" "$OUT/$name"
  fi
  ls -la "$OUT/$name"*
}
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
   timeout "$limit" python3 benchmarks/throughput.py --out "$OUT" "$@" >> "$LOGS/bench.log" 2>&1)
  echo "== bench rc=$?"; tail -8 "$LOGS/bench.log"
}
update_path() {  # timeout args... (benchmarks/update_path.py: one fresh process per variant)
  local limit=$1; shift
  (unset XLA_PYTHON_CLIENT_MEM_FRACTION
   timeout "$limit" python3 benchmarks/update_path.py --out "$OUT" "$@" > "$LOGS/update_path.log" 2>&1)
  echo "== update_path rc=$?"; tail -7 "$LOGS/update_path.log"
}
profile() {  # timeout args... (benchmarks/profile_iteration.py: the two stages traced)
  local limit=$1; shift
  (unset XLA_PYTHON_CLIENT_MEM_FRACTION
   timeout "$limit" python3 benchmarks/profile_iteration.py --out "$OUT" "$@" >> "$LOGS/profile.log" 2>&1)
  echo "== profile rc=$?"; tail -16 "$LOGS/profile.log"
}
svs() {  # timeout (benchmarks/sweep_vs_separate.py, 8 seeds x 512 envs)
  (unset XLA_PYTHON_CLIENT_MEM_FRACTION
   timeout "$1" python3 benchmarks/sweep_vs_separate.py --out "$OUT" > "$LOGS/svs.log" 2>&1)
  echo "== svs rc=$?"; tail -4 "$LOGS/svs.log"
}
ant_phases() {  # ant's four phases at 4096 envs (raw MJX, Brax PPO, ours lambda 0, ours InfoRL)
               # in one process; session 11 (H200): the first three done at 141 s, InfoRL cut
               # off at 210 s
  bench ${ANT_S:-280} --env ant_direction
}
evalall() {  # timeout: evaluate every packed point, one process per sweep in parallel; the points
             # come from this machine's last pack (a warm machine) or a previous call's tarball
             # (.gpu_in/runs.tar.gz); their eval/ directories come back as one tarball, to
             # unpack over the runs tarball's points
  rm -rf /tmp/ev; mkdir -p /tmp/ev
  if [ -d /tmp/packed ]; then cp -r /tmp/packed /tmp/ev/; else tar xzf .gpu_in/runs.tar.gz -C /tmp/ev || return; fi
  # (EVAL_SWEEPS="g_ant ...": only these sweeps, e.g. those an R continued after an E)
  for sw in /tmp/ev/packed/*/; do
    [ -n "${EVAL_SWEEPS:-}" ] && ! [[ " $EVAL_SWEEPS " == *" $(basename "$sw") "* ]] && continue
    timeout "$1" bash -c 'for d in "$0"*/; do python3 -m inforl_jax.evaluate "$d" --quiet \
      && echo "evaluated $d"; done' "$sw" > "$LOGS/eval_$(basename "$sw").log" 2>&1 &
  done
  wait
  grep -h evaluated $LOGS/eval_*.log | wc -l
  (cd /tmp/ev && ls -d packed/*/*/eval) > /tmp/ev_dirs && put evaluated.tar.gz -C /tmp/ev -T /tmp/ev_dirs
}
resumeall() {  # timeout: continue every sweep of this machine's /tmp/runs (a warm machine), each
               # as one vmapped process like the sweep that began it, stopped by SIGTERM at the
               # limit with a checkpoint. (Session 10 resumed every point as its own process:
               # 9 processes at the 0.15 memory fraction ran out of GPU memory, and at 0.09 the
               # humanoid points fell from 49-53k to 16-45k env steps/s each.)
  # a fresh machine continues what an earlier call or session brought back (carry .gpu_in)
  if [ ! -d /tmp/runs ] && [ -f .gpu_in/full_runs.tar.gz ]; then
    tar xzf .gpu_in/full_runs.tar.gz -C /tmp && echo "unpacked .gpu_in/full_runs.tar.gz"
  fi
  ls -d /tmp/runs/*/*/checkpoints > /dev/null 2>&1 || { echo "no /tmp/runs here (a fresh machine without .gpu_in/full_runs.tar.gz)"; return 1; }
  for sw in /tmp/runs/*/; do
    # a sweep whose points all finished (run_info: not stopped early) has nothing to continue
    python3 -c 'import glob, json, sys; fs = glob.glob(sys.argv[1] + "*/run_info.json"); sys.exit(bool(fs) and all(not json.load(open(f))["sessions"][-1].get("stopped_early") for f in fs))' "$sw" \
      || { echo "finished: $sw"; continue; }
    timeout -k 40 "$1" python3 -m inforl_jax.sweep --resume "$sw" --quiet \
      > "$LOGS/resume_$(basename $sw).log" 2>&1 &
  done
  wait
  for f in $LOGS/resume_*.log; do echo "== $(basename $f)"; tail -n4 $f; done
}
pack() {  # every point exported params-only (1/3 the size) plus the sweep tables, one tarball;
          # and every point resumable (its last checkpoint with optimizer state, config, metrics)
          # as full_runs.tar.gz: put it in .gpu_in/ and carry that for R on a fresh machine
  rm -rf /tmp/packed /tmp/full /tmp/history  # a re-pack after R replaces the earlier export
  python3 - <<'PY'
import glob, json, os, shutil
from inforl_jax import checkpoint
from inforl_jax.export import export_run
for cfg in glob.glob("/tmp/runs/*/*/config.json"):
  src = os.path.dirname(cfg)
  try:
    export_run(src, src.replace("/tmp/runs", "/tmp/packed"))
  except Exception as e:  # a point killed before its first checkpoint
    print("not exported:", src, type(e).__name__, e)
    continue
  step = checkpoint.latest_step(os.path.join(src, "checkpoints"))
  full = src.replace("/tmp/runs", "/tmp/full/runs")
  shutil.copytree(os.path.join(src, "checkpoints", str(step)), os.path.join(full, "checkpoints", str(step)))
  for f in ("config.json", "metrics.jsonl", "run_info.json"):
    if os.path.exists(os.path.join(src, f)):
      shutil.copy2(os.path.join(src, f), full)
  # a point that kept every checkpoint (--keep-checkpoints 0): the earlier ones too, each as its
  # own params-only point, for evaluating the run along its training
  with open(cfg) as f:
    keeps_all = json.load(f).get("keep_checkpoints") == 0
  for it in checkpoint.all_steps(os.path.join(src, "checkpoints"))[:-1] if keeps_all else ():
    export_run(src, src.replace("/tmp/runs", "/tmp/history/runs") + f"-it{it}", step=it)
for f in glob.glob("/tmp/runs/*/sweep.*"):
  for root in ("/tmp/packed", "/tmp/full/runs"):
    os.makedirs(os.path.dirname(f.replace("/tmp/runs", root)), exist_ok=True)
    shutil.copy2(f, f.replace("/tmp/runs", root))
PY
  put runs.tar.gz -C /tmp packed
  skipped full_runs || put full_runs.tar.gz -C /tmp/full runs
  # the history (~1 MB a checkpoint), in parts where it is over 15 MB
  if [ -d /tmp/history ]; then put history.tar.gz -C /tmp/history runs; fi
}
for stage in "$@"; do
case "$stage" in
  C1)  # a 10-minute call: every env's trainings in parallel, each as long as the call allows
       # (TRAIN_S seconds, then SIGTERM: it checkpoints and stops); fetch_reach_2goal and 3goal
       # were trained on the CPU (results/)
    # lambda: the continuous posterior reward gains at most 1/12 per step against env rewards of
    # ~6 per step. Session 7 (results/NOTES.md): lambda 20 was best for ant and walker, 50 worse
    # for ant; humanoid at 33-39M steps had barely begun to walk, so it keeps session 6's best
    # lambda 3 next to 30 and needs R for budget. ant_noise: posterior input noise (static, hence
    # its own sweep), which on fetch_reach_4goal made Q' need clearly different behaviour.
    # Each entry: name env weights [more sweep flags].
    # (session 10: ant's lambda = 0 twin shares the noise sweep; noise only changes how Q' is
    # trained, which lambda = 0 ignores. Noise 0.5 ordered the fan best, 1.0 was worse. The
    # walker's speed ratio shrank from 62M to 92M steps at lambda 20, and lambda 50 spread it
    # less: next, a larger entropy cost to keep the slow and fast gaits apart.)
    # (session 11: Q' restricted to the torso velocity and without the action, DIAYN's x-y
    # prior: with the whole (s, a), Q' read the code from gait details, so nothing widened the
    # ant's fan or the walker's speed range; from the velocity alone the codes must differ in
    # heading or speed. Centered r_post: uncentered, such a Q' stays at chance for a while and
    # its reward of -lambda/12 per step taught a CPU ant to fall at once. Each sweep keeps its
    # lambda = 0 twin. Session 11 ran ant_vel and walker_vel (lambda 0 5 20; shipped: ant fan
    # 128 deg, walker ratio 5.6). Next: the humanoid, untrained with this Q', whose env reward
    # (~6 per step) is 3x the walker's, hence larger lambda; and the ant with noise on the
    # velocity Q' sees, which only a wider fan can beat (CPU, 8M steps: lambda 50 was no wider
    # than 20 and less ordered). Session 12, CPU: noise 1.0 on (vx, vy) gave no wider a fan
    # (146 deg against 204 deg without), and the fan narrows as training goes on, so
    # ant_vel_noise is a low priority: SKIP=ant_vel_noise leaves it out.)
    # (session 16: VEL_EXTRA="--nonnegative-posterior-reward true" clips the centered r_post at 0:
    # at lambda 60 the CPU ant ended its end codes' episodes within 5-40 steps, where Q' cannot
    # yet read the code from an ant at rest and each step cost more than the env paid)
    VEL="--posterior-action false --center-posterior-reward true ${VEL_EXTRA:-} --posterior-obs-indices"
    # (session 13, CPU: the fan is widest early (seed 2: 236 deg at 9.2M steps, 203 deg at 12.3M),
    # and noise of a fixed size, 0.5 m/s on the raw (vx, vy) (--posterior-raw-obs), gave the
    # best-ordered CPU fan for one seed (180 deg, abs Spearman 0.95 at 8.1M) but not for another
    # (193 deg, 0.88); noise on normalized entries grows with the fan, so it cannot reward
    # widening, and noise in m/s might. ant_raw: two seeds of that config to 200 iterations (65.5M
    # steps; the shipped run's return was 2,100 there), every 40th iteration kept and packed into
    # history.tar.gz for the CPU to evaluate; the later --total-steps and --checkpoint-every win
    # over sweep's)
    # (session 14, CPU: the code read as an angle, --circular-code, folded the ant's fan, out
    # and back over 141-164 deg with abs Spearman 0.39-0.47, so it is not among these sweeps)
    # (session 15, CPU, two seeds: lambda 60 with noise 1.0 m/s on the raw (vx, vy) kept the fan
    # at 211-279 deg past 12M steps, ordered to abs Spearman 0.82-0.91 only; on the GPU, with
    # its twin and a checkpoint every 10 iterations (3.3M steps):
    # ANT_RAW_WEIGHTS="0 60" ANT_RAW_NOISE=1.0 ANT_RAW_STEPS=32768000 ANT_RAW_EVERY=10)
    # (HUMANOID_WEIGHTS="0 30": fewer points, more steps each, for a call that may be the only one;
    # ANT_RAW_WEIGHTS="0 20" ANT_RAW_SEEDS=0: the ship's lambda = 0 twin in place of seed 1)
    # (session 17: HUMANOID_EXTRA / WALKER_EXTRA="--posterior-monotone true": Q' increasing in the
    # speed, so that the speed must rise with the code; the walker's fell, Spearman -0.97. Not
    # for the ant, whose code is a direction)
    for e in "humanoid_vel humanoid_speed ${HUMANOID_WEIGHTS:-0 10 30} $VEL 22 ${HUMANOID_EXTRA:-}" \
             "ant_vel_noise ant_direction 0 20 --posterior-input-noise 0.5 $VEL 13 14" \
             "walker_vel walker2d_speed ${WALKER_WEIGHTS:-0 5 20} $VEL 8 ${WALKER_EXTRA:-}" \
             "ant_raw ant_direction ${ANT_RAW_WEIGHTS:-20} --seeds ${ANT_RAW_SEEDS:-0 1} --total-steps ${ANT_RAW_STEPS:-65536000} --keep-checkpoints 0 --checkpoint-every ${ANT_RAW_EVERY:-40} --posterior-raw-obs true --posterior-input-noise ${ANT_RAW_NOISE:-0.5} $VEL 13 14"; do
      read -r name env weights <<< "$e"
      skipped $name && continue
      sweep $name ${TRAIN_S:-360} --env $env --total-steps 200000000 --posterior-weights $weights &
    done
    # fetch_reach_4goal on the CPU (lambda 1) split its codes into two pairs of goals, each pair
    # told apart by the posterior from small differences of motion: try seeds and more action
    # noise (entropy cost), with a lambda = 0 twin of seed 0
    # (session 6: neither fetch sweep wrote a checkpoint within TRAIN_S=430 on the GPU; SKIP=fetch4
    # leaves them out)
    if ! skipped fetch4; then
      sweep fetch4 ${TRAIN_S:-360} --env fetch_reach_4goal --total-steps 20000000 --posterior-weights 1 \
        --seeds 0 1 2 --entropy-costs 0.001 0.01 &
      sweep fetch4_l0 ${TRAIN_S:-360} --env fetch_reach_4goal --total-steps 20000000 --posterior-weights 0 &
    fi
    wait
    pack
    ;;
  C2)  # benchmarks alone. Session 6 measured humanoid's four phases at 12 + 69 + 39 + 38 s of
       # compiling plus the timed calls and ~20 s of start-up: 190 s cut off its InfoRL phase
    bench 270 --env humanoid_speed
    ;;
  C3)  # Fetch against Brax (Fetch trainings did not write a first checkpoint in 430 s on the
       # GPU in session 6: compile time unknown, hence its own limit)
    # (session 7, H200: raw 23 s and Brax 76 s of compiling plus ~40 s of timed epochs took the
    # 150 s given; the ours phases need about as long again)
    bench ${FETCH_S:-330} --env fetch_reach_2goal --iterations 2 ${FETCH_ARGS:-}  # e.g. "--skip brax"
    ;;
  B) ant_phases ;;
  C4)  # the num_envs scaling of raw MJX against ours on ant (session 7: 200 s reached 512 and
       # 4096 but not 16384), then ant's four phases at 4096 envs on this device
    bench ${SCALING_S:-300} --env ant_direction --tag scaling${SCALING_TAG:-} --skip brax ours0 \
      --scaling ${SCALING:-512 4096 16384}
    skipped ant_full || ant_phases
    ;;
  U)  # the update path's speed options on ant (~55 s a variant: 20 s start, 28 s compile;
       # session 7 measured unroll8_flat and command buffers: no gain; session 11's baseline
       # did not finish in 80 s)
    update_path ${UPDATE_S:-250} --env ant_direction --variant-timeout 120 \
      --variants ${VARIANTS:-baseline full_restart bf16}
    ;;
  P)  # a profile of ant's iteration stages next to the bare physics (--raw), and of the rollout
     # with Brax-style full restarts (session 10: the default restart selects 16 fields, not
     # ~104); the learn stage's trace comes back
    profile ${PROFILE_S:-200} --env ant_direction --variants ${PROFILE_VARIANTS:-baseline full_restart} --raw \
      --keep-trace learn
    ;;
  G)  # the shipped points that were trained on the CPU, trained again on the GPU with their
      # exact configs (scripts/config_flags.py; the CPU preset's 128 envs, batch and unroll):
      # each sweep keeps the shipped point's seed and lambda, its lambda = 0 twin, and more
      # seeds, since a run's outcome depends on its seed and float order differs on a GPU
    flags() { python3 scripts/config_flags.py "results/$1" --except seed posterior_weight; }
    for e in "g_ant ant_direction --posterior-weights 0 60 --seeds 0 1 2" \
             "g_humanoid humanoid_speed --posterior-weights 0 30 60 --seeds 0 1" \
             "g_fetch2 fetch_reach_2goal --posterior-weights 0 1 --seeds 0 1" \
             "g_fetch3 fetch_reach_3goal --posterior-weights 0 1 --seeds 0 1" \
             "g_fetch4 fetch_reach_4goal --posterior-weights 0 1 --seeds 2 0 1"; do
      read -r name env grid <<< "$e"
      skipped $name && continue
      sweep $name ${TRAIN_S:-420} $(flags $env) $grid &
    done
    wait
    pack
    ;;
  R)  # the next call on the same (warm) machine: C1's trainings go on for TRAIN_S more seconds;
      # on a fresh machine (a later session) from .gpu_in/full_runs.tar.gz, a previous pack's
      # resumable tarball, carried with the wheels (carry [".whl", ".gpu_in"]: 32 MB of wheels
      # and ~2.6 MB per point, within carry's 64 MiB)
    resumeall ${TRAIN_S:-360} && pack
    ;;
  S) svs 140 ;;  # the sweep against separate runs (measured: benchmarks/results/gpu_h100/)
  E) evalall ${EVAL_S:-150} ;;  # evaluate packed points on the GPU instead of this machine's CPU
esac
done
ls -la "$OUT"
