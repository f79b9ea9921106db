#!/usr/bin/env bash
# PPO baseline with the same step budget as the shipped PPO-RNN-Concat RR policy (28.2 M samples =
# 862 iterations, which took that run 80 min; RR, seed 0),
# then both runs evaluated with the same fixed seeds and the baseline shipped to policies/ppo_rr.
# One training job at a time; re-running resumes nothing, so delete runs/ppo_rr_s0 first.
set -euo pipefail
cd "$(dirname "$0")/.."
PY=.venv/bin/python
$PY training/train.py --algo ppo --friction RR --seed 0 --steps 28246016 --max-minutes 90 \
  --config training/configs/update_1thread.yaml --out runs/ppo_rr_s0 --no-progress \
  > runs/ppo_rr_s0.log 2>&1
$PY training/evaluate.py runs/ppo_rr_s0 runs/ppo_rnn_concat_rr_s0 --envs 32 \
  --out runs/eval_rr_both --plot > runs/eval_rr_both.log 2>&1
$PY training/ship_policy.py runs/ppo_rr_s0 policies/ppo_rr --eval runs/eval_rr_both \
  --command "python training/train.py --algo ppo --friction RR --seed 0 --steps 28246016 --max-minutes 90 --config training/configs/update_1thread.yaml --out runs/ppo_rr_s0"
echo "baseline done: policies/ppo_rr, table in runs/eval_rr_both"
