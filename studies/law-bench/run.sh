#!/usr/bin/env bash
# The batched contact law alone, in its baseline, AVX2 and (where the CPU has it) AVX-512
# builds: the same bits checked, then ns per contact of each (src/main.rs). The CPU is printed
# first. Usage: studies/law-bench/run.sh   (from anywhere in the repository; ~1.5 min to build)
set -euo pipefail
root=$(git rev-parse --show-toplevel)
lscpu | grep -E "^(Model name|CPU family|Model|L1d cache|L2 cache|L3 cache):" | tr -s ' ' | paste -sd ';'
CARGO_TARGET_DIR="$root/target/law-bench" cargo run --quiet --release --locked --manifest-path "$root/studies/law-bench/Cargo.toml"
