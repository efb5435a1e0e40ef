"""Fixtures: a real armplan-server process on a free loopback port, and armctl runs."""
import os
import pathlib
import select
import subprocess
import sys
import time

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
SERVER_BIN = os.environ.get("ARMPLAN_SERVER_BIN", str(ROOT / "build" / "server" / "armplan-server"))
CONFIG = str(ROOT / "config" / "crustcrawler_ax18a.yaml")
# The client runs uninstalled, in this process and in every armctl subprocess: the package from
# the source tree plus the protoc stubs from the build tree (ctest names its build's).
STUBS_DIR = os.environ.get("ARMPLAN_PYTHON_STUBS_DIR", str(ROOT / "build" / "clients" / "python"))
CLIENT_PATH = [str(ROOT / "clients" / "python"), STUBS_DIR]
os.environ["PYTHONPATH"] = os.pathsep.join(
    CLIENT_PATH + [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p])
sys.path[:0] = [p for p in CLIENT_PATH if p not in sys.path]
ARMCTL = ["/usr/bin/python3", "-m", "armplan"]


def wait_sim_s(c, sim_s, timeout_s=120.0):
    """Waits until the twin's clock (SimTruth.time_s) has advanced by sim_s simulated seconds.
    A test that lets the twin's physics run (the arm comes to rest, the jaws settle) waits this,
    not a wall-clock sleep: the twin steps at --sim-speed only when the machine keeps up, and on
    a loaded one (CI: 2 cores, an ASan server) it falls behind, so a sleep covers less physics
    than it says. The wall deadline only bounds a stalled twin."""
    start_s = c.sim_truth(events_after=2**63).time_s
    deadline = time.monotonic() + timeout_s
    while (now_s := c.sim_truth(events_after=2**63).time_s) < start_s + sim_s:
        assert time.monotonic() < deadline, \
            f"the twin's clock went {now_s - start_s:.3f} s of {sim_s} s in {timeout_s} s of wall time"
        time.sleep(0.02)


class Server:
    """armplan-server started with port 0; the port is read from its 'listening on' line."""

    def __init__(self, *extra_args, config=CONFIG, client_options=None, env=None):
        """client_options: ArmPlannerClient keywords the readiness check needs (TLS)."""
        self.client_options = client_options or {}
        self.proc = subprocess.Popen([SERVER_BIN, "--config", config, "--listen", "127.0.0.1:0",
                                      *extra_args],
                                     stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                     env=env)
        self.address = self._wait_listening(timeout_s=20.0)
        self._wait_serving(timeout_s=10.0)

    def _wait_listening(self, timeout_s):
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            ready, _, _ = select.select([self.proc.stdout], [], [], 0.2)
            if ready:
                line = self.proc.stdout.readline()
                if "listening on" in line:
                    return line.strip().rsplit(" ", 1)[-1]
            if self.proc.poll() is not None:
                raise RuntimeError(f"server exited {self.proc.returncode}: {self._stderr_text()}")
        self.stop()
        raise TimeoutError("server did not print 'listening on' in time")

    def _stderr_text(self):
        """What the server wrote to stderr (a subclass may send it elsewhere)."""
        return self.proc.stderr.read()

    def _wait_serving(self, timeout_s):
        from armplan import ArmPlannerClient, ArmplanError
        deadline = time.monotonic() + timeout_s
        with ArmPlannerClient(self.address, timeout_s=1.0, **self.client_options) as c:
            while time.monotonic() < deadline:
                try:
                    if c.health() == "SERVING":
                        return
                except ArmplanError:
                    time.sleep(0.05)
        raise TimeoutError("server never reported SERVING")

    def stop(self, sig=None):
        """Stops the server (SIGTERM) and returns (exit code, stderr)."""
        if self.proc.poll() is None:
            self.proc.terminate() if sig is None else self.proc.send_signal(sig)
            try:
                self.proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        return self.proc.returncode, self.proc.stderr.read()


@pytest.fixture(scope="module")
def server():
    s = Server()
    yield s
    s.stop()


@pytest.fixture
def armctl(server):
    """Runs armctl against the server; returns CompletedProcess."""
    def run(*args, timeout_s=30):
        return subprocess.run([*ARMCTL, "--server", server.address, *args],
                              capture_output=True, text=True, timeout=timeout_s)
    return run


@pytest.fixture
def client(server):
    from armplan import ArmPlannerClient
    with ArmPlannerClient(server.address, timeout_s=5.0) as c:
        yield c
