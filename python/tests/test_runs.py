"""Python agents in real runs: beside Rust agents, deterministic, killed and resumed, and
refused when they send garbage. Every run goes through the real `swarm` launcher."""

import json
import pathlib
import signal
import subprocess
import sys
import time

from conftest import EXAMPLES, agent_cmd, example, finish

RUN = ["--no-record", "--json", "--connect-timeout", "60"]


def one_python_block(swarm, procs, prefix, seed):
    """History1 on 4 blocks, block 1 driven by the Python port, the rest by robot-agent."""
    run = procs.start([swarm, "run", "--run-prefix", prefix, "--model", "history1", "--agents", "4",
                       "--steps", "800", "--seed", str(seed), "--external-agent", "1", *RUN])
    agent = procs.start(example("history1.py") + ["--run", prefix, "--agent", "1"])
    code, summary, err = finish(run)
    assert code == 0, err
    acode, _, aerr = finish(agent, 30)
    assert acode == 0, aerr
    return summary


def test_a_python_block_forages_beside_rust_blocks_and_repeats_its_run(swarm, procs, prefix):
    first = one_python_block(swarm, procs, prefix, 11)
    assert first["commands_rejected"] == {}, first["commands_rejected"]
    assert first["commands_missed"] == 0
    python_robots = [r for r in first["robots"] if 5 <= r["id"] <= 9]
    assert sum(r["foraged_red"] + r["foraged_green"] for r in python_robots) > 0
    # The Python port switches colour too, and reports its thresholds.
    assert any(r["changes_to_red"] + r["changes_to_green"] > 0 for r in python_robots)
    assert all(0 < r["thresholds"][0] < 1 for r in python_robots)
    again = one_python_block(swarm, procs, prefix + "b", 11)
    assert again["state_digest"] == first["state_digest"]
    other = one_python_block(swarm, procs, prefix + "c", 12)
    assert other["state_digest"] != first["state_digest"]


def test_the_same_seed_gives_the_same_digest_in_one_or_two_python_processes(swarm, procs, prefix):
    digests = []
    for agents in ("1", "2"):
        p = procs.start([swarm, "run", "--run-prefix", f"{prefix}-{agents}", "--agents", agents,
                         "--steps", "400", "--agent-cmd", agent_cmd(*example("wander.py")), *RUN])
        code, summary, err = finish(p)
        assert code == 0, err
        assert summary["commands_rejected"] == {}
        digests.append(summary["state_digest"])
    assert digests[0] == digests[1]


def run_until(procs, args, cwd, seen, act=None, timeout=120):
    """Starts `swarm run ARGS` for a run too long to end by itself, calls `act()` every
    0.5 s until it returns true (when given), waits until every string of `seen` is on its
    stderr, then stops it with SIGINT: a restarted agent must not race the run's end on a
    loaded machine. Returns (exit code, JSON summary, stderr)."""
    path = cwd / "stderr.txt"
    with open(path, "w") as log:
        p = subprocess.Popen(args, cwd=cwd, stdout=subprocess.PIPE, stderr=log,
                             stdin=subprocess.DEVNULL, text=True)
    procs.procs.append(p)
    until, err, acted = time.monotonic() + timeout, "", act is None
    while time.monotonic() < until and not (acted and all(s in err for s in seen)):
        time.sleep(0.5)
        acted = acted or act()
        err = path.read_text()
    assert acted and all(s in err for s in seen), err
    p.send_signal(signal.SIGINT)
    out, _ = p.communicate(timeout=60)
    return p.returncode, json.loads(out.strip()), path.read_text()


def test_a_killed_python_agent_is_restarted_and_resumes(swarm, procs, prefix, tmp_path):
    code, summary, err = run_until(
        procs,
        [swarm, "run", "--run-prefix", prefix, "--model", "history1", "--agents", "2",
         "--steps", "100000000", "--chaos-kill-every", "3000", "--chaos-restart-after", "50",
         "--agent-cmd", agent_cmd(*example("history1.py")), *RUN],
        tmp_path, ["resumed 10 controllers", "is back"])
    assert code == 130, err
    faults = summary["faults"]
    assert faults["kills"] >= 1 and faults["restarts"] >= 1, faults
    assert summary["commands_rejected"] == {}


def test_swarm_kill_and_restart_on_failure_work_for_python_agents(swarm, procs, prefix, tmp_path):
    def kill():
        k = subprocess.run([swarm, "kill", "--run", prefix, "--agent", "1"], capture_output=True, text=True)
        return k.returncode == 0

    code, summary, err = run_until(
        procs,
        [swarm, "run", "--run-prefix", prefix, "--agents", "2", "--steps", "100000000",
         "--restart", "on-failure", "--agent-cmd", agent_cmd(*example("wander.py")), *RUN],
        tmp_path, ["agent 1 (robots 10-19) is back"], act=kill)
    assert code == 130, err
    assert summary["faults"]["restarts"] >= 1, summary["faults"]
    assert any(r["action"] == "crash" for r in summary["faults"]["log"]), summary["faults"]


def test_garbage_from_a_python_agent_is_refused_and_counted(swarm, procs, prefix):
    garbage = str(EXAMPLES.parents[1] / "python" / "tests" / "agents" / "garbage.py")
    p = procs.start([swarm, "run", "--run-prefix", prefix, "--agents", "1", "--robots", "6", "--pucks", "10",
                     "--steps", "50", "--agent-cmd", agent_cmd(sys.executable, garbage), *RUN])
    code, summary, err = finish(p)
    assert code == 0, err
    assert summary["commands_rejected"] == {"not_finite": 50, "unknown_color": 50, "wrong_robot": 50}


def test_an_agent_without_a_world_or_a_block_says_so(swarm, procs, prefix):
    p = procs.start(example("wander.py") + ["--run", prefix, "--agent", "0", "--connect-timeout", "0.5"])
    code, _, err = finish(p, 30)
    assert code == 1 and f"no world-server is serving run '{prefix}'" in err, err
    p = procs.start(example("wander.py") + ["--run", prefix])
    code, _, err = finish(p, 30)
    assert code == 2 and "--agent" in err, err
    p = procs.start(example("wander.py") + ["--run", "bad/prefix", "--agent", "0"])
    code, _, err = finish(p, 30)
    assert code == 2 and "invalid" in err, err


def test_an_agent_whose_world_dies_exits_3(swarm, procs, prefix):
    world_bin = str(pathlib.Path(swarm).with_name("world-server"))
    world = procs.start([world_bin, "--run", prefix, "--agents", "1", "--steps", "100000000",
                         "--connect-timeout", "60"])
    agent = procs.start(example("wander.py") + ["--run", prefix, "--agent", "0"])
    time.sleep(3)
    assert world.poll() is None and agent.poll() is None, "the run is going"
    world.send_signal(signal.SIGKILL)
    code, _, err = finish(agent, 30)
    assert code == 3 and f"the world-server of run '{prefix}' is gone" in err, err
