#!/usr/bin/env python3
"""The peer benchmark in lockstep: shearcell against LAMMPS and LIGGGHTS, stretch by stretch.

`run.sh` alternates whole runs of each code (about 10 s each), and on this project's VMs the
machine's speed drifts by 20-30 % between runs a minute apart, so its ratios move by up to 0.2
from one run of the script to the next. Here both codes run at once as two processes, but only
one steps at a time: shearcell (`sim bench --lockstep STEPS`) steps one stretch, then the peer
the same number of steps (its input fed on standard input, one `run STEPS pre no post no` per
stretch, timed by its own "Loop time"), the order swapped every stretch (A B B A ...), and the
ratio of their rates is taken stretch by stretch. A drift slower than a stretch (≈ 0.3 s) then
slows both alike. Between its stretches the peer's ranks are stopped (SIGSTOP): an MPI rank
waiting for the next command polls, and took a core from shearcell's 2-thread stretches.

Both start from the shared bed with the same law, dt and skin as run.sh (`box-bench.toml`; the
peer from ../shared/peers/lammps/in.bench.classic or in.bench, or
../shared/peers/liggghts/in.bench, its `run` lines replaced by the stretches), after 200
untimed steps each.

Usage (from the repository root; `lmp`, `liggghts` (for its rows) and `mpirun` on the PATH):
  studies/peer-bench/lockstep-peers.py [STRETCHES] [STEPS]     (defaults 40 and 50: 2000 steps)
  STYLES=classic,granular,liggghts CORES="1 2" (environment; the defaults) choose the runs
  (classic: LAMMPS gran/hooke/history; granular: LAMMPS pair granular with the paper's law;
  liggghts: LIGGGHTS hooke/stiffness with absolute damping, the paper's law). By default a peer
  whose program is not on the PATH is left out with a note; one named in STYLES is an error.
Prints, per peer and core count, the median per-stretch ratio peer / shearcell, its quartiles
and range, and both codes' median rates.
"""

import os
import shutil
import signal
import statistics
import subprocess
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import lockstep  # noqa: E402  (studies/peer-bench/lockstep.py: starting and stepping `sim`)

ROOT = Path(__file__).resolve().parents[2]
PEERS = ROOT.parent / "shared" / "peers"
N_PARTICLES = 38148
# style: (program, its input under PEERS, the table's label)
INPUTS = {
    "classic": ("lmp", "lammps/in.bench.classic", "LAMMPS gran/hooke/history"),
    "granular": ("lmp", "lammps/in.bench", "LAMMPS pair granular (paper law)"),
    "liggghts": ("liggghts", "liggghts/in.bench", "LIGGGHTS hooke/stiffness (paper law)"),
}


class Shearcell:
    """`sim bench --lockstep` on the bed (lockstep.py's `start` and `stretch`)."""

    def __init__(self, sim, cores, stretches, steps):
        scene = ["--scene", "studies/peer-bench/box-bench.toml"]
        self.p = lockstep.start(sim, stretches, steps, cores, scene, warmup=200, cwd=ROOT)

    def stretch(self):
        return lockstep.stretch(self.p)

    def close(self):
        self.p.stdin.close()
        self.p.stdout.read()
        if self.p.wait() != 0:
            sys.exit("lockstep-peers.py: sim failed")


class Peer:
    """LAMMPS or LIGGGHTS reading its input, then one `run` per stretch, on standard input."""

    def __init__(self, style, cores, workdir):
        program, script, _ = INPUTS[style]
        self.name = program
        head = [line for line in (PEERS / script).read_text().splitlines() if not line.startswith("run")]
        cmd = ["mpirun", "--allow-run-as-root", "--oversubscribe", "-np", str(cores),
               "stdbuf", "-oL", program, "-log", "none", "-var", "steps", "0"]
        self.p = subprocess.Popen(cmd, cwd=workdir, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                  stderr=subprocess.DEVNULL, text=True, bufsize=1)
        for line in head:
            self.p.stdin.write(line + "\n")
        self.command("run 200")
        for pid in self.ranks():
            os.kill(pid, signal.SIGSTOP)

    def command(self, text):
        self.p.stdin.write(text + "\n")
        self.p.stdin.flush()
        while True:
            line = self.p.stdout.readline()
            if not line:
                sys.exit(f"lockstep-peers.py: {self.name} ended early")
            if line.startswith("Loop time of"):
                return float(line.split()[3])

    def ranks(self):
        out = subprocess.run(["pgrep", "-P", str(self.p.pid)], capture_output=True, text=True).stdout
        return [int(x) for x in out.split()]

    def stretch(self, steps):
        # Between its stretches the ranks are stopped: an MPI rank waiting for the next
        # command polls, and would take a core from shearcell's stretch.
        for pid in self.ranks():
            os.kill(pid, signal.SIGCONT)
        t = self.command(f"run {steps} pre no post no")
        for pid in self.ranks():
            os.kill(pid, signal.SIGSTOP)
        return t

    def close(self):
        for pid in self.ranks():
            os.kill(pid, signal.SIGCONT)
        self.p.stdin.close()
        self.p.wait()


def main():
    stretches = int(sys.argv[1]) if len(sys.argv) > 1 else 40
    steps = int(sys.argv[2]) if len(sys.argv) > 2 else 50
    chosen = "STYLES" in os.environ
    styles = os.environ.get("STYLES", "classic,granular,liggghts").split(",")
    for style in styles:
        if style not in INPUTS:
            sys.exit(f"lockstep-peers.py: STYLES: unknown style {style!r} (known: {', '.join(INPUTS)})")
    for program in ("mpirun", "stdbuf"):
        if shutil.which(program) is None:
            sys.exit(f"lockstep-peers.py: {program} not found (apt-get install -y lammps brings mpirun)")
    missing = [s for s in styles if shutil.which(INPUTS[s][0]) is None]
    if missing and chosen:
        sys.exit(f"lockstep-peers.py: {', '.join(INPUTS[s][0] for s in missing)} not found for STYLES={','.join(missing)} "
                 "(apt-get install -y lammps liggghts)")
    for s in missing:
        print(f"lockstep-peers.py: {INPUTS[s][0]} not found, {INPUTS[s][2]} left out (apt-get install -y lammps liggghts)",
              file=sys.stderr)
    styles = [s for s in styles if s not in missing]
    cores_list = [int(c) for c in os.environ.get("CORES", "1 2").split()]
    sim = str(ROOT / "target" / "release" / "sim")
    subprocess.run(["cargo", "build", "--release", "--bin", "sim"], cwd=ROOT, check=True)
    work = ROOT / "target" / "lockstep-peers"
    work.mkdir(parents=True, exist_ok=True)
    (work / "settled.data").write_bytes((PEERS / "lammps" / "settled.data").read_bytes())
    rev = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True).stdout.strip()
    print(f"# lockstep-peers.py {stretches} {steps} (git {rev}): {stretches} stretches of {steps} steps per code")
    print("| peer | cores | median ratio peer / shearcell | quartiles | range | shearcell ahead | median rates [particle-steps/s] (shearcell / peer) |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for style in styles:
        for cores in cores_list:
            ours, peer = Shearcell(sim, cores, stretches, steps), Peer(style, cores, work)
            t_ours, t_peer = [], []
            for k in range(stretches):
                if k % 2 == 0:
                    t_ours.append(ours.stretch())
                    t_peer.append(peer.stretch(steps))
                else:
                    t_peer.append(peer.stretch(steps))
                    t_ours.append(ours.stretch())
            ours.close()
            peer.close()
            ratios = sorted(a / b for a, b in zip(t_ours, t_peer))
            q = statistics.quantiles(ratios, n=4)
            rate = lambda ts: N_PARTICLES * steps / statistics.median(ts)
            print(f"| {INPUTS[style][2]} | {cores} | {statistics.median(ratios):.3f} | {q[0]:.3f}-{q[2]:.3f} "
                  f"| {ratios[0]:.3f}-{ratios[-1]:.3f} | {1 / statistics.median(ratios):.2f}x "
                  f"| {rate(t_ours):.3e} / {rate(t_peer):.3e} |", flush=True)


if __name__ == "__main__":
    main()
