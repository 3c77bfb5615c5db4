"""The engines a sweep runs on: local worker processes (default) or Ray tasks (`--ray`).

Both call sim.sweep.execute(run, campaign) for every run and hand each row to `on_row` as it
arrives, so they give the same rows (wall times aside). Each bounds a run by the campaign's
`timeout_s` and turns a run that exceeded it, or whose worker died, into an error row.

Local: N processes (spawned, so each has its own copy of the C controller's globals), each
taking one run at a time over a pipe; a worker that dies or runs over is replaced. Workers
ignore SIGINT: Ctrl-C reaches the driver alone, which stops them and keeps what has finished.
"""

from __future__ import annotations

import multiprocessing as mp
import signal
import time
from collections.abc import Callable
from multiprocessing.connection import wait

from sim.campaign import Campaign, Run
from sim.sweep import ROOT, SweepError, error_row, execute

POLL_S = 0.5  # [s] how often the driver looks at the clock between arrivals


def _worker(conn) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    while True:
        task = conn.recv()
        if task is None:
            return
        conn.send(execute(*task))


class _Worker:
    def __init__(self, ctx):
        self.conn, child = ctx.Pipe()
        self.proc = ctx.Process(target=_worker, args=(child,), daemon=True)
        self.proc.start()
        child.close()
        self.run: Run | None = None
        self.started = 0.0

    def give(self, run: Run, campaign: str) -> None:
        self.run, self.started = run, time.monotonic()
        self.conn.send((run, campaign))

    def stop(self, kill: bool = False) -> None:
        if kill:
            self.proc.kill()
        else:
            try:
                self.conn.send(None)
            except OSError:
                pass
        self.proc.join(timeout=5)
        if self.proc.is_alive():
            self.proc.kill()
            self.proc.join()
        self.conn.close()


def run_local(runs: list[Run], campaign: Campaign, n: int, on_row: Callable[[dict], None]) -> None:
    ctx = mp.get_context("spawn")
    pending = list(reversed(runs))
    pool = [_Worker(ctx) for _ in range(min(n, len(runs)))]
    try:
        while pending or any(w.run for w in pool):
            for k, w in enumerate(pool):
                if w.run is None and pending:
                    run = pending.pop()
                    try:
                        w.give(run, campaign.name)
                    except OSError:  # it died idle (killed between two runs): a new one takes the run
                        w.stop(kill=True)
                        pool[k] = w = _Worker(ctx)
                        w.give(run, campaign.name)
            busy = [w for w in pool if w.run is not None]
            wait([w.conn for w in busy] + [w.proc.sentinel for w in busy], timeout=POLL_S)
            for k, w in enumerate(pool):
                if w.run is None:
                    continue
                row, why = None, None
                try:
                    if w.conn.poll():
                        row = w.conn.recv()
                except (EOFError, OSError):
                    pass
                elapsed = time.monotonic() - w.started
                if row is None and not w.proc.is_alive():
                    why = f"worker died (exit code {w.proc.exitcode}) during the run"
                elif row is None and elapsed > campaign.timeout_s:
                    why = f"timed out: still running after {campaign.timeout_s:g} s (limit timeout_s)"
                if row is not None:
                    w.run = None
                    on_row(row)
                elif why is not None:
                    run, w.run = w.run, None
                    w.stop(kill=True)
                    pool[k] = _Worker(ctx)
                    on_row(error_row(run, campaign.name, why, elapsed))
    finally:
        for w in pool:
            w.stop(kill=w.run is not None)


def run_ray(runs: list[Run], campaign: Campaign, n: int, address: str, on_row: Callable[[dict], None]) -> None:
    """Ray tasks: a local Ray of n CPUs when address is '', else the cluster at address (where
    every node has the project installed, as `pip install -e .[ray]` does)."""
    try:
        import ray
    except ImportError:
        raise SweepError("--ray needs Ray, an optional extra: pip install -e '.[ray]'") from None
    import os

    from sim import robot

    path = os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")]))
    env = {"env_vars": {"PYTHONPATH": path, robot.ENV: robot.active().name}}  # the workers' robot
    if address:
        ray.init(address=address, runtime_env=env, log_to_driver=False)
    else:
        ray.init(num_cpus=n, include_dashboard=False, runtime_env=env, log_to_driver=False)
    try:
        task = ray.remote(num_cpus=1, max_retries=0)(execute)
        slots = max(1, int(ray.cluster_resources().get("CPU", n)))
        pending = list(reversed(runs))
        flying: dict = {}  # ref -> (run, started)
        while pending or flying:
            while pending and len(flying) < slots:
                run = pending.pop()
                flying[task.remote(run, campaign.name)] = (run, time.monotonic())
            ready, _ = ray.wait(list(flying), num_returns=1, timeout=POLL_S)
            for ref in ready:
                run, started = flying.pop(ref)
                try:
                    on_row(ray.get(ref))
                except Exception as exc:  # the worker crashed or the task was lost
                    on_row(error_row(run, campaign.name, f"ray task failed: {type(exc).__name__}: {exc}",
                                     time.monotonic() - started))  # fmt: skip
            now = time.monotonic()
            for ref, (run, started) in list(flying.items()):
                if now - started > campaign.timeout_s:
                    ray.cancel(ref, force=True)
                    del flying[ref]
                    why = f"timed out: still running after {campaign.timeout_s:g} s (limit timeout_s)"
                    on_row(error_row(run, campaign.name, why, now - started))
    finally:
        ray.shutdown()
