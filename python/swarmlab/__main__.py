"""`python -m swarmlab --run P --agent K`: an agent whose controller commands nothing (every
robot gets the null command the package pre-sets: it stands still, keeping its colour). It
measures the package alone (`--stats`, and `swarm bench`'s python-package rows) and checks
that a run's services open from Python."""

import swarmlab


def idle(frames, commands):
    """Leaves the pre-set null commands as they are."""


if __name__ == "__main__":
    swarmlab.run(idle)
