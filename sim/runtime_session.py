"""One closed-loop session of the runtime process against the MuJoCo robot server, on loopback.

    s = run_session(Path("build/session"), "push-both", duration=5.0, sync="lockstep")
    s.metrics, s.stats, s.commands, s.csv()    # server metrics, runtime stats JSON, ...

Starts `python -m sim.robot_server` (port 0, written to a file), writes the runtime's config
(sim/runtime_config.py: the scenario's parameters plus the settings given), starts
build/runtime/ctl_runtime against that port and waits for both, every wait bounded in time.
With fault="kill" the server is killed (SIGKILL) when it reports its kill point. A scenario with
operator requests (pick-place) gets an operator port (a free one, or settings' operator_port): the
runtime binds it and the server sends the requests there (robot_server --operator-port).

    python -m sim.runtime_session OUT SCENARIO [--duration S] [--sync deadline|lockstep] [--set FIELD=VALUE]...

(the scenario's whole duration unless --duration)
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import signal
import socket
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from sim import scenarios
from sim.runtime_config import write_config

ROOT = Path(__file__).resolve().parents[1]
PICK_PLACE_KEYS = ("grasp_time_s", "contact_peak_ratio", "lift_slip_mm", "place_error_mm", "release_clearance_mm",
                   "box_dropped", "mode_failures")  # fmt: skip
RUNTIME = ROOT / "build" / "runtime" / "ctl_runtime"
SERVERS = {"python": "sim.robot_server", "c": "sim.robot_server_c"}  # the robot server's module


class SessionError(RuntimeError):
    """A process did not start, or did not finish in time; the message carries its output."""


@dataclass
class Session:
    folder: Path
    runtime_rc: int
    server_rc: int | None
    runtime_stderr: str
    server_stdout: str

    def _json(self, name: str) -> dict:
        p = self.folder / name
        return json.loads(p.read_text()) if p.exists() else {}

    @property
    def stats(self) -> dict:
        """The runtime's statistics JSON."""
        return self._json("runtime_stats.json")

    @property
    def metrics(self) -> dict:
        """sim.metrics of the server's run (empty if the server was killed)."""
        return self._json("server/metrics.json")

    @property
    def server(self) -> dict:
        return self._json("server/server.json")

    @property
    def commands(self) -> dict[str, np.ndarray]:
        p = self.folder / "server" / "commands.npz"
        return dict(np.load(p)) if p.exists() else {}

    @property
    def log(self) -> dict[str, np.ndarray]:
        p = self.folder / "server" / "log.npz"
        return dict(np.load(p)) if p.exists() else {}

    @property
    def operator(self) -> list[dict]:
        """Every OPERATOR_REPLY the server received (robot_server's operator.json), [] without one."""
        p = self.folder / "server" / "operator.json"
        return json.loads(p.read_text()) if p.exists() else []

    @property
    def sent_seqs(self) -> np.ndarray:
        return np.load(self.folder / "server" / "sent_seqs.npy")

    def csv(self) -> dict[str, np.ndarray]:
        """The runtime's log (every cycle it commanded): column -> array (state as text)."""
        with open(self.folder / "runtime_log.csv", newline="") as f:
            rows = list(csv.reader(f))
        head, body = rows[0], rows[1:]
        cols = {}
        for k, name in enumerate(head):
            values = [r[k] for r in body]
            cols[name] = np.array(values) if name == "state" else np.array(values, dtype=float)
        return cols


def free_udp_port() -> int:
    """A UDP port on 127.0.0.1 free now (the OS's choice; taken again by whoever binds it first)."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _wait_file(path: Path, proc: subprocess.Popen, timeout: float) -> str:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if path.exists():
            return path.read_text().strip()
        if proc.poll() is not None:
            break
        time.sleep(0.02)
    raise SessionError(f"the robot server did not write {path.name} within {timeout} s (rc {proc.poll()})")


def run_session(
    folder: Path,
    scenario: str,
    duration: float,
    sync: str = "lockstep",
    server_duration: float | None = None,
    fault: str = "none",
    fault_at: float = 2.5,
    seed: int = 0,
    settings: dict | None = None,
    signal_at: float | None = None,
    runtime: Path | None = None,
    timeout: float = 300.0,
    schedule: Path | None = None,
    mu: float | None = None,
    box_mass: float | None = None,
    server: str = "python",
) -> Session:
    """Runs the runtime (duration_s = duration) against the server (server_duration, default
    duration + hold_s + 0.5 s, or + 1.5 s free running) and returns what both left in `folder`. signal_at [s]: SIGTERM
    the runtime when the server's clock passes this time. schedule: a JSON schedule file the server
    runs instead of the scenario's (robot_server --schedule). mu, box_mass: the true pad friction and
    the box's mass [kg] in the server's scene (robot_server --mu, --box-mass). A scenario with
    operator requests gets an operator_port (settings' or a free one) on both sides. runtime: the
    ctl_runtime binary (None: the active robot's build/<robot>/ctl_runtime). server: "python"
    (sim.robot_server) or "c" (sim.robot_server_c: free running on the wall clock, sync deadline)."""
    if server not in SERVERS:
        raise ValueError(f"server must be one of {', '.join(SERVERS)}, got {server!r}")
    if server == "c" and sync != "deadline":
        raise ValueError("the C robot server runs on the wall clock only: sync must be 'deadline'")
    if runtime is None:  # the active robot's (sim/robot.py); WalkerX's is RUNTIME
        from sim import robot

        runtime = robot.active().runtime
    if not Path(runtime).exists():
        raise SessionError(f"{runtime} not found: run `make runtime` first")
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    sc = scenarios.get(scenario)
    s = {
        "sync": sync,
        "duration_s": duration,
        "startup_timeout_s": 60.0,
        "rt_priority": 0,
        "hold_s": 0.2,
        "stats_json": str(folder / "runtime_stats.json"),
        "log_csv": str(folder / "runtime_log.csv"),
    }
    if sc.start_opening is not None:
        # The server's sensors are noiseless: hands at rest (open, no contact) repeat every value
        # bit for bit, which the frozen check reads as a dead sensor (a real robot's torques and
        # F/T readings carry noise). Scenarios from a clamped start never rest that still.
        s["frozen_cycles"] = 0
    s.update(settings or {})
    if sc.operator and not int(s.get("operator_port", 0)):
        s["operator_port"] = free_udp_port()
    config = write_config(folder / "runtime.cfg", sc, **s)
    if server_duration is None:  # free running, the runtime may skip states: a second more
        server_duration = duration + float(s["hold_s"]) + (0.5 if sync == "lockstep" else 1.5)
    port_file = folder / "server.port"
    port_file.unlink(missing_ok=True)
    server_cmd = [
        sys.executable, "-m", SERVERS[server], scenario,
        "--duration", repr(server_duration), "--mode", "lockstep" if sync == "lockstep" else "free",
        "--fault", fault, "--fault-at", repr(fault_at), "--seed", str(seed), "--port-file", str(port_file),
        "--out", str(folder / "server"), "--metrics-duration", repr(min(duration, server_duration)),
    ]  # fmt: skip
    if signal_at is not None:
        server_cmd += ["--mark-at", repr(signal_at)]
    if schedule is not None:
        server_cmd += ["--schedule", str(schedule)]
    if mu is not None:
        server_cmd += ["--mu", repr(mu)]
    if box_mass is not None:
        server_cmd += ["--box-mass", repr(box_mass)]
    if int(s.get("operator_port", 0)):
        server_cmd += ["--operator-port", str(int(s["operator_port"]))]
    watch = fault == "kill" or signal_at is not None
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    server_out = open(folder / "server.out", "w")
    server = subprocess.Popen(
        server_cmd, cwd=ROOT, env=env, text=True, stdout=subprocess.PIPE if watch else server_out,
        stderr=subprocess.STDOUT,
    )  # fmt: skip
    runtime_proc = None
    try:
        port = _wait_file(port_file, server, 60.0)
        runtime_err = open(folder / "runtime.err", "w")
        runtime_proc = subprocess.Popen(
            [str(runtime), str(config), "--set", f"robot_port={port}"], stdout=runtime_err, stderr=subprocess.STDOUT
        )
        if watch:
            for line in server.stdout:  # ends when the server's stdout closes (it exits or is killed)
                server_out.write(line)
                if line.startswith("kill point"):
                    server.kill()
                elif line.startswith("mark"):
                    runtime_proc.send_signal(signal.SIGTERM)
        runtime_rc = runtime_proc.wait(timeout=timeout)
        server_rc = server.wait(timeout=timeout)
    except subprocess.TimeoutExpired as exc:
        raise SessionError(f"session did not finish within {timeout} s: {exc}") from exc
    finally:
        for p in (runtime_proc, server):
            if p is not None and p.poll() is None:
                p.kill()
                p.wait(timeout=10)
        server_out.close()
    return Session(
        folder,
        runtime_rc,
        server_rc,
        (folder / "runtime.err").read_text(),
        (folder / "server.out").read_text(),
    )


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m sim.runtime_session", description=__doc__.split("\n\n")[0])
    p.add_argument("out", type=Path)
    p.add_argument("scenario", choices=list(scenarios.SCENARIOS))
    p.add_argument("--duration", type=float, default=None, help="[s] (default: the scenario's)")
    p.add_argument("--server-duration", type=float, default=None)
    p.add_argument("--sync", choices=("lockstep", "deadline"), default="lockstep")
    p.add_argument("--fault", default="none")
    p.add_argument("--fault-at", type=float, default=2.5)
    p.add_argument("--server", choices=list(SERVERS), default="python", help="robot server (c: wall clock)")
    p.add_argument("--set", action="append", default=[], metavar="FIELD=VALUE")
    args = p.parse_args(argv)
    settings = dict(kv.split("=", 1) for kv in args.set)
    duration = scenarios.get(args.scenario).duration if args.duration is None else args.duration
    s = run_session(
        args.out, args.scenario, duration, args.sync, args.server_duration, args.fault, args.fault_at,
        settings=settings, timeout=duration * 10 + 120, server=args.server,
    )  # fmt: skip
    print(s.runtime_stderr, end="")
    print(s.server_stdout, end="")
    picked = {k: s.metrics[k] for k in PICK_PLACE_KEYS if s.metrics.get(k) is not None}
    if picked:  # the grasp lifecycle's outcome (sim/pick_place_metrics.py)
        print("server metrics: " + ", ".join(f"{k} {v:.4g}" if isinstance(v, float) else f"{k} {v}"
                                             for k, v in picked.items()))  # fmt: skip
    print(f"runtime exit {s.runtime_rc}, server exit {s.server_rc}; outputs in {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
