#!/usr/bin/env bash
# What a sweep pays for going through Slurm: a 1 000-run sweep (paper 5.2, 20 values of w_p ×
# 50 seeds) planned into T tasks of one core and run by the single-node Slurm of
# ci/slurm/start.sh, against the local `shoal sweep` of the same runs on the same cores; the
# latency from sbatch to the first chunk written; and the overhead per task,
#   (Slurm wall − local wall) × slots / T,   slots = the node's CPUs (tasks that run at once).
# The two CSVs must be the same bytes (checked).
#
#   bash ci/slurm/start.sh && cargo build --release && bash benches/slurm_overhead.sh [T ...]
set -euo pipefail
cd "$(dirname "$0")/.."
shoal="$(realpath "${SHOAL:-target/release/shoal}")"
slots="$(sinfo -h -N -o '%c' | head -n1)"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
values="$(python3 -c 'print(",".join(f"{0.4 + 0.05 * k:.2f}" for k in range(20)))')"
grid=(scenarios/paper-5-2.toml --param "law.w-p=$values" --seeds 50)
now() { date +%s.%N; }

t0=$(now)
"$shoal" sweep "${grid[@]}" --quiet --out "$tmp/local.csv"
local_s=$(echo "$(now) - $t0" | bc -l)
printf 'local sweep: 1000 runs in %.2f s (%.0f runs/s) on %s cores\n' "$local_s" "$(echo "1000 / $local_s" | bc -l)" "$(nproc)"

if [ $# -eq 0 ]; then set -- 10 50 200; fi
for tasks in "$@"; do
    dir="$tmp/plan-$tasks"
    t0=$(now)
    job=$("$shoal" sweep "${grid[@]}" --slurm "$dir" --tasks "$tasks" | awk '/^submitted job/ {print $3}')
    first=""
    while squeue -h -j "$job" 2>/dev/null | grep -q .; do
        if [ -z "$first" ] && compgen -G "$dir/chunks/task-*.csv" >/dev/null; then first=$(echo "$(now) - $t0" | bc -l); fi
        sleep 0.02
    done
    [ -n "$first" ] || first=$(echo "$(now) - $t0" | bc -l)
    "$shoal" sweep-collect "$dir" --quiet
    wall=$(echo "$(now) - $t0" | bc -l)
    cmp -s "$dir/results.csv" "$tmp/local.csv" || { echo "the CSVs differ" >&2; exit 1; }
    printf 'slurm, %4d tasks: %.2f s wall (%.0f runs/s), first chunk after %.3f s, overhead %.3f s per task (same bytes)\n' \
        "$tasks" "$wall" "$(echo "1000 / $wall" | bc -l)" "$first" "$(echo "($wall - $local_s) * $slots / $tasks" | bc -l)"
done
