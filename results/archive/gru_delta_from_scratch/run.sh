#!/bin/bash
# from scratch: guided corridor (stage 1), then corridor narrowing (stage 2); wall time of both is the figure
cd "$(dirname "$0")/../../.."  # the repository root
T0=$(date +%s)
./deltanav run ppo_gru_agent train --variant gru_delta --seed 7 --guide baseline --guide-coef 10 --guide-steps 1250000 \
  --log-std-init -1.6 --ent-coef 0 --total-steps 1750000 --num-envs 16 --workers 2 --env-arg lidar_noise_std=0.03 \
  --eval-every 250000 --eval-episodes 20 --out runs/long/scratch_s7_stage1 --no-progress
T1=$(date +%s)
./deltanav run ppo_gru_agent train --variant gru_delta --seed 7 --init-from runs/long/scratch_s7_stage1/best.safetensors \
  --total-steps 1250000 --learning-rate 0.0003 --target-kl 0.03 --num-envs 16 --workers 2 --env-arg lidar_noise_std=0.03 \
  --env-arg corridor_narrowing=1.0 --eval-every 250000 --eval-episodes 20 --out runs/long/scratch_s7_stage2 --no-progress
T2=$(date +%s)
echo "scratch: stage1 $((T1-T0)) s, stage2 $((T2-T1)) s, total $((T2-T0)) s"
