"""Rust and Python agents measured alternately, one run of each in turn, so that a machine
shared with other work slows them alike (`swarm bench` measures each row's repetitions back
to back). The paper scenario, no recording, 1 and 2 agent processes: robot-agent, the
wander example and the package alone (`python -m swarmlab`); medians of REPS runs, the
ratio to the Rust agents, and the package's time per tick from the agents' `--stats`.

    python3 python/bench_alternating.py --swarm target/release/swarm --python .venv/bin/python --reps 5
"""

import argparse
import json
import re
import statistics
import subprocess

STATS = re.compile(r"package overhead ([\d.]+) us per tick, of which waking the world ([\d.]+) us")


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--swarm", default="target/release/swarm")
    p.add_argument("--python", default="python3")
    p.add_argument("--reps", type=int, default=5)
    p.add_argument("--steps", type=int, default=10000)
    a = p.parse_args()
    kinds = [("rust", None), ("python-agent", f"{a.python} examples/python/wander.py --stats"),
             ("python-package", f"{a.python} -m swarmlab --stats")]
    shapes = [(kind, k, cmd) for k in (1, 2) for kind, cmd in kinds]
    tps = {(kind, k): [] for kind, k, _ in shapes}
    pkg = {(kind, k): [] for kind, k, _ in shapes}
    for _ in range(a.reps):
        for kind, k, cmd in shapes:
            args = [a.swarm, "run", "--json", "--no-record", "--agents", str(k), "--steps", str(a.steps)]
            if cmd:
                args += ["--agent-cmd", cmd]
            r = subprocess.run(args, capture_output=True, text=True, check=True)
            d = json.loads(r.stdout)
            if d["commands_missed"] or d["commands_rejected"]:
                print(f"note: {kind} K={k}: {d['commands_missed']} missed, {d['commands_rejected']} rejected")
            tps[(kind, k)].append(d["ticks_per_second"])
            pkg[(kind, k)] += [(float(x), float(y)) for x, y in STATS.findall(r.stderr)]
    for (kind, k), v in tps.items():
        med, rust = statistics.median(v), statistics.median(tps[("rust", k)])
        line = f"{kind:15s} K={k}: {med:8.0f} ticks/s (min {min(v):.0f}, max {max(v):.0f}), {med / rust:.2f} x rust"
        if pkg[(kind, k)]:
            line += (f"; package {statistics.mean(x for x, _ in pkg[(kind, k)]):.1f} us/tick per agent, of which "
                     f"{statistics.mean(y for _, y in pkg[(kind, k)]):.1f} waking the world")
        print(line)


if __name__ == "__main__":
    main()
