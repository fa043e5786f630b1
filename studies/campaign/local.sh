#!/usr/bin/env bash
# Runs a campaign on this machine: `studies/campaign/local.sh DESCRIPTION`. The preparation,
# then up to JOBS branches at once, then the analysis, with the same steps (and the same logs,
# markers and resumes) as the Slurm jobs of studies/campaign/slurm.sh; see
# studies/campaign/campaign.sh for the description's format and the environment (JOBS, THREADS,
# NICE, SKIP_SIM, SKIP_ANALYSIS, SIM, ANALYZE). Builds sim (release) and analyze (dev) first
# unless SIM / ANALYZE are given.
set -euo pipefail
desc=${1:?usage: studies/campaign/local.sh DESCRIPTION (e.g. studies/friction-sweep/campaign.sh)}
[ -f "$desc" ] || { echo "local.sh: no description file $desc" >&2; exit 2; }
desc=$(realpath "$desc")
cd "$(dirname "$0")/../.."
[ -n "${SIM:-}" ] || [ -n "${SKIP_SIM:-}" ] || cargo build --release --locked --bin sim
[ -n "${ANALYZE:-}" ] || [ -n "${SKIP_ANALYSIS:-}" ] || cargo build --locked --bin analyze
# shellcheck source=studies/campaign/campaign.sh
source studies/campaign/campaign.sh
campaign_load "$(realpath --relative-to=. "$desc")"
campaign_run_local
