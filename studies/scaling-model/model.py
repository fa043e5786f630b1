#!/usr/bin/env python3
"""The scaling model of results/perf/scaling-model.md, from the outputs of run.sh.

Reads DIR/turns.txt (`sim bench --threads 1 --on-cpu --ranges 1,2,4,... --split-report ...`:
one process, the range counts taking the timed stretches in turn, every timer on-CPU time)
and, where present, DIR/t1.txt and DIR/t2.txt (wall-time benches at 1 and 2 threads); prints
the table (markdown). Per step, in ms, for T threads with one range each (R = T), from the
1-thread stretches split into R = T ranges:

    s(T)    = outside the region + f × (a build's serial part)                    serial
    P1(T)   = phase 1, the cross pairs: c1 X(T)                                   parallel
    P2(T)   = phase 2, all ranges: about c2 (P - X(T)) plus per-particle work     parallel, b(T)
    o(T)    = the region's time less its phases (per job: T jobs, one per thread) parallel
    rest    = near-list builds + f × (a build's parallel part)                    parallel
    t(T)    = s(T) + [P1(T) + o(T) + rest] / T + b(T) P2(T) / T
    E(T)    = t(1) / (T t(T)),  t(1): the 1-thread step with one range, as measured

X(T): cross pairs, b(T): T times the largest range's share of the phase-2 pairs, both of the
split into T ranges by pair counts that `--split-report` makes of the final list (a first
build's split; later builds follow measured times). f: list builds per step (the runs', or
--builds-per-1000). Calibration: E(2) measured (--e2, or t2/t1 of DIR) over E(2) of the model
scales every E(T) for T > 1 (the loss the model does not explain, e.g. shared memory traffic,
taken as the same at every T > 1). Stdlib only.
"""

import argparse
import os
import re
import statistics
import sys


def fields(line):
    return {k: float(v) for k, v in re.findall(r"(\w+)=([-0-9.e]+)", line)}


def parse_turns(path):
    text = open(path).read()
    turns = {}
    for line in re.findall(r"^in turn\s+(R=.*)$", text, re.M):
        f = fields(line)
        turns[int(f["R"])] = f
    split = {}
    for m in re.finditer(r"^split\s+(\d+) (\d+) (\d+) (\d+) ([0-9.]+) (\d+) ([0-9.]+) ([0-9.]+)$", text, re.M):
        r, ranges, pairs, cross, _, owners, largest, _ = m.groups()
        split[int(r)] = {
            "ranges": int(ranges),
            "pairs": int(pairs),
            "cross": int(cross),
            "owners": int(owners),
            "largest": float(largest) / 100.0,
        }
    digest = re.search(r"state digest\s+([0-9a-f]+)", text).group(1)
    return turns, split, digest


def rate(path):
    return float(re.search(r"particle-steps per second\s+([0-9.eE+]+)", open(path).read()).group(1))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("dir")
    ap.add_argument("--e2", type=float, help="a measured 2-thread efficiency to calibrate with (default: t2/t1 of DIR)")
    ap.add_argument("--builds-per-1000", type=float, help="list builds per 1000 steps (default: as in the runs)")
    args = ap.parse_args()
    turns, split, digest = parse_turns(os.path.join(args.dir, "turns.txt"))
    if 1 not in turns or 1 not in split:
        raise SystemExit("needs the stretches with one range and --split-report with 1")
    steps = sum(t["steps"] for t in turns.values())
    builds = sum(t["builds"] for t in turns.values())
    # A build's serial and parallel parts [ms], pooled over every stretch.
    per_build_serial = sum(t["build_serial_ms"] * t["steps"] for t in turns.values()) / max(builds, 1)
    per_build_parallel = sum((t["build_ms"] - t["build_serial_ms"]) * t["steps"] for t in turns.values()) / max(builds, 1)
    f = builds / steps if args.builds_per_1000 is None else args.builds_per_1000 / 1000.0
    near = statistics.mean(t["near_ms"] for t in turns.values())
    rest = near + f * per_build_parallel
    def parts(T):
        m = turns[T]
        s = m["outside_ms"] + f * per_build_serial
        o = m["region_ms"] - m["phase1_ms"] - m["phase2_ms"]
        b = T * split[T]["largest"]
        t = s + (m["phase1_ms"] + o + rest) / T + b * m["phase2_ms"] / T
        return s, b, t

    # The 1-thread step with one range: its parts as measured, the builds at the rate f (the
    # same sum as the step's time, with the pooled builds instead of its own).
    t1 = parts(1)[2]
    e2 = args.e2
    measured = None
    p1, p2 = os.path.join(args.dir, "t1.txt"), os.path.join(args.dir, "t2.txt")
    if os.path.exists(p1) and os.path.exists(p2):
        measured = rate(p2) / rate(p1) / 2.0
        if e2 is None:
            e2 = measured
    kappa = (t1 / (2 * parts(2)[2])) / e2 if e2 and 2 in turns else 1.0

    out = [
        f"State digest {digest}; {int(steps)} timed steps on 1 thread, {int(builds)} list builds "
        f"({1000 * builds / steps:.1f} per 1000 steps; the model uses {1000 * f:.1f})",
        f"t1(1) = {t1:.4f} ms (1 range); a build {per_build_serial + per_build_parallel:.3f} ms, "
        f"{per_build_serial:.3f} of it serial; near-list builds {near:.4f} ms per step",
    ]
    if measured is not None:
        out.append(f"2 threads against 1 (wall-time benches one after the other): {100 * measured:.1f} % efficiency")
    if e2:
        out.append(f"Calibrated with E(2) = {100 * e2:.1f} %: E(T > 1) of the model divided by {kappa:.3f}")
    out += [
        "",
        "| T = R | cross pairs | % of the list | cross owners | largest range, % of phase-2 pairs (100/R) | b "
        "| c1, c2 [ns per pair] | 1-thread step at R [ms] | serial s [ms] | phase 1 [ms] | phase 2 [ms] "
        "| predicted t(T) [ms] | serial share s/t(T) | E(T) model | E(T) calibrated |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for T in sorted(t for t in turns if t in split):
        c, m = split[T], turns[T]
        s, b, t = parts(T)
        e = t1 / (T * t)
        c1 = 1e6 * m["phase1_ms"] / m["cross"] if m["cross"] else float("nan")
        c2 = 1e6 * m["phase2_ms"] / (m["pairs"] - m["cross"])
        out.append(
            f"| {T} | {c['cross']} | {100 * c['cross'] / c['pairs']:.2f} | {c['owners']} | {100 * c['largest']:.2f} "
            f"({100 / T:.2f}) | {b:.3f} | {c1:.1f}, {c2:.1f} | {m['step_ms']:.3f} | {s:.4f} | {m['phase1_ms']:.3f} "
            f"| {m['phase2_ms']:.3f} | {t:.4f} | {100 * s / t:.1f} % | {100 * e:.1f} % | {100 * (e / kappa if T > 1 else e):.1f} % |"
        )
    print("\n".join(out))


if __name__ == "__main__":
    sys.exit(main())
