#!/usr/bin/env bash
# The rate study in the `sweep` cell (is the reduced sweep quasi-static?): the campaign
# studies/rate-study/campaign.sh, run by the local runner (studies/campaign/local.sh); the
# description says what it runs and where its outputs go. The analysis runs once the branches
# are done (or with SKIP_SIM=1 on those finished so far). Resumable: a branch whose log exists
# without its `.done` marker was interrupted and is continued with `sim resume` (a further part
# log); finished branches are kept. The branches run in the order of RUNS_LIST.
#
# Usage (from the repository root):
#   studies/rate-study/run.sh                       # every branch of the grid, then the table
#   JOBS=2 NICE=19 studies/rate-study/run.sh        # two branches at once, one thread each
#   RUNS_LIST="0:0.01 0.01:0.01" studies/rate-study/run.sh   # a subset, as mu:f_o pairs
#   SKIP_SIM=1 studies/rate-study/run.sh            # analysis of the logs there, then the table
#   RUNS_LIST="... 0.005:0.0625 ..." ANALYSE_LIST="0:0.01 ..." studies/rate-study/run.sh
#                                                   # more branches run than analysed here
# Environment: RUNS_LIST, ANALYSE_LIST, RUNS (log folder, default runs/rate-study), OUT (default
# results/rate-study), and the runner's JOBS (branches at once, default 1), THREADS (threads per
# branch, default all cores / JOBS), NICE (default 0).
set -euo pipefail
cd "$(git rev-parse --show-toplevel)"
exec studies/campaign/local.sh studies/rate-study/campaign.sh
