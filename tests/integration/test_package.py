"""The client as a package: the checkout's armctl launcher, and `pip install -e clients/python`
into a throwaway venv (Debian's setuptools, no network) with its armctl console script."""
import os
import pathlib
import subprocess

from conftest import ROOT, STUBS_DIR

CLIENT_DIR = ROOT / "clients" / "python"


def _env_without_pythonpath(**extra):
    """The test's environment minus PYTHONPATH (conftest points it at the source tree, which
    would hide whether the launcher or the install finds the package by itself)."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env.update(extra)
    return env


def test_checkout_launcher_finds_the_build_trees_stubs(server, tmp_path):
    build_dir = pathlib.Path(STUBS_DIR).parents[1]  # <build>/clients/python
    r = subprocess.run([str(CLIENT_DIR / "armctl"), "--server", server.address, "health"],
                       capture_output=True, text=True, timeout=30, cwd=tmp_path,
                       env=_env_without_pythonpath(ARMPLAN_BUILD_DIR=str(build_dir)))
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "SERVING"


def test_editable_install_runs_armctl_from_the_source_and_build_trees(server, tmp_path):
    venv = tmp_path / "venv"
    subprocess.run(["/usr/bin/python3", "-m", "venv", "--system-site-packages", "--without-pip",
                    str(venv)], check=True, timeout=60)
    env = _env_without_pythonpath(ARMPLAN_PYTHON_STUBS_DIR=STUBS_DIR,
                                  PIP_DISABLE_PIP_VERSION_CHECK="1", PIP_NO_INPUT="1")
    # Debian's pip and setuptools come from the system site-packages; --no-index: no network.
    r = subprocess.run([str(venv / "bin" / "python"), "-m", "pip", "install", "--no-index",
                        "--no-build-isolation", "-e", str(CLIENT_DIR)],
                       capture_output=True, text=True, timeout=300, cwd=tmp_path, env=env)
    assert r.returncode == 0, r.stdout + r.stderr

    armctl = str(venv / "bin" / "armctl")
    r = subprocess.run([armctl, "--help"], capture_output=True, text=True, timeout=30,
                       cwd=tmp_path, env=env)
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith("usage: armctl "), r.stdout
    r = subprocess.run([armctl, "--server", server.address, "health"], capture_output=True,
                       text=True, timeout=30, cwd=tmp_path, env=env)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "SERVING"

    # Editable: the code is the checkout's, the stubs the build tree's, nothing copied.
    r = subprocess.run([str(venv / "bin" / "python"), "-c",
                        "import armplan.cli, armplan.v1.arm_planner_pb2 as pb; "
                        "print(armplan.cli.__file__); print(pb.__file__)"],
                       capture_output=True, text=True, timeout=30, cwd=tmp_path, env=env)
    assert r.returncode == 0, r.stderr
    cli_file, pb_file = map(pathlib.Path, r.stdout.split())
    assert cli_file == CLIENT_DIR / "armplan" / "cli.py"
    assert pb_file == pathlib.Path(STUBS_DIR).resolve() / "armplan" / "v1" / "arm_planner_pb2.py"
    # ... and neither the stubs nor the install's metadata land in the source tree.
    assert not (CLIENT_DIR / "armplan" / "v1").exists()
    assert not list(CLIENT_DIR.glob("*.egg-info"))
