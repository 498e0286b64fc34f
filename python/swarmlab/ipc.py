"""The iceoryx2 set-up of a swarmlab process, as `services/ipc/src/` does it: the same
configuration (per-user root path and file prefix, never read from a file), the same
service names from the run prefix, and every service opened with the limits the world
created it with."""

import os
import stat
import time

import iceoryx2 as iox2

from . import layout as L

#: Environment variable naming a separate iceoryx2 domain of this user (as `SWARMLAB_IPC_DOMAIN`
#: in services/ipc/src/).
DOMAIN_ENV = "SWARMLAB_IPC_DOMAIN"
#: Observers a service admits beyond the run's own processes (`OBSERVERS` in ipc.rs).
OBSERVERS = 8
#: Event id an agent notifies after publishing commands.
EVENT_COMMANDS = 0
#: Event id iceoryx2 sends when a dead notifier's resources are cleaned up.
EVENT_NOTIFIER_DEAD = 1


class SetupError(Exception):
    """The iceoryx2 set-up failed; the message names what and where."""


def _domain():
    d = os.environ.get(DOMAIN_ENV)
    if d is None:
        return None
    if not (0 < len(d) <= 16 and d.isascii() and d.isalnum()):
        raise SetupError(f"invalid {DOMAIN_ENV}: letters and digits only, at most 16")
    return d


def private_root():
    """This user's folder of iceoryx2 files, `/tmp/swarmlab-ipc-<uid>`."""
    return f"/tmp/swarmlab-ipc-{os.geteuid()}"


def file_prefix():
    """The prefix of every iceoryx2 file and segment of this user."""
    d = _domain()
    return f"swarmlab_{os.geteuid()}_{d}_" if d else f"swarmlab_{os.geteuid()}_"


def _ensure_private_root():
    root = private_root()
    try:
        os.mkdir(root, 0o700)
    except FileExistsError:
        pass
    st = os.lstat(root)
    if not stat.S_ISDIR(st.st_mode) or st.st_uid != os.geteuid() or st.st_mode & 0o077:
        raise SetupError(
            f"refusing the private folder '{root}': it must be a folder (not a symlink) owned "
            f"by uid {os.geteuid()} with mode 0700; remove it (another user may have made it)"
        )
    return root


def _check_management_segments():
    """Refuses a management segment iceoryx2 would spin on (empty) or another user's."""
    prefix = file_prefix()
    try:
        names = os.listdir("/dev/shm")
    except OSError:
        return
    for name in sorted(names):
        if not (name.startswith(prefix) and name.endswith(".global_mgmt")):
            continue
        path = f"/dev/shm/{name}"
        try:
            st = os.lstat(path)
        except OSError:
            continue
        if not stat.S_ISREG(st.st_mode) or st.st_uid != os.geteuid() or st.st_size == 0:
            raise SetupError(
                f"damaged iceoryx2 management segment '{path}'; when no swarmlab process of "
                f"this user runs, remove it (rm {path}) and start again"
            )


def config():
    """The iceoryx2 configuration every swarmlab process uses."""
    root = _ensure_private_root()
    d = _domain()
    cfg = iox2.config.default()
    g = cfg.global_cfg
    g.root_path = iox2.Path.new(f"{root}/iceoryx2-{d}/" if d else f"{root}/iceoryx2/")
    g.prefix = iox2.FileName.new(file_prefix())
    g.node.cleanup_dead_nodes_on_creation = False
    g.service.cleanup_dead_nodes_on_open = False
    return cfg


def node(name, cfg):
    """This process's node, with iceoryx2's signal handling off; clears dead nodes' leftovers
    (a restarted agent finds its dead predecessor's publisher gone)."""
    iox2.set_log_level_from_env_or(iox2.LogLevel.Error)
    _check_management_segments()
    n = (
        iox2.NodeBuilder.new()
        .name(iox2.NodeName.new(name))
        .config(cfg)
        .signal_handling_mode(iox2.SignalHandlingMode.Disabled)
        .create(iox2.ServiceType.Ipc)
    )
    n.try_cleanup_dead_nodes()
    return n


class Names:
    """Service and node names of one run (services/protocol/src/names.rs)."""

    def __init__(self, run):
        ok = 0 < len(run) <= 48 and all(c.isascii() and (c.isalnum() or c in "-_") for c in run)
        if not ok:
            raise ValueError(
                f"run prefix '{run}' is invalid: use 1 to 48 characters of letters, digits, "
                "'-' and '_'"
            )
        self.run = run

    def service(self, rest):
        return f"swarmlab/{self.run}/{rest}"

    def node(self, role):
        return f"swarmlab/{self.run}/{role}"


def _svc(node, name):
    return node.service_builder(iox2.ServiceName.new(name))


def open_info(node, names):
    return (
        _svc(node, names.service("info"))
        .publish_subscribe(L.RunInfo)
        .max_publishers(1)
        .max_subscribers(OBSERVERS)
        .max_nodes(OBSERVERS + 1)
        .history_size(1)
        .subscriber_max_buffer_size(1)
        .open()
    )


def open_world_wake(node, names, agents):
    return (
        _svc(node, names.service("world/wake"))
        .event()
        .max_notifiers(agents + OBSERVERS)
        .max_listeners(2)
        .max_nodes(agents + OBSERVERS + 1)
        .event_id_max_value(EVENT_NOTIFIER_DEAD)
        .open()
    )


def open_frames(node, names, k):
    return (
        _svc(node, names.service(f"agent/{k}/frame"))
        .publish_subscribe(iox2.Slice[L.RobotFrame])
        .user_header(L.FrameHeader)
        .max_publishers(1)
        .max_subscribers(2 + OBSERVERS)
        .max_nodes(2 + OBSERVERS)
        .subscriber_max_buffer_size(4)
        .history_size(1)
        .enable_safe_overflow(True)
        .open()
    )


def open_commands(node, names, k):
    return (
        _svc(node, names.service(f"agent/{k}/command"))
        .publish_subscribe(iox2.Slice[L.RobotCommand])
        .user_header(L.CommandHeader)
        .max_publishers(1)
        .max_subscribers(1 + OBSERVERS)
        .max_nodes(2 + OBSERVERS)
        .subscriber_max_buffer_size(4)
        .history_size(0)
        .enable_safe_overflow(True)
        .open()
    )


def open_resume(node, names, k):
    return (
        _svc(node, names.service(f"agent/{k}/resume"))
        .publish_subscribe(iox2.Slice[L.ControllerState])
        .user_header(L.ResumeHeader)
        .max_publishers(1)
        .max_subscribers(2 + OBSERVERS)
        .max_nodes(2 + OBSERVERS)
        .subscriber_max_buffer_size(2)
        .history_size(0)
        .enable_safe_overflow(True)
        .open()
    )


def open_agent_wake(node, names, k):
    return (
        _svc(node, names.service(f"agent/{k}/wake"))
        .event()
        .max_notifiers(1 + OBSERVERS)
        .max_listeners(2)
        .max_nodes(2 + OBSERVERS)
        .event_id_max_value(EVENT_NOTIFIER_DEAD)
        .open()
    )


def open_waiting(until, stop, what, open_fn):
    """Opens a service that may not be there yet (the world still setting up, a dead node
    being cleaned up): tried every 10 ms until it opens, `until` passes or `stop()`."""
    while True:
        try:
            return open_fn()
        except Exception as e:  # iceoryx2 raises its own error types
            if time.monotonic() >= until or stop():
                raise SetupError(f"cannot open service '{what}': {e!r}") from e
            time.sleep(0.01)


def node_alive(cfg, name):
    """Whether a live process holds a node named `name` (the world, say)."""
    try:
        states = iox2.Node.list(iox2.ServiceType.Ipc, cfg)
    except Exception:
        return True  # cannot tell: assume alive, check again later
    for s in states:
        if isinstance(s, iox2.NodeState.Alive):
            details = s[0].details
            if details is not None and details.name.as_str() == name:
                return True
    return False
