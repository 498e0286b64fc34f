"""A controller that sends garbage for three robots (a NaN speed, an unknown colour, a command
for another robot) and a null command for the rest, for the world to refuse and count."""

import numpy as np

import swarmlab


def garbage(frames, commands):
    commands["speed"][0] = np.nan
    commands["color"][1] = 7
    commands["robot"][2] = 999


if __name__ == "__main__":
    print("a controller's print goes to stderr, not into swarm run's --json summary")
    swarmlab.run(garbage)
