#!/usr/bin/env bash
# The three sweeps of EXPERIMENTS.md §7 on the hull-aware flagship: acoustic send period, loss
# rate and current speed against the time to consensus and the smallest hull clearance, each
# point over 7 seeds (a seed draws every sender's broadcast phase, and the losses). The period
# and loss ranges go past the 16 s and 50 % asked, to find where the law stops being safe.
#
# Usage, from the repository root: cargo build --release && experiments/sweeps.sh
set -euo pipefail
shoal=target/release/shoal
base=scenarios/fleet-5-bluerov2-hull-aware.toml
out=experiments/sweeps
mkdir -p "$out"
# Links with 0.1 s latency and no loss unless swept; hulls must stay 5 cm apart (the passing
# fleet's closest pass is 17.4 cm), so a sweep point fails on a separation breach too.
acoustic=(--set 'comms.model="acoustic"' --set comms.latency-s=0.1 --set safety.min-separation-m=0.05)
"$shoal" sweep "$base" "${acoustic[@]}" --param comms.period-s=0.1,0.25,0.5,1,2,4,8,16,32,64 \
    --seeds 7 --out "$out/period.csv" --plot "$out/period.svg"
"$shoal" sweep "$base" "${acoustic[@]}" --set comms.period-s=1 --param comms.loss=0.0,0.1,0.2,0.3,0.4,0.5,0.6,0.7,0.8,0.9 \
    --seeds 7 --out "$out/loss.csv" --plot "$out/loss.svg"
"$shoal" sweep "$base" "${acoustic[@]}" --set comms.period-s=1 \
    --param 'environment.current-m-s[1]=0.0,0.1,0.2,0.3,0.4,0.5,0.6,0.8,1.0' \
    --seeds 7 --out "$out/current.csv" --plot "$out/current.svg"
