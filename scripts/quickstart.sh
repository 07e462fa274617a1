#!/usr/bin/env bash
. "$(dirname "$0")/setup_env.sh"
# The small default job: the paper's whole loop (train -> perturbed evaluation -> rliable report)
# at laptop size. MPAC and MPO train briefly (10k steps, 64x64 networks, 2,000 updates) on
# CartpoleSwingup-RWRL side by side, are evaluated on 5 pole lengths of the Table 4 range
# (2 deterministic 1000-step episodes each), and report.py writes Table 1 and Figures 1, 2, 4, 5.
# A few minutes on 2 CPU cores. Far too short to learn the task: it shows the workflow, not results.
# The paper's settings are the defaults of the same scripts (see zoo_hyperparams/ and README).
# Outputs go to $QUICKSTART_DIR (default runs/quickstart), emptied first.
set -euo pipefail
export MUJOCO_GL="${MUJOCO_GL:-egl}"
OUT="${QUICKSTART_DIR:-runs/quickstart}"
ENV_ID=CartpoleSwingup-RWRL
rm -rf "$OUT"
mkdir -p "$OUT"
start=$(date +%s)

SMALL=(-n 10000 --seed 0 -f "$OUT/logs" --verbose 0 --eval-freq -1 --save-freq -1 --num-threads 1
       -params learning_starts:2000 train_freq:1000 gradient_steps:250 batch_size:64 buffer_size:20000
       n_action_samples:10 'policy_kwargs:"dict(net_arch=[64, 64])"')

echo "== 1/3 train MPAC and MPO on $ENV_ID (in parallel; logs in $OUT/train_*.log)"
pids=()
for algo in mpac mpo; do
  echo "\$ python scripts/train.py --algo $algo --env $ENV_ID ${SMALL[*]}"
  python scripts/train.py --algo "$algo" --env "$ENV_ID" "${SMALL[@]}" > "$OUT/train_$algo.log" 2>&1 &
  pids+=($!)
done
for pid in "${pids[@]}"; do wait "$pid"; done
grep -h "Saving to" "$OUT"/train_*.log

echo "== 2/3 evaluate on 5 pole lengths in [0.75, 1.25], 2 episodes each"
echo "\$ python scripts/evaluate.py -f $OUT/logs --algo mpac mpo --env $ENV_ID --levels 5 --episodes 2 -o $OUT/results"
python scripts/evaluate.py -f "$OUT/logs" --algo mpac mpo --env "$ENV_ID" --levels 5 --episodes 2 \
  -o "$OUT/results" --no-progress

echo "== 3/3 report"
echo "\$ python scripts/report.py $OUT/results -o $OUT/report"
python scripts/report.py "$OUT/results" -o "$OUT/report"

echo
echo "Done in $(( $(date +%s) - start ))s. Outputs:"
echo "  trained models  $OUT/logs/{mpac,mpo}/${ENV_ID}_1/${ENV_ID}.zip"
echo "  episode CSVs    $OUT/results/"
echo "  report          $OUT/report/report.md (Table 1: table1.md, table1.csv; figures: fig*.png)"
