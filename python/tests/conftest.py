"""Shared helpers of the tests that start real swarmlab processes: where the binaries and
examples are, a unique run prefix per test, and `swarm run` with its JSON summary."""

import json
import os
import pathlib
import subprocess
import sys
import time

import pytest

REPO = pathlib.Path(__file__).resolve().parents[2]
EXAMPLES = REPO / "examples" / "python"


def bin_dir():
    """The folder of the Rust binaries: SWARMLAB_BIN_DIR, else the workspace's debug build."""
    d = os.environ.get("SWARMLAB_BIN_DIR")
    if d:
        return pathlib.Path(d)
    target = pathlib.Path(os.environ.get("CARGO_TARGET_DIR", REPO / "target"))
    return target / "debug"


@pytest.fixture(scope="session")
def swarm():
    exe = bin_dir() / "swarm"
    if not exe.is_file():
        pytest.fail(f"{exe} is missing: build the binaries first (cargo build), or set SWARMLAB_BIN_DIR")
    return str(exe)


@pytest.fixture
def prefix(request):
    return f"py-{request.node.name[:20]}-{os.getpid()}-{time.monotonic_ns() % 10**9}".replace("_", "-")


def example(name):
    """The command line of a Python example, with this interpreter."""
    return [sys.executable, str(EXAMPLES / name)]


def agent_cmd(*words):
    """A --agent-cmd value for `words` (each quoted)."""
    return " ".join("'" + w.replace("'", "'\\''") + "'" for w in words)


class Procs:
    """Processes of one test; every one still running is killed and reaped at the end."""

    def __init__(self, cwd):
        self.cwd, self.procs = cwd, []

    def start(self, args):
        p = subprocess.Popen(args, cwd=self.cwd, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                             stdin=subprocess.DEVNULL, text=True)
        self.procs.append(p)
        return p

    def close(self):
        for p in self.procs:
            if p.poll() is None:
                p.kill()
            p.communicate()


@pytest.fixture
def procs(tmp_path):
    ps = Procs(tmp_path)
    yield ps
    ps.close()


def finish(p, timeout=180):
    """Waits for `p`; (exit code, parsed JSON summary or None, stderr)."""
    out, err = p.communicate(timeout=timeout)
    try:
        summary = json.loads(out.strip()) if out.strip() else None
    except json.JSONDecodeError:
        summary = None
    return p.returncode, summary, err
