#!/usr/bin/env python3
"""Lockstep A/B timing of two `sim` binaries on the same scene.

Both binaries run `sim bench --lockstep` side by side as two processes, but only one steps at
a time: the driver lets A run one stretch of 100 steps, then B the same stretch (the order
swapped every stretch, A B B A ...), and pairs their wall times stretch by stretch. Both
trajectories are the same bits when the two builds are (check the digests it prints), so
stretch k is the same work for both, list rebuilds included; a machine whose speed drifts
over seconds or minutes (the VMs this project runs on: ±15-30 % between runs a minute apart)
then slows both alike, which alternating whole runs (pairs.sh) cannot promise.

Usage (from the repository root):
  studies/peer-bench/lockstep.py SIM_A SIM_B [STRETCHES] [THREADS_A] [THREADS_B]
    STRETCHES: timed stretches per binary (default 400), after 100 warm-up steps;
    STEPS (environment): steps per stretch (default 10).
  SCENE overrides what is run (default the shared bed), as for pairs.sh, e.g.
    SCENE="--from runs/pc/short.mcap" studies/peer-bench/lockstep.py A B 30

For 1-thread comparisons pin both to one CPU (`taskset -c 1 studies/peer-bench/lockstep.py
...`): the two vCPUs of these VMs need not run at the same speed, and an unpinned process may
stay on one of them. On the Zen 5 VM (2026-12-20, 29e6df4), one binary against itself (300
stretches of 10 steps, pinned, ≈ 45 s) gave 0.996 and 1.008, quartiles ≈ ±5 %, where
alternated whole runs (pairs.sh, 12 rounds, ≈ 4 min) spread 0.74-1.19 per round
(results/perf/lockstep-timing.md).

BOTH=1 (environment) runs the comparison twice, the second time with B started first, and
prints the geometric mean of the two ways as well. On 2026-12-20 (281aab8) one binary against a
build of the same code gave 1.014 and 0.979 (100 stretches): the process started second ran
≈ 2 % faster either way round, and in another pair of runs ≈ 2 % slower. Time both ways.

Prints the median ratio of B's speed over A's (time A / time B per stretch), its quartiles,
the count of stretches where B was faster, the ratio of the total times (which, unlike the
median, weighs the stretches with a list build: use it where A and B build at different
rates), and each binary's digest line.
"""

import os
import shlex
import statistics
import subprocess
import sys


def start(sim, stretches, steps, threads, scene, warmup=100, cwd=None):
    """`sim bench --lockstep STEPS` of STRETCHES stretches, waiting for its first turn."""
    cmd = [sim, "bench", *scene, "--steps", str(steps * stretches), "--warmup", str(warmup),
           "--threads", str(threads), "--lockstep", str(steps)]
    return subprocess.Popen(cmd, cwd=cwd, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, bufsize=1)


def stretch(proc):
    """Lets `proc` (from `start`) step one stretch; returns its wall time [s]."""
    proc.stdin.write("go\n")
    proc.stdin.flush()
    line = proc.stdout.readline().split()
    if len(line) != 3 or line[0] != "stretch":
        sys.exit(f"lockstep: unexpected output from {proc.args[0]}: {' '.join(line)!r}")
    return float(line[2])


def run(a, b, stretches, steps, ta, tb, scene):
    """One lockstep comparison: A and B started in that order, stretch times of each."""
    pa, pb = start(a, stretches, steps, ta, scene), start(b, stretches, steps, tb, scene)
    times_a, times_b = [], []
    for k in range(stretches):
        order = [(pa, times_a), (pb, times_b)] if k % 2 == 0 else [(pb, times_b), (pa, times_a)]
        for proc, times in order:
            times.append(stretch(proc))
    tails = {}
    for name, proc in (("A", pa), ("B", pb)):
        proc.stdin.close()
        tails[name] = proc.stdout.read()
        if proc.wait() != 0:
            sys.exit(f"lockstep.py: {proc.args[0]} failed")
    return times_a, times_b, tails


def report(times_a, times_b, tails, label=""):
    """Prints the comparison; returns (median ratio, total-time ratio) of B's speed over A's."""
    ratios = sorted(x / y for x, y in zip(times_a, times_b))
    q = statistics.quantiles(ratios, n=4)
    faster = sum(r > 1.0 for r in ratios)
    median, total = statistics.median(ratios), sum(times_a) / sum(times_b)
    print(f"{label}B/A speed per stretch: median {median:.4f}, quartiles {q[0]:.4f} {q[2]:.4f}, "
          f"range {ratios[0]:.3f}-{ratios[-1]:.3f}; B faster in {faster} of {len(ratios)} stretches")
    print(f"{label}median stretch [s]: A {statistics.median(times_a):.4f}, B {statistics.median(times_b):.4f}")
    # The median ignores the rare stretches with a list build: where the two runs build at
    # different rates (another skin, another list), only the totals compare their whole cost.
    print(f"{label}B/A speed over all stretches (total time A / total time B): {total:.4f}")
    for name in ("A", "B"):
        digest = [line for line in tails[name].splitlines() if line.startswith("state digest")]
        print(f"{label}{name}: {digest[0] if digest else 'no digest line'}")
    return median, total


def main():
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    a, b = sys.argv[1], sys.argv[2]
    stretches = int(sys.argv[3]) if len(sys.argv) > 3 else 400
    steps = int(os.environ.get("STEPS", "10"))
    ta = int(sys.argv[4]) if len(sys.argv) > 4 else 1
    tb = int(sys.argv[5]) if len(sys.argv) > 5 else ta
    scene = shlex.split(os.environ.get("SCENE", "--scene studies/peer-bench/box-bench.toml"))
    if os.environ.get("BOTH", "0") != "1":
        report(*run(a, b, stretches, steps, ta, tb, scene))
        return
    # Both ways: A started first, then B (new processes), and B/A of each combined, so that
    # a bias towards the process started first (or second) cancels.
    m1, t1 = report(*run(a, b, stretches, steps, ta, tb, scene), label="A first: ")
    times_b, times_a, tails = run(b, a, stretches, steps, tb, ta, scene)
    m2, t2 = report(times_a, times_b, {"A": tails["B"], "B": tails["A"]}, label="B first: ")
    print(f"both ways: B/A speed {(m1 * m2) ** 0.5:.4f} by the medians, {(t1 * t2) ** 0.5:.4f} by the totals "
          f"(geometric means; the two ways differ by {abs(m1 / m2 - 1) * 100:.1f} % by the medians)")


if __name__ == "__main__":
    main()
