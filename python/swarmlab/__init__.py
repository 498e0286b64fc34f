"""swarmlab agents in Python: a controller written as one class or function, driven in
lockstep with a swarmlab world-server over iceoryx2 shared memory.

    import swarmlab

    def wander(frames, commands):
        commands["speed"] = swarmlab.MAX_SPEED

    swarmlab.run(wander)   # --run PREFIX --agent K, or SWARMLAB_RUN / SWARMLAB_AGENT
"""

from .agent import Agent, AgentError, Controller, Run, run
from .layout import (
    APPROACH,
    AVOID,
    COMMAND_DTYPE,
    FRAME_DTYPE,
    GRASP,
    GRASP_DISTANCE,
    GREEN,
    IDLE,
    MAX_SPEED,
    NO_PUCK,
    PROTOCOL_VERSION,
    RED,
    SHOT_DISTANCE,
    STATE_DTYPE,
    WANDER,
)

__all__ = [
    "Agent", "AgentError", "Controller", "Run", "run", "APPROACH", "AVOID", "COMMAND_DTYPE",
    "FRAME_DTYPE", "GRASP", "GRASP_DISTANCE", "GREEN", "IDLE", "MAX_SPEED", "NO_PUCK",
    "PROTOCOL_VERSION", "RED", "SHOT_DISTANCE", "STATE_DTYPE", "WANDER",
]
__version__ = "0.1.0"
