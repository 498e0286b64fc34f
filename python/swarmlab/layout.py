"""The protocol's messages, mirrored field by field from the Rust `#[repr(C)]` types in
`services/protocol/src/` (frame.rs, command.rs, state.rs, info.rs), as ctypes structures (for
iceoryx2, which compares type name, size and alignment when a service is opened) and as
numpy structured dtypes (the views user code gets). `tests/test_layout.py` holds every
size and field offset to `rust_layouts.json`, which a Rust test writes from the Rust types.
"""

import ctypes

import numpy as np

#: Version of the protocol this package speaks (`PROTOCOL_VERSION` in services/protocol/src/info.rs).
PROTOCOL_VERSION = 4

IR_SENSORS = 8
CAMERA_MAX_PUCKS = 12
CAMERA_MAX_ROBOTS = 8
RESUME_QUEUE_MAX = 64

#: `FrameHeader.flags`: the run is over.
FRAME_FINAL = 1
#: `FrameHeader.flags`: the world spins while it waits this tick.
FRAME_SPIN = 2
#: `CommandHeader.flags`: an agent's hello.
COMMAND_HELLO = 1
#: `ResumeHeader.flags`: the states are the world's copies.
RESUME_VALID = 1

#: Colour bytes.
RED, GREEN = 0, 1
#: Behaviour bytes (`Behaviour` in command.rs).
AVOID, GRASP, APPROACH, WANDER, IDLE = 0, 1, 2, 3, 4
#: `grasp` of a command that grasps nothing (`PuckId::NONE`).
NO_PUCK = 0xFFFFFFFF
#: Largest travel per step, metres.
MAX_SPEED = 0.25
#: Camera shots feed the task queue every this many metres of travel.
SHOT_DISTANCE = 2.0
#: A grasp succeeds only closer than this, metres.
GRASP_DISTANCE = 0.5

#: Model bytes of `RunInfo.model` (`Model::to_wire`: the position in the registry of
#: services/protocol/src/models.rs) and their names. A mirror like the structures below, not
#: generated or read from the Rust tree: the installed package has neither the tree nor a
#: build step, and it stays plain source. `tests/test_layout.py` holds it to the registry as
#: Rust writes it to `rust_layouts.json`, so a model added in Rust fails that test until it
#: is added here (an agent given a byte missing here refuses the run by name).
MODELS = {0: "ratio", 1: "history1", 2: "history2", 3: "noqueue", 4: "adaptive"}


def _named(name):
    """Gives a ctypes structure the Rust `#[type_name]` iceoryx2 matches services by."""

    def wrap(cls):
        cls.type_name = staticmethod(lambda: name)
        return cls

    return wrap


@_named("swarmlab::FrameHeader")
class FrameHeader(ctypes.Structure):
    _fields_ = [("tick", ctypes.c_uint64), ("flags", ctypes.c_uint32), ("robots", ctypes.c_uint32)]


@_named("swarmlab::PuckSighting")
class PuckSighting(ctypes.Structure):
    _fields_ = [
        ("id", ctypes.c_uint32),
        ("distance", ctypes.c_float),
        ("bearing", ctypes.c_float),
        ("color", ctypes.c_uint8),
        ("pad", ctypes.c_uint8 * 3),
    ]


@_named("swarmlab::RobotSighting")
class RobotSighting(ctypes.Structure):
    _fields_ = [
        ("id", ctypes.c_uint32),
        ("distance", ctypes.c_float),
        ("bearing", ctypes.c_float),
        ("color", ctypes.c_uint8),
        ("pad", ctypes.c_uint8 * 3),
    ]


@_named("swarmlab::RobotFrame")
class RobotFrame(ctypes.Structure):
    _fields_ = [
        ("tick", ctypes.c_uint64),
        ("odometry", ctypes.c_double),
        ("robot", ctypes.c_uint32),
        ("color", ctypes.c_uint8),
        ("n_pucks", ctypes.c_uint8),
        ("n_robots", ctypes.c_uint8),
        ("blocked", ctypes.c_uint8),
        ("ir", ctypes.c_float * IR_SENSORS),
        ("pucks", PuckSighting * CAMERA_MAX_PUCKS),
        ("robots", RobotSighting * CAMERA_MAX_ROBOTS),
    ]


@_named("swarmlab::CommandHeader")
class CommandHeader(ctypes.Structure):
    _fields_ = [("tick", ctypes.c_uint64), ("agent", ctypes.c_uint32), ("flags", ctypes.c_uint32)]


@_named("swarmlab::ModelReport")
class ModelReport(ctypes.Structure):
    _fields_ = [
        ("shares", ctypes.c_float * 2),
        ("scores", ctypes.c_float * 2),
        ("thresholds", ctypes.c_float * 2),
        ("shots", ctypes.c_uint32),
    ]


@_named("swarmlab::QueueState")
class QueueState(ctypes.Structure):
    _fields_ = [("bits", ctypes.c_uint64), ("len", ctypes.c_uint32), ("pad", ctypes.c_uint32)]


@_named("swarmlab::ControllerState")
class ControllerState(ctypes.Structure):
    _fields_ = [
        ("rng_word_pos", ctypes.c_uint64 * 2),
        ("thresholds", ctypes.c_double * 2),
        ("next_shot_at", ctypes.c_double),
        ("estimate", ctypes.c_double * 4),
        ("shots", ctypes.c_uint32),
        ("color", ctypes.c_uint8),
        ("valid", ctypes.c_uint8),
        ("pad", ctypes.c_uint8 * 2),
        ("queue", QueueState),
        ("robot_queue", QueueState),
        ("past", (ctypes.c_uint8 * 2) * RESUME_QUEUE_MAX),
        ("past_len", ctypes.c_uint32),
        ("pad2", ctypes.c_uint32),
    ]


@_named("swarmlab::RobotCommand")
class RobotCommand(ctypes.Structure):
    _fields_ = [
        ("tick", ctypes.c_uint64),
        ("robot", ctypes.c_uint32),
        ("grasp", ctypes.c_uint32),
        ("turn", ctypes.c_float),
        ("speed", ctypes.c_float),
        ("color", ctypes.c_uint8),
        ("behaviour", ctypes.c_uint8),
        ("shot", ctypes.c_uint8),
        ("pad", ctypes.c_uint8),
        ("report", ModelReport),
        ("state", ControllerState),
    ]


@_named("swarmlab::ResumeHeader")
class ResumeHeader(ctypes.Structure):
    _fields_ = [("tick", ctypes.c_uint64), ("flags", ctypes.c_uint32), ("robots", ctypes.c_uint32)]


@_named("swarmlab::RunInfo")
class RunInfo(ctypes.Structure):
    _fields_ = [
        ("protocol", ctypes.c_uint32),
        ("robots", ctypes.c_uint32),
        ("agents", ctypes.c_uint32),
        ("queue_len", ctypes.c_uint32),
        ("seed", ctypes.c_uint64),
        ("steps", ctypes.c_uint64),
        ("model", ctypes.c_uint8),
        ("readings", ctypes.c_uint8 * 5),
        ("pad", ctypes.c_uint8 * 2),
        ("adaptive", ctypes.c_double * 4),
        ("nonce", ctypes.c_uint64),
    ]


#: Every mirrored structure, by its Rust name (for the layout test).
STRUCTS = {
    cls.__name__: cls
    for cls in (
        FrameHeader,
        PuckSighting,
        RobotSighting,
        RobotFrame,
        CommandHeader,
        ModelReport,
        QueueState,
        ControllerState,
        RobotCommand,
        ResumeHeader,
        RunInfo,
    )
}

#: numpy views of the slices: one record per robot, no Python object per robot.
FRAME_DTYPE = np.dtype(RobotFrame)
COMMAND_DTYPE = np.dtype(RobotCommand)
STATE_DTYPE = np.dtype(ControllerState)


def array_at(address, count, dtype, writeable):
    """A numpy array of `count` records of `dtype` over the memory at `address` (no copy).
    Valid only while the sample that owns the memory is held."""
    if count == 0:
        return np.zeros(0, dtype)
    buf = (ctypes.c_char * (count * dtype.itemsize)).from_address(address)
    arr = np.frombuffer(buf, dtype=dtype, count=count)
    if not writeable:
        arr.flags.writeable = False
    return arr
