#!/bin/bash
# Throughput probes on FetchPickAndPlace-v4, one at a time: rewardc train, 600 steps, evaluation only at the end.
cd /work/main
R=rewards/paper/axes_priority.reward
run() { name=$1; shift; rm -rf studies/fetchpickandplace-v4-paper/throughput/$name; .venv/bin/python -m rewardc.train $R --env FetchPickAndPlace-v4 --timesteps 600 --eval-freq 0 --eval-episodes 1 --checkpoint-freq 0 --out studies/fetchpickandplace-v4-paper/throughput/$name --no-progress-bar "$@" > studies/fetchpickandplace-v4-paper/throughput/$name.log 2>&1; echo "$name $(date -u +%T) $(uptime)"; }
run ddpg-b256 --algo ddpg --hyperparams studies/fetchpickandplace-v4-paper/throughput/ddpg-baselines.yaml
run ddpg-b2048 --algo ddpg --hyperparams studies/fetchpickandplace-v4-paper/throughput/ddpg-baselines.yaml --hp batch_size=2048
run sac-b256 --algo sac --hp learning_starts=100 --hp batch_size=256
run sac-b2048 --algo sac --hp learning_starts=100
run tqc-b2048 --algo tqc --hp learning_starts=100
