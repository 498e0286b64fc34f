"""The agent loop, as robot-agent does it (robot-agent/src/agent.rs): joins a run by prefix
and block, checks the protocol version, claims the block (its command service admits one
publisher), says hello, takes the world's answer (the controller states to resume from),
then answers every tick's frames with commands written in place into a loaned sample,
until the world's final frame. The user's code sees each tick's frames as a read-only numpy
structured array over the received sample and fills the commands as a numpy array over the
loaned one; no Python object per robot."""

import ctypes
import os
import signal
import sys
import time
from dataclasses import dataclass

import numpy as np

from . import ipc
from . import layout as L

#: Longest single wait for the world's wake-up (a lost wake-up costs at most this).
WAIT_SLICE_MS = 50
#: Silence from the world after which its liveness is checked, seconds.
WORLD_TIMEOUT = 0.5
#: How long an agent polls for the next frame before blocking, when the world says the
#: lockstep fits the cores (`FRAME_SPIN`), seconds.
SPIN_FOR = 50e-6

#: Exit codes, as robot-agent's: finished, failed, usage (no such block, block taken),
#: world gone, stopped by a signal.
EXIT_OK, EXIT_FAILED, EXIT_USAGE, EXIT_WORLD_GONE, EXIT_STOPPED = 0, 1, 2, 3, 130

READINGS = (
    ("ratio_own", ("queue", "once", "none")),
    ("ratio_rule", ("probabilistic", "step")),
    ("shot_push", ("all", "closest")),
    ("queue_fill", ("zeros", "held")),
    ("thresholds", ("uniform", "equal")),
)


class AgentError(Exception):
    """The agent could not drive its robots; `code` is the exit code it means."""

    def __init__(self, message, code=EXIT_FAILED):
        super().__init__(message)
        self.code = code


@dataclass(frozen=True)
class Run:
    """What the world announces about the run (its `RunInfo`), and this agent's block."""

    prefix: str
    robots: int
    agents: int
    queue_len: int
    seed: int
    steps: int
    model: str
    readings: dict
    block: int
    #: The block's robot ids, in frame order.
    ids: np.ndarray


class Controller:
    """Base of a user's controller. `decide` is the one method to write; `states` is kept
    for you: whatever you keep in it (one `ControllerState` record per robot) travels with
    every command, the world keeps the latest copy, and a restarted agent gets it back in
    `start`, so a robot resumes where it left off."""

    #: One `ControllerState` record per robot of the block (set before `start`).
    states: np.ndarray

    def start(self, run, resumed):
        """Called once before the first tick. `resumed` is a boolean array: True for robots
        whose `states` are the world's copies (a restart) and were marked `valid` by the
        controller that sent them; the others start fresh (their record is zero)."""

    def decide(self, frames, commands):
        """Fills `commands` (writable, one record per robot, pre-set to the null command:
        tick and robot set, no grasp, no motion, the robot's colour kept, behaviour idle)
        from `frames` (read-only). Both are views on shared memory, valid during the call."""
        raise NotImplementedError


class _FunctionController(Controller):
    def __init__(self, fn):
        self.fn = fn

    def decide(self, frames, commands):
        self.fn(frames, commands)


class _Views:
    """numpy views on sample memory, cached by address (a bounded number recur)."""

    def __init__(self, dtype, count, writeable):
        self.dtype, self.count, self.writeable, self.cache = dtype, count, writeable, {}

    def at(self, address):
        v = self.cache.get(address)
        if v is None:
            if len(self.cache) >= 256:
                self.cache.clear()
            arr = L.array_at(address, self.count, self.dtype, self.writeable)
            if self.writeable:
                v = (arr, arr.view(np.uint8).reshape(self.count, self.dtype.itemsize))
            else:
                v = arr
            self.cache[address] = v
        return v


def _elements(sample):
    """Elements in a received slice sample (from its header: the binding's `payload().len()`
    counts bytes for a service created from Rust)."""
    return sample.header.number_of_elements


def _block(robots, agents, k):
    return (k * robots // agents, (k + 1) * robots // agents)


class Agent:
    """One joined block: the ports and the loop. `Agent.join(...)` then `.serve(ctl)`."""

    def __init__(self, prefix, block, connect_timeout, stop):
        self.names = ipc.Names(prefix)
        self.k = block
        self.connect_timeout = connect_timeout
        self.stop = stop
        #: Seconds spent in the package (not in user code), for the benchmark; of which
        #: waking the world (the notification after the commands).
        self.overhead = 0.0
        self.waking = 0.0
        self.ticks = 0

    def join(self):
        n, k, stop = self.names, self.k, self.stop
        self.cfg = ipc.config()
        self.node = ipc.node(n.node(f"agent-{k}"), self.cfg)
        until = time.monotonic() + self.connect_timeout
        try:
            info_service = ipc.open_waiting(until, stop, n.service("info"), lambda: ipc.open_info(self.node, n))
        except ipc.SetupError as e:
            raise AgentError(
                f"no world-server is serving run '{n.run}' (waited {self.connect_timeout} s; {e}); "
                "start it first or check --run"
            ) from e
        info_sub = info_service.subscriber_builder().history_request(1).create()
        info = None
        while info is None:
            s = info_sub.receive()
            if s is not None:
                info = L.RunInfo.from_buffer_copy(s.payload().contents)
                s.delete()
                break
            if time.monotonic() >= until:
                raise AgentError(f"no world-server is serving run '{n.run}': it published no run information")
            if stop():
                return False
            time.sleep(0.02)
        if info.protocol != L.PROTOCOL_VERSION:
            raise AgentError(
                f"the world speaks protocol {info.protocol}, this agent {L.PROTOCOL_VERSION}: "
                "use the swarmlab package of the same tree"
            )
        if info.model not in L.MODELS:
            raise AgentError(f"the world asks for model byte {info.model}, which this agent does not know")
        readings = {}
        for (key, names), b in zip(READINGS, info.readings):
            if b >= len(names):
                raise AgentError(f"the world asks for a `{key}` reading this agent does not know")
            readings[key] = names[b]
        if k >= info.agents:
            layout = ", ".join(f"{a}-{b - 1}" for a, b in (_block(info.robots, info.agents, j) for j in range(info.agents)))
            raise AgentError(
                f"agent {k} is not a block of this run's layout ({info.robots} robots over "
                f"{info.agents} agents: {layout})",
                EXIT_USAGE,
            )
        first, end = _block(info.robots, info.agents, k)
        self.len = end - first
        self.run = Run(n.run, info.robots, info.agents, info.queue_len, info.seed, info.steps,
                       L.MODELS[info.model], readings, k, np.arange(first, end, dtype=np.uint32))
        self.info_service = info_service

        def opened(what, fn):
            return ipc.open_waiting(until, stop, n.service(what), fn)

        command_service = opened(f"agent/{k}/command", lambda: ipc.open_commands(self.node, n, k))
        try:
            self.commands = (
                command_service.publisher_builder().initial_max_slice_len(self.len).max_loaned_samples(1).create()
            )
        except Exception as e:
            if "ExceedsMaxSupportedPublishers" in repr(e):
                raise AgentError(
                    f"robots {first}-{end - 1} are already driven by another live agent process "
                    f"of run '{n.run}'",
                    EXIT_USAGE,
                ) from e
            raise
        self.frames = opened(f"agent/{k}/frame", lambda: ipc.open_frames(self.node, n, k)).subscriber_builder().create()
        self.wake = opened(f"agent/{k}/wake", lambda: ipc.open_agent_wake(self.node, n, k)).listener_builder().create()
        resume = opened(f"agent/{k}/resume", lambda: ipc.open_resume(self.node, n, k)).subscriber_builder().create()
        self.world_wake = (
            opened("world/wake", lambda: ipc.open_world_wake(self.node, n, info.agents))
            .notifier_builder()
            .default_event_id(ipc.iox2.EventId.new(ipc.EVENT_COMMANDS))
            .create()
        )
        # Hello: the world starts once every block said it, and answers with the states.
        hello = self.commands.loan_slice_uninit(0)
        h = hello.user_header().contents
        h.tick, h.agent, h.flags = 0, k, L.COMMAND_HELLO
        hello.assume_init().send()
        self.world_wake.notify()
        until = time.monotonic() + self.connect_timeout
        while True:
            s = resume.receive()
            if s is not None:
                header = s.user_header().contents
                got = _elements(s)
                if got != self.len:
                    raise AgentError(f"the world sent {got} states for a block of {self.len} robots")
                self.states = L.array_at(s.payload_ptr, self.len, L.STATE_DTYPE, False).copy()
                valid = bool(header.flags & L.RESUME_VALID)
                self.resumed = (self.states["valid"] == 1) & valid
                self.resume_tick = header.tick
                if not valid:
                    self.states[:] = np.zeros(1, L.STATE_DTYPE)
                s.delete()
                if valid:
                    print(f"swarmlab agent: robots {first}-{end - 1}: resumed {int(self.resumed.sum())} "
                          f"controllers at tick {header.tick}", file=sys.stderr)
                return True
            if stop():
                return False
            if time.monotonic() >= until:
                raise AgentError(f"the world-server of run '{n.run}' is gone (no answer to the hello)", EXIT_WORLD_GONE)
            self.wake.timed_wait(ipc.iox2.Duration.from_millis(20))

    def serve(self, ctl):
        """Drives the block with `ctl` until the world's final frame; the exit code."""
        ctl.states = self.states
        ctl.start(self.run, self.resumed)
        n, k = self.names, self.k
        frames, commands, wake = self.frames, self.commands, self.wake
        world_wake, world_node = self.world_wake, n.node("world")
        slice_ = ipc.iox2.Duration.from_millis(WAIT_SLICE_MS)
        if self.len == 0:
            raise AgentError("the block has no robots")
        size = L.COMMAND_DTYPE.itemsize * self.len
        null = np.zeros(self.len, L.COMMAND_DTYPE)
        null["robot"] = self.run.ids
        null["grasp"] = L.NO_PUCK
        null["behaviour"] = L.IDLE
        null_ptr = null.ctypes.data
        # The controller's states, as bytes, for a plain copy into each command's `state`.
        state_at = L.COMMAND_DTYPE.fields["state"][1]
        state_bytes = self.states.view(np.uint8).reshape(self.len, L.STATE_DTYPE.itemsize)
        # Views on the samples' memory, by address: the publishers' pools are fixed, so a
        # few addresses recur and no array is built per tick.
        frame_views, command_views = _Views(L.FRAME_DTYPE, self.len, False), _Views(L.COMMAND_DTYPE, self.len, True)
        spin_ok = os.environ.get("SWARMLAB_SPIN", "").lower() != "off"
        perf = time.perf_counter
        last_tick, last_frame, world_spins = None, perf(), False
        FrameHeader, CommandHeader = L.FrameHeader, L.CommandHeader
        while True:
            if self.stop():
                return EXIT_STOPPED
            got_spin = False
            if world_spins and spin_ok:
                until = perf() + SPIN_FOR
                while perf() < until:
                    if frames.has_samples():
                        got_spin = True
                        break
            if got_spin:
                wake.try_wait()
            else:
                wake.timed_wait(slice_)
            while True:
                s = frames.receive()
                if s is None:
                    break
                t0 = last_frame = perf()
                h = FrameHeader.from_address(s.user_header_ptr)
                tick, flags = h.tick, h.flags
                if flags & L.FRAME_FINAL:
                    s.delete()
                    return EXIT_OK
                world_spins = bool(flags & L.FRAME_SPIN)
                if last_tick is not None and tick <= last_tick:
                    s.delete()
                    continue
                if h.robots != self.len or s.header.number_of_elements != self.len:
                    raise AgentError(f"the world sent {h.robots} frames for a block of {self.len} robots")
                fr = frame_views.at(s.payload_ptr)
                out = commands.loan_slice_uninit(self.len)
                ch = CommandHeader.from_address(out.user_header_ptr)
                ch.tick, ch.agent, ch.flags = tick, k, 0
                ptr = out.payload_ptr
                ctypes.memmove(ptr, null_ptr, size)
                cmd, cmd_bytes = command_views.at(ptr)
                cmd["tick"] = tick
                cmd["color"] = fr["color"]
                t1 = perf()
                ctl.decide(fr, cmd)
                t2 = perf()
                cmd_bytes[:, state_at:] = state_bytes
                out.assume_init().send()
                s.delete()
                t3 = perf()
                world_wake.notify()
                t4 = perf()
                last_tick = tick
                self.ticks += 1
                self.overhead += (t1 - t0) + (t4 - t2)
                self.waking += t4 - t3
            if perf() - last_frame >= WORLD_TIMEOUT:
                if not ipc.node_alive(self.cfg, world_node):
                    raise AgentError(
                        f"the world-server of run '{n.run}' is gone (last frame: tick {last_tick})",
                        EXIT_WORLD_GONE,
                    )
                last_frame = perf()


def _args(argv):
    import argparse

    env = os.environ
    p = argparse.ArgumentParser(description="A swarmlab agent: drives one block of a run's robots.")
    p.add_argument("--run", default=env.get("SWARMLAB_RUN", "swarmlab"), help="run prefix [env SWARMLAB_RUN]")
    p.add_argument("--agent", type=int, default=env.get("SWARMLAB_AGENT"), help="block, 0-based [env SWARMLAB_AGENT]")
    p.add_argument("--connect-timeout", type=float, default=float(env.get("SWARMLAB_CONNECT_TIMEOUT", "60")),
                   help="seconds to wait for the world [env SWARMLAB_CONNECT_TIMEOUT]")
    p.add_argument("--stats", action="store_true", help="print the package's own time per tick on exit")
    a, _ = p.parse_known_args(argv)
    if a.agent is None:
        p.error("--agent (or SWARMLAB_AGENT) is required")
    if a.agent < 0:
        p.error("--agent must be 0 or more")
    if not (a.connect_timeout > 0 and a.connect_timeout < float("inf")):
        p.error("--connect-timeout must be a positive number of seconds")
    return a


def run(controller, argv=None):
    """Runs `controller` (a `Controller`, or a function `(frames, commands)`) as the agent of
    the block named by `--run`/`--agent` (or `SWARMLAB_RUN`/`SWARMLAB_AGENT`), and exits the
    process with robot-agent's exit codes. Never returns."""
    a = _args(sys.argv[1:] if argv is None else argv)
    ctl = controller if isinstance(controller, Controller) else _FunctionController(controller)
    stopped = []
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stopped.append(True))

    def stop():
        return bool(stopped)

    agent = None
    try:
        agent = Agent(a.run, a.agent, a.connect_timeout, stop)
        code = agent.serve(ctl) if agent.join() else EXIT_STOPPED
    except (ValueError, AgentError, ipc.SetupError) as e:
        print(f"swarmlab agent: {e}", file=sys.stderr)
        code = EXIT_STOPPED if stopped else getattr(e, "code", EXIT_USAGE if isinstance(e, ValueError) else EXIT_FAILED)
    if a.stats and agent is not None and agent.ticks:
        print(f"swarmlab agent: {agent.ticks} ticks, package overhead "
              f"{agent.overhead / agent.ticks * 1e6:.1f} us per tick, of which waking the world "
              f"{agent.waking / agent.ticks * 1e6:.1f} us", file=sys.stderr)
    sys.stdout.flush()
    sys.exit(code)
