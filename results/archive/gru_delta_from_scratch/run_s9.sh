#!/bin/bash
# from scratch, one stage (second attempt): guided PPO with corridor narrowing and the tunnel's noise from the first
# step, a shorter guide, KL-limited epochs and the learning rate annealed to 0 at 4.5 M steps; 45 min of wall time
cd "$(dirname "$0")/../../.."  # the repository root
T0=$(date +%s)
timeout --signal=TERM 2700 ./deltanav run ppo_gru_agent train --variant gru_delta --seed 9 \
  --guide baseline --guide-coef 10 --guide-steps 1000000 --log-std-init -1.6 --ent-coef 0 --target-kl 0.03 \
  --total-steps 4500000 --num-envs 16 --workers 2 --env-arg lidar_noise_std=0.03 --env-arg corridor_narrowing=1.0 \
  --eval-every 250000 --eval-episodes 20 --out runs/scratch/s9 --no-progress
echo "exit $? after $(( $(date +%s) - T0 )) s"
