#!/usr/bin/env bash
# aeps-sweep.sbatch: a sharded AEPS Monte-Carlo sweep as a Slurm job array.
#
# Where it comes from
#   `aeps-cli sweep SCENARIO --set FIELD=V1,V2,... --trials T --shards N --emit slurm
#   --out DIR` validates and writes every variant's scenario (DIR/variants/<label>/
#   scenario.toml) and DIR/sweep.json, then writes this script, with its #SBATCH lines
#   and its configuration block filled in, to DIR/slurm/aeps-sweep.sbatch (and prints
#   it). This file in deploy/slurm/ is the template it is made from; its configuration
#   holds example values (a 2-variant, 2-shard sweep of scenarios/high.toml).
#
# How to submit (on the login node, from any folder)
#   bash DIR/slurm/aeps-sweep.sbatch submit [SBATCH OPTIONS...]
#     submits the array (one task per variant and shard) and a merge job that starts
#     only when every task succeeded (sbatch --dependency=afterok:<array job>). Options
#     after `submit` go to both sbatch calls, e.g. --partition=long --time=02:00:00.
#     It prints both job ids and writes them to DIR/slurm/jobs.
#   Or by hand:
#     jid=$(sbatch --parsable DIR/slurm/aeps-sweep.sbatch)
#     sbatch --dependency=afterok:${jid%%;*} --wrap "bash DIR/slurm/aeps-sweep.sbatch merge"
#   Watch: squeue -u $USER; logs: DIR/slurm/logs/. A failed task can be rerun alone
#   (sbatch --array=<task> DIR/slurm/aeps-sweep.sbatch), then the merge job by hand.
#
# Array index -> variant and shard
#   Task t (SLURM_ARRAY_TASK_ID, 0-based; 0..TASKS-1 with TASKS = variants x SHARDS)
#   runs variant VARIANTS[t / SHARDS], shard k = t % SHARDS + 1 of SHARDS:
#     aeps-cli run DIR/variants/<label>/scenario.toml --trials TRIALS --shard k/SHARDS
#       --out DIR/shards/<label>/<k> RUN_ARGS...
#   Shard k flies the trials i with i mod SHARDS = k - 1, so the shards of a variant
#   are disjoint and together are the whole run. With 2 variants and 2 shards:
#   task 0 = variant 0 shard 1/2, 1 = variant 0 shard 2/2, 2 = variant 1 shard 1/2,
#   3 = variant 1 shard 2/2. Outside Slurm (e.g. a Kubernetes Indexed Job)
#   JOB_COMPLETION_INDEX is read the same way.
#
# The merge job (mode `merge`)
#   runs `aeps-cli merge DIR/<label> DIR/shards/<label>/1 ... /SHARDS` per variant,
#   then `aeps-cli sweep --collect DIR`, which writes DIR/sweep.csv and prints the
#   sweep table. The merged folders equal a local `aeps-cli sweep` of the same grid
#   byte for byte (summary.json, trials.csv, MCAP logs; run.json holds wall-clock
#   figures and differs).
#
# Variables (the configuration block below)
#   AEPS_CLI       the aeps-cli binary; the environment of `submit` may override it.
#                  Compute nodes must see it at the same path (a shared file system).
#   SWEEP_WORKDIR  absolute folder every job runs in (the folder `sweep --emit` ran in):
#                  relative paths below, and in RUN_ARGS (e.g. --model), start there.
#   SWEEP_DIR      the sweep folder (--out), relative to SWEEP_WORKDIR or absolute;
#                  it must be on a file system every node shares.
#   TRIALS         paired trials per variant (the whole run, not one shard).
#   SHARDS         shards per variant (--shards).
#   THREADS        worker threads per task when Slurm does not say
#                  (SLURM_CPUS_PER_TASK, set by --cpus-per-task, wins). Results do not
#                  depend on the thread count.
#   RUN_ARGS       the other `aeps-cli run` options (predictor or --model, ablation,
#                  --no-mcap), the same for every task.
#   VARIANTS       the variants' folder names, in grid order (see DIR/sweep.json).
#
#SBATCH --job-name=aeps-sweep
#SBATCH --array=0-3
#SBATCH --cpus-per-task=1
#SBATCH --output=aeps-sweep-%A_%a.out
# >>> configuration
AEPS_CLI=${AEPS_CLI:-aeps-cli}
SWEEP_WORKDIR=${SWEEP_WORKDIR:-$PWD}
SWEEP_DIR=runs/sweep-high
TRIALS=10
SHARDS=2
THREADS=1
RUN_ARGS=(--model models/bnn.json)
VARIANTS=(
  '000-world.vehicle_count=10'
  '001-world.vehicle_count=20'
)
# <<< configuration

set -euo pipefail

die() {
  echo "aeps-sweep: $*" >&2
  exit 2
}

cd "$SWEEP_WORKDIR" || die "cannot enter $SWEEP_WORKDIR"
TASKS=$(( ${#VARIANTS[@]} * SHARDS ))
mode=${1:-task}

case "$mode" in
submit)
  shift
  command -v sbatch >/dev/null || die "sbatch not found: submit from a Slurm login node"
  self=$(readlink -f "${BASH_SOURCE[0]}")
  abs_dir=$(cd "$SWEEP_DIR" && pwd) || die "sweep folder $SWEEP_DIR not found"
  mkdir -p "$abs_dir/slurm/logs"
  array_id=$(sbatch --parsable --array="0-$(( TASKS - 1 ))" "$@" "$self" task)
  array_id=${array_id%%;*} # --parsable prints "id" or "id;cluster"
  merge_id=$(sbatch --parsable --dependency="afterok:$array_id" --job-name=aeps-sweep-merge \
    --chdir="$SWEEP_WORKDIR" --output="$abs_dir/slurm/logs/%x-%j.out" "$@" \
    --wrap="bash $(printf %q "$self") merge")
  merge_id=${merge_id%%;*}
  echo "$array_id $merge_id" >"$abs_dir/slurm/jobs"
  echo "submitted array job $array_id ($TASKS tasks: ${#VARIANTS[@]} variants x $SHARDS shards)"
  echo "and merge job $merge_id (runs when every task succeeded); logs in $abs_dir/slurm/logs"
  ;;
task)
  t=${SLURM_ARRAY_TASK_ID:-${JOB_COMPLETION_INDEX:-}}
  [ -n "$t" ] || die "no SLURM_ARRAY_TASK_ID (or JOB_COMPLETION_INDEX): submit with \`bash $0 submit\`"
  [[ $t =~ ^[0-9]+$ ]] && (( t < TASKS )) || die "task $t is not within 0..$(( TASKS - 1 ))"
  v=${VARIANTS[t / SHARDS]}
  k=$(( t % SHARDS + 1 ))
  echo "aeps-sweep: task $t = variant $v, shard $k/$SHARDS, on $(hostname)"
  exec "$AEPS_CLI" run "$SWEEP_DIR/variants/$v/scenario.toml" --trials "$TRIALS" \
    --shard "$k/$SHARDS" --out "$SWEEP_DIR/shards/$v/$k" \
    --threads "${SLURM_CPUS_PER_TASK:-$THREADS}" --force "${RUN_ARGS[@]}"
  ;;
merge)
  for v in "${VARIANTS[@]}"; do
    dirs=()
    for (( k = 1; k <= SHARDS; k++ )); do
      dirs+=("$SWEEP_DIR/shards/$v/$k")
    done
    "$AEPS_CLI" merge "$SWEEP_DIR/$v" "${dirs[@]}" --force
  done
  exec "$AEPS_CLI" sweep --collect "$SWEEP_DIR"
  ;;
*)
  die "unknown mode $mode (expected submit, task or merge)"
  ;;
esac
