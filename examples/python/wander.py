"""Wander and forage: a minimal swarmlab controller in Python. Every robot keeps the colour
it starts with; each tick it turns away from an obstacle its IR sensors see, grasps a puck
of its colour within reach, heads for the closest one in view, or wanders (full speed after
a small random turn). One numpy pass over the whole block, no loop over robots; the noise is
drawn from (seed, robot, tick), so the same seed gives the same run in any process layout.

    swarm run --agent-cmd 'python3 examples/python/wander.py'
    python3 examples/python/wander.py --run demo --agent 3   # a block left by --external-agent 3
"""

import numpy as np

import swarmlab
from swarmlab.random import Draws


def forage(run, frames, commands, color, draws):
    """Avoid, grasp, approach or wander, for robots foraging `color` (a byte per robot);
    `draws`: a `Draws(seed, ids, (0, 1))` for the wander and avoidance noise."""
    n, tick = len(frames), int(frames["tick"][0])
    rows = np.arange(n)
    hit = np.isfinite(frames["ir"])
    right, left = hit[:, :4].any(axis=1), hit[:, 4:].any(axis=1)
    avoid = left | right
    # The closest puck of the robot's colour among those in view.
    pucks = frames["pucks"]
    seen = np.arange(pucks.shape[1]) < frames["n_pucks"][:, None]
    mine = seen & (pucks["color"] == color[:, None])
    dist = np.where(mine, pucks["distance"], np.inf)
    j = dist.argmin(axis=1)
    d = dist[rows, j]
    target = np.isfinite(d) & ~avoid
    grasp = target & (d < swarmlab.GRASP_DISTANCE)
    approach = target & ~grasp

    noise = draws.normal(tick)
    turn = np.pi / 12 * noise[0]                                # wander
    speed = np.full(n, swarmlab.MAX_SPEED)
    behaviour = np.full(n, swarmlab.WANDER, np.uint8)
    bearing = pucks["bearing"][rows, j]
    turn[approach] = bearing[approach]
    speed[approach] = np.clip(d[approach] - 0.25, 0.0, swarmlab.MAX_SPEED)
    behaviour[approach] = swarmlab.APPROACH
    turn[grasp], speed[grasp] = 0.0, 0.0
    behaviour[grasp] = swarmlab.GRASP
    base = np.where(left & right, np.pi, np.where(left, -np.pi / 4, np.pi / 4))
    turn[avoid] = (base + np.pi / 18 * noise[1])[avoid]
    speed[avoid] = 0.0
    behaviour[avoid] = swarmlab.AVOID

    # Turns in [-pi, pi], as the world requires.
    commands["turn"] = np.clip((turn + np.pi) % (2 * np.pi) - np.pi, -np.pi, np.pi)
    commands["speed"] = speed
    commands["behaviour"] = behaviour
    commands["grasp"] = np.where(grasp, pucks["id"][rows, j], swarmlab.NO_PUCK)


class Wander(swarmlab.Controller):
    def start(self, run, resumed):
        self.run, self.draws = run, Draws(run.seed, run.ids, (0, 1))

    def decide(self, frames, commands):
        forage(self.run, frames, commands, frames["color"], self.draws)


if __name__ == "__main__":
    swarmlab.run(Wander())
