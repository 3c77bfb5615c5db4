"""make bundle: the deploy tarball unpacks in an empty folder and builds with a C compiler and make
alone, no Python on the PATH (as ../shared/checks/bundle-builds does), and it is reproducible."""

from __future__ import annotations

import hashlib
import json
import os
import re
import shutil
import subprocess
import sys
import tarfile
from pathlib import Path

import pytest
from runtime_fixtures import ROOT, build

TOOLS = (
    "cc gcc c99 make sh bash dash ar ranlib ld as cpp cp mv rm mkdir rmdir cat sed awk grep find xargs tar gzip "
    "install uname dirname basename tr printf echo test true false env touch chmod ln ls sort head tail wc date nproc "
    "expr"
).split()


def write(out: Path) -> Path:
    """python -m deploy.bundle --out OUT (what make bundle runs)."""
    cmd = [sys.executable, "-m", "deploy.bundle", "--out", str(out), "--runtime", str(build())]
    subprocess.run(cmd, cwd=ROOT, check=True, capture_output=True, timeout=300)
    return out


@pytest.fixture(scope="module")
def tarball(tmp_path_factory) -> Path:
    return write(tmp_path_factory.mktemp("bundle") / "walkerx-runtime.tar.gz")


def test_the_bundle_holds_sources_licence_readme_and_build_script(tarball, tmp_path):
    with tarfile.open(tarball) as tar:
        names = set(tar.getnames())
    top = "walkerx-runtime"
    for name in ("Makefile", "build.sh", "README.md", "walkerx.cfg", "BUNDLE.json", "src/osqp/LICENSE",
                 "src/runtime_c/ctl.c", "src/runtime_c/rt/main.c", "src/runtime_c/Makefile",
                 "src/generated/walkerx/walkerx_config.h", "src/osqp/src/osqp_api.c"):  # fmt: skip
        assert f"{top}/{name}" in names, name
    assert not any("/fmu/" in n or n.endswith(".py") for n in names)
    # the config files its README names are the one it ships
    with tarfile.open(tarball) as tar:
        readme = tar.extractfile(f"{top}/README.md").read().decode()
    named = set(re.findall(r"[\w.-]+\.cfg", readme))
    assert named == {"walkerx.cfg"}, named
    # reproducible: the same bytes a second time
    again = write(tmp_path / "again.tar.gz")
    assert hashlib.sha256(again.read_bytes()).digest() == hashlib.sha256(tarball.read_bytes()).digest()


def test_it_builds_with_only_a_c_compiler_and_make(tarball, tmp_path):
    root = tmp_path / "empty"
    root.mkdir()
    with tarfile.open(tarball) as tar:
        tar.extractall(root, filter="data")
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    for tool in TOOLS:
        path = shutil.which(tool)
        if path:
            (bin_dir / tool).symlink_to(path)
    assert not any(shutil.which(p, path=str(bin_dir)) for p in ("python", "python3"))
    env = {"PATH": str(bin_dir), "HOME": str(tmp_path)}
    folder = root / "walkerx-runtime"
    r = subprocess.run(["make"], cwd=folder, env=env, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    exe = folder / "build" / "ctl_runtime"
    assert exe.exists() and os.access(exe, os.X_OK)
    r = subprocess.run([str(exe), "--check", "walkerx.cfg"], cwd=folder, env=env, capture_output=True, text=True)
    assert r.returncode == 0 and "valid" in r.stdout, r.stderr
    info = json.loads((folder / "BUNDLE.json").read_text())
    assert info["spec_hash"] == json.loads((ROOT / "generated/walkerx/manifest.json").read_text())["spec_hash"]
    for name, digest in info["files"].items():
        assert hashlib.sha256((folder / name).read_bytes()).hexdigest() == digest, name
    _switching_the_network_flag_rebuilds(folder, env)


def _switching_the_network_flag_rebuilds(folder: Path, env: dict) -> None:
    """make RT_ALLOW_NETWORK=1 after a plain make rebuilds (it said "up to date" and left the binary
    loopback-only), and a plain make after it goes back."""

    def check_network() -> subprocess.CompletedProcess:
        exe = folder / "build" / "ctl_runtime"
        cmd = [str(exe), "--check", "walkerx.cfg", "--set", "robot_address=192.168.1.10"]
        return subprocess.run(cmd, cwd=folder, env=env, capture_output=True, text=True)

    assert check_network().returncode == 2
    r = subprocess.run(["make", "RT_ALLOW_NETWORK=1"], cwd=folder, env=env, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0 and "-DRT_ALLOW_NETWORK" in r.stdout, r.stdout[-2000:] + r.stderr[-2000:]
    r = check_network()
    assert r.returncode == 0 and "network: any IPv4 address" in r.stdout, r.stderr
    r = subprocess.run(["make"], cwd=folder, env=env, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0 and "-DRT_ALLOW_NETWORK" not in r.stdout
    assert check_network().returncode == 2
    r = subprocess.run(["make"], cwd=folder, env=env, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0 and "rt/main.c" not in r.stdout  # and nothing to do the second time
