"""runtime_c/rt/config.c through `ctl_runtime --check` / `--print-config`: every error names the
file, the line and the field, and what is allowed; valid files round-trip exactly."""

from __future__ import annotations

import os
import signal
import subprocess
import time

import pytest
from runtime_fixtures import build

from sim import scenarios
from sim.runtime_config import config_text, generated_spec_hash


def _run(*args, cwd=None) -> subprocess.CompletedProcess:
    return subprocess.run([str(build()), *map(str, args)], capture_output=True, text=True, timeout=30, cwd=cwd)


def test_the_printed_defaults_are_a_valid_config_and_round_trip(tmp_path):
    printed = _run("--print-config")
    assert printed.returncode == 0, printed.stderr
    assert "K_obs = 50 50" in printed.stdout and "sync = deadline" in printed.stdout
    path = tmp_path / "robot.cfg"
    path.write_text(printed.stdout)
    r = _run("--check", path)
    assert r.returncode == 0 and "valid" in r.stdout, r.stderr
    assert _run("--print-config", path).stdout == printed.stdout


def test_a_scenario_config_reads_back_exactly(tmp_path):
    path = tmp_path / "push-both.cfg"
    path.write_text(config_text(scenarios.get("constant-12n"), sync="lockstep", duration_s=5.0, rt_priority=0))
    assert _run("--check", path).returncode == 0
    printed = _run("--print-config", path).stdout
    assert "constant_mode = 1\n" in printed and "constant_internal_force = 12\n" in printed
    assert "sync = lockstep" in printed and "rt_priority = 0" in printed
    # an element, a broadcast, and --set over the file
    path.write_text("K_obs[3] = 40\nK_a = 5\n")
    printed = _run("--print-config", path, "--set", "mu=0.125", "--set", "q_max[0] = 0.5").stdout
    assert "K_obs = 50 50 50 40 50" in printed and "K_a = 5 5 5 5 5 5\n" in printed
    assert "\nmu = 0.125\n" in printed and "q_max = 0.5 1.66" in printed


def test_a_config_names_its_spec_and_one_for_another_spec_is_refused(tmp_path):
    spec_hash = generated_spec_hash()
    path = tmp_path / "robot.cfg"
    path.write_text(config_text(None, rt_priority=0))
    assert f"spec_hash = {spec_hash}\n" in path.read_text()
    r = _run("--check", path)
    assert r.returncode == 0 and f"spec {spec_hash}," in r.stdout, r.stderr  # the whole hash
    other = "0123456789abcdef" * 4
    path.write_text(config_text(None, spec_hash=other))
    r = _run("--check", path)
    assert r.returncode == 2 and f"robot.cfg:3: spec_hash: the config is for spec {other[:16]}" in r.stderr, r.stderr
    assert f"runs walkerx spec {spec_hash}" in r.stderr
    assert _run("--check", path, "--set", f"spec_hash={spec_hash}").returncode == 0
    path.write_text(config_text(None, spec_hash=None))  # no spec_hash: not checked
    assert "spec_hash" not in path.read_text() and _run("--check", path).returncode == 0


def test_the_start_prints_the_spec_hash(tmp_path):
    path = tmp_path / "robot.cfg"
    path.write_text(config_text(None, rt_priority=0, lock_memory=0, startup_timeout_s=0.05))
    r = _run(path)
    assert r.returncode == 4 and f"ctl_runtime: walkerx spec {generated_spec_hash()}, 127.0.0.1:" in r.stderr, r.stderr


BAD = [
    ("K_aa = 1", "robot.cfg:2: K_aa: unknown field"),
    ("K_a = 1 2", "robot.cfg:2: K_a: expected 6 values (or 1 for all), got 2"),
    ("mu = abc", "robot.cfg:2: mu: 'abc' is not a number"),
    ("mu = nan", "robot.cfg:2: mu: 'nan' is not a finite number"),
    ("K_obs[14] = 1", "robot.cfg:2: K_obs[14]: index 14 out of range"),
    ("stale_cycles = 0", "robot.cfg:2: stale_cycles: 0 is outside [1, "),
    ("rx_wait_us = 2.5", "robot.cfg:2: rx_wait_us: '2.5' is not an integer (expected decimal digits, in [0, 900])"),
    # integers written as strtod would read them (hex, a trailing point, an exponent), not as integers
    ("stale_cycles = 0x10", "robot.cfg:2: stale_cycles: '0x10' is not an integer (expected decimal digits, in [1, "),
    ("stale_cycles = 5.", "robot.cfg:2: stale_cycles: '5.' is not an integer"),
    ("stale_cycles = 1e1", "robot.cfg:2: stale_cycles: '1e1' is not an integer"),
    ("mu = 0x1p-3", "robot.cfg:2: mu: '0x1p-3' is not a number (expected decimal numbers such as 2, -0.5 or 1e-3)"),
    ("cpu = 64", f"robot.cfg:2: cpu: 64 is outside [-1, {os.cpu_count() - 1}] (this machine has {os.cpu_count()} CPUs"),
    ("stats_json = /nonexistent/stats.json", "robot.cfg:2: stats_json: cannot create '/nonexistent/stats.json': "),
    ("log_csv = /tmp", "robot.cfg:2: log_csv: '/tmp' is a folder (expected a file path)"),
    ("sync = sometimes", "robot.cfg:2: sync: 'sometimes' is neither deadline nor lockstep"),
    ("hold_s = -1", "robot.cfg:2: hold_s: -1 is outside [0, 3600]"),
    ("mu", "robot.cfg:2: 'mu': expected 'field = value'"),
    ("mu = 0.1\nmu = 0.2", "robot.cfg:3: mu: set twice (first on line 2)"),
    ("q_max[3] = 0.5", "robot.cfg:2: q_max[3]: 0.5 is above the robot's limit 0 (allowed: (q_min[3], 0])"),
    ("q_min[0] = 1", "robot.cfg:2: q_min[0]: 1 is not below q_max[0] = 0.87"),
    ("v_max = 4", "robot.cfg:2: v_max[0]: 4 is outside (0, 3], the robot's limit"),
    ("robot_address = 10.0.0.2", "robot.cfg:2: robot_address: 10.0.0.2 is not a loopback address"),
    ("local_address = 0.0.0.0", "robot.cfg:2: local_address: 0.0.0.0 is not a loopback address"),
    ("robot_address = localhost", "robot.cfg:2: robot_address: 'localhost' is not a dotted IPv4 address"),
    ("operator_port = 70000", "robot.cfg:2: operator_port: 70000 is outside [0, 65535]"),
    (
        "local_port = 47010\noperator_port = 47010",
        "robot.cfg:3: operator_port: 47010 is local_port's, the robot link's",
    ),
    ("operator_port = 47000", "robot.cfg:2: operator_port: 47000 is robot_port on the same address, the robot's"),
    ("operator_address = 10.1.1.1", "robot.cfg:2: operator_address: 10.1.1.1 is not a loopback address"),
    ("link_loss_max = 2000", "robot.cfg:2: link_loss_max: 2000 is more than link_window = 1000"),
    ("B_a[2] = -1", "robot.cfg:2: B_a[2]: -1 is outside (0, inf] [N s/m | N m s/rad]"),
    ("mu = 0", "robot.cfg:2: mu[0]: 0 is outside (0, 2] [1]"),
    ("k_p = 101", "robot.cfg:2: k_p[0]: 101 is outside [0, 100] [1]"),
]


@pytest.mark.parametrize("line, message", BAD, ids=[b[0].split()[0] for b in BAD])
def test_check_names_the_bad_field(tmp_path, line, message):
    path = tmp_path / "robot.cfg"
    path.write_text(f"# a config\n{line}\n")
    r = _run("--check", path, cwd=tmp_path)
    assert r.returncode == 2, (r.stdout, r.stderr)
    assert message in r.stderr, r.stderr


def test_bad_arguments(tmp_path):
    assert _run().returncode == 2
    assert _run("--check", tmp_path / "missing.cfg").returncode == 2
    assert "cannot open" in _run("--check", tmp_path / "missing.cfg").stderr
    (tmp_path / "ok.cfg").write_text("")
    r = _run("--check", tmp_path / "ok.cfg", "--set", "mu")
    assert r.returncode == 2 and "expected FIELD=VALUE" in r.stderr
    r = _run("--check", tmp_path / "ok.cfg", "--set", "tau_max=-3")
    assert r.returncode == 2 and "--set: tau_max: -3 is outside" in r.stderr


def test_a_folder_is_not_a_valid_config(tmp_path):
    r = _run("--check", tmp_path)
    assert r.returncode == 2 and f"{tmp_path}: cannot read: Is a directory" in r.stderr, (r.stdout, r.stderr)


def test_a_loopback_only_build_says_so_and_how_to_change_it(tmp_path):
    path = tmp_path / "robot.cfg"
    path.write_text("")
    assert "network: loopback only" in _run("--check", path).stdout
    r = _run("--check", path, "--set", "robot_address=192.168.1.10")
    assert r.returncode == 2 and "--set robot_address: 192.168.1.10 is not a loopback address" in r.stderr
    assert "rebuild it with `make RT_ALLOW_NETWORK=1`" in r.stderr


def test_the_start_refuses_an_unwritable_stats_json_before_running(tmp_path):
    path = tmp_path / "robot.cfg"
    path.write_text("rt_priority = 0\nstartup_timeout_s = 30\nstats_json = %s\n" % (tmp_path / "no" / "s.json"))
    r = subprocess.run([str(build()), path], capture_output=True, text=True, timeout=10)  # no robot: it would wait
    assert r.returncode == 2 and "robot.cfg:3: stats_json: cannot create" in r.stderr, r.stderr


def test_a_stats_json_that_fails_to_write_at_exit_is_a_nonzero_exit(tmp_path):
    """/dev/full opens for writing and fails on flush (ENOSPC): a run that ends cleanly (SIGTERM
    in start-up) must not exit 0 without its statistics."""
    path = tmp_path / "robot.cfg"
    path.write_text("rt_priority = 0\nlock_memory = 0\nstartup_timeout_s = 30\nstats_json = /dev/full\n")
    p = subprocess.Popen([str(build()), path], stderr=subprocess.PIPE, text=True)
    try:
        assert "<-> robot" in p.stderr.readline()  # started: the signal handlers are in place
        time.sleep(0.1)
        p.send_signal(signal.SIGTERM)
        err = p.stderr.read()
        assert p.wait(timeout=10) == 5, err
    finally:
        if p.poll() is None:
            p.kill()
    assert "stats_json: writing /dev/full failed: No space left on device" in err
