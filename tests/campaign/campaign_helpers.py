"""Shared pieces of the campaign tests: small specs, a Dask scheduler and workers started
as separate processes, and a per-sample runner that kills its worker."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

from symosc.campaign.sample import run_sample

ROOT = Path(__file__).resolve().parents[2]
SMOKE = ROOT / "campaigns" / "smoke.toml"
#: The sample whose worker dies every time it runs it (killing_runner).
DOOMED = "robot=arm1 controller=ct_task scenario=step w_ratio=1.1 mass_scale=1.2"
#: A grid of one sample that raises: adm_pd on arm1, which has no [admittance] table.
RAISING_GRID = """
[[grid]]
robot = ["arm1"]
controller = ["adm_pd"]
scenario = ["step"]
"""
RAISING = "robot=arm1 controller=adm_pd scenario=step"


def killing_runner(settings, sample, folder, sha, error):
    """run_sample, except that the worker process running :data:`DOOMED` dies (SIGKILL)."""
    if sample.key == DOOMED:
        os.kill(os.getpid(), signal.SIGKILL)
    return run_sample(settings, sample, folder, sha, error)


def write_spec(path: Path, w_ratios, controllers=("ct_joint", "ct_task"), extra_grid: str = "") -> Path:
    """A campaign on arm1 (step, 1 s runs, T = 5 ms) over w_ratio × λ ∈ {1, 1.2}."""
    path.write_text(f"""[campaign]
seed = 11
metrics = ["rms_pos_m", "max_abs_tau", "late_error"]
control_dt = 0.005
duration = 1.0
effort_limits = false

[[grid]]
robot = ["arm1"]
controller = {list(controllers)!r}
scenario = ["step"]
w_ratio = {list(w_ratios)!r}
mass_scale = [1.0, 1.2]
{extra_grid}""".replace("'", '"'))
    return path


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class DaskProcesses:
    """``dask scheduler`` and ``dask worker`` processes on 127.0.0.1 (killed by :meth:`close`)."""

    def __init__(self, workers: int, folder: Path, timeout: float = 60.0):
        port = free_port()
        self.address = f"tcp://127.0.0.1:{port}"
        dask = [str(Path(sys.executable).with_name("dask"))]
        log = open(folder / "dask.log", "w")
        self.processes = [subprocess.Popen([*dask, "scheduler", "--host", "127.0.0.1", "--port", str(port),
                                            "--no-dashboard"], stdout=log, stderr=log, start_new_session=True)]
        for _ in range(workers):
            self.processes.append(subprocess.Popen(
                [*dask, "worker", self.address, "--host", "127.0.0.1", "--nthreads", "1", "--nworkers", "1",
                 "--no-dashboard", "--local-directory", str(folder)], stdout=log, stderr=log, start_new_session=True))
        from distributed import Client

        deadline = time.monotonic() + timeout
        with Client(self.address, timeout=f"{timeout}s") as client:
            client.wait_for_workers(workers, timeout=max(1.0, deadline - time.monotonic()))

    def close(self) -> None:
        for process in self.processes:
            if process.poll() is None:
                os.killpg(process.pid, signal.SIGKILL)
            process.wait(timeout=30)
