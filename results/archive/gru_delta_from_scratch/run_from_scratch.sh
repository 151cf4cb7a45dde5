#!/bin/bash
# From scratch, one stage: guided PPO with corridor narrowing and the tunnel's noise from the first step, 45 min
# wall. Usage: run_from_scratch.sh SEED (the shipped policy is seed 8; seed 10 is a repeat).
cd "$(dirname "$0")/../../.."  # the repository root
SEED="${1:-8}"
T0=$(date +%s)
timeout --signal=TERM 2700 ./deltanav run ppo_gru_agent train --variant gru_delta --seed "$SEED" \
  --guide baseline --guide-coef 10 --guide-steps 1250000 --log-std-init -1.6 --ent-coef 0 --total-steps 6000000 \
  --num-envs 16 --workers 2 --env-arg lidar_noise_std=0.03 --env-arg corridor_narrowing=1.0 \
  --eval-every 250000 --eval-episodes 20 --out "runs/scratch/s$SEED" --no-progress
echo "exit $? after $(( $(date +%s) - T0 )) s"
