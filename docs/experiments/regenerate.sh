#!/usr/bin/env bash
# Regenerates EXPERIMENTS.md between its markers and every table and figure under
# docs/experiments/ (release build; about 345 multi-process runs, then about 580 in-process
# ones). A study of one's own does not need this: `swarm experiment` writes to `experiments/`
# by default and leaves the documents alone.
set -euo pipefail
cd "$(dirname "$0")/../.."
cargo build --release
swarm=./target/release/swarm
"$swarm" experiment --runs 20 --jobs 2 --models ratio,history1,history2,noqueue,adaptive --out docs/experiments --update-doc EXPERIMENTS.md
"$swarm" experiment --sweep red-share --runs 5 --jobs 2 --out docs/experiments --update-doc EXPERIMENTS.md
"$swarm" experiment --ablation ratio-own=queue,once,none --ablation ratio-rule=probabilistic,step --runs 20 --jobs 2 --in-process --out docs/experiments/ablation-ratio --traces runs/ablation-ratio --update-doc EXPERIMENTS.md
"$swarm" experiment --ablation shot-push=all,closest --runs 20 --jobs 2 --in-process --out docs/experiments/ablation-shot-push --traces runs/ablation-shot-push --update-doc EXPERIMENTS.md
"$swarm" experiment --ablation queue-fill=zeros,held --ablation thresholds=uniform,equal --runs 20 --jobs 2 --in-process --out docs/experiments/ablation-queue-fill-thresholds --traces runs/ablation-qf-th --update-doc EXPERIMENTS.md
"$swarm" experiment --sweep switch-cost --runs 5 --jobs 2 --out docs/experiments --update-doc EXPERIMENTS.md
