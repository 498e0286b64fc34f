"""History1 (the paper's eq. 1-2) in Python, after robot-agent/src/models/history.rs: at
every camera shot (every 2 m of travel, and at the start) the colours of the pucks in view
go into the robot's task queue of length N, farthest first; S_j = (entries of colour j)/N;
the robot forages the colour of the highest S_j/theta_j, a tie keeps its colour. Thresholds
theta_red uniform in (0, 1), theta_green = 1 - theta_red. Motion as in wander.py.

Everything a robot needs to resume is kept in `self.states` (the protocol's
ControllerState: queue bits, thresholds, next shot, shots, colour), so a restarted agent
resumes each robot where it stopped. The random draws are not the Rust agent's ChaCha
stream, so runs match the Rust History1 in law, not bit for bit.

    swarm run --model history1 --agent-cmd 'python3 examples/python/history1.py'
"""

import numpy as np

import swarmlab
from swarmlab.random import Draws, uniform
from wander import forage

THRESHOLD_STREAM = 7


class History1(swarmlab.Controller):
    def start(self, run, resumed):
        if not 1 <= run.queue_len <= 64:
            raise swarmlab.AgentError(f"queue_len {run.queue_len}: this port keeps at most 64")
        self.run, self.n, self.draws = run, run.queue_len, Draws(run.seed, run.ids, (0, 1))
        s, fresh = self.states, ~resumed
        red = uniform(run.seed, run.ids, 0, (THRESHOLD_STREAM,))[0]
        if run.readings["thresholds"] == "equal":
            red[:] = 0.5
        s["thresholds"][fresh] = np.stack([red, 1.0 - red], axis=1)[fresh]
        s["color"][fresh] = np.where(run.ids < run.robots // 2, swarmlab.RED, swarmlab.GREEN)[fresh]
        s["valid"] = 1
        # Views on the states' fields, taken once: the queue of robot i is bits[i], length[i].
        self.bits, self.length = s["queue"]["bits"], s["queue"]["len"]

    def push(self, i, pucks):
        """Pushes robot i's shot into its queue: bit k is entry k, oldest first, 1 green."""
        bits, length = int(self.bits[i]), int(self.length[i])
        for c in pucks:
            if length == self.n:
                bits >>= 1
                length -= 1
            bits |= int(c) << length
            length += 1
        self.bits[i], self.length[i] = bits, length

    def decide(self, frames, commands):
        s = self.states
        s["color"] = frames["color"]  # the world's record of the colour is authoritative
        shot = frames["odometry"] >= s["next_shot_at"]
        colours, seen = frames["pucks"]["color"], frames["n_pucks"]
        for i in np.flatnonzero(shot):
            c = colours[i, : seen[i]][::-1]  # farthest first
            self.push(i, c[c <= swarmlab.GREEN].tolist())
        if shot.any():
            bits = self.bits[shot]
            green = np.unpackbits(bits.view(np.uint8)).reshape(len(bits), 64).sum(axis=1)
            shares = np.stack([self.length[shot] - green, green], axis=1) / self.n
            scores = shares / s["thresholds"][shot]
            current = s["color"][shot]
            choice = np.where(scores[:, 0] > scores[:, 1], swarmlab.RED,
                              np.where(scores[:, 1] > scores[:, 0], swarmlab.GREEN, current))
            s["color"][shot] = choice
            s["estimate"][shot] = np.concatenate([shares, scores], axis=1)
            s["next_shot_at"][shot] = frames["odometry"][shot] + swarmlab.SHOT_DISTANCE
            s["shots"][shot] += 1
        commands["color"] = s["color"]
        commands["shot"] = shot
        report = commands["report"]
        report["shares"] = s["estimate"][:, :2]
        report["scores"] = s["estimate"][:, 2:]
        report["thresholds"] = s["thresholds"]
        report["shots"] = s["shots"]
        forage(self.run, frames, commands, s["color"], self.draws)


if __name__ == "__main__":
    swarmlab.run(History1())
