"""A sweep on a real Dask scheduler whose worker runs in another working directory and cannot
read the client's files: every row completes, with the local run's results (the resolved
configuration carries the URDF's text; robotfb.config_files.self_contained)."""

import csv
import json
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
from typer.testing import CliRunner

from robotfb.cli import app

EXAMPLE_URDF = Path(__file__).parent.parent / "examples" / "planar2.urdf"
TIMING = {"wall_time", "real_time_factor"}

# a scheduler and one worker in this subprocess (cwd: another directory); an audit hook refuses
# every open() of the client's URDF, as on a worker that does not share the file system
SERVER = textwrap.dedent(
    """
    import os, sys
    blocked = tuple(sys.argv[1:])

    def refuse(event, args):
        if event == "open" and args and isinstance(args[0], (str, bytes, os.PathLike)):
            if os.fsdecode(args[0]).endswith(blocked):
                raise PermissionError(f"not on this worker: {os.fsdecode(args[0])}")

    sys.addaudithook(refuse)
    import asyncio
    from distributed import Scheduler, Worker

    async def main():
        async with Scheduler(host="127.0.0.1", port=0, dashboard_address="127.0.0.1:0") as s:
            async with Worker(s.address, nthreads=1, host="127.0.0.1", dashboard=False):
                print(s.address, flush=True)
                # until the test closes stdin
                await asyncio.get_running_loop().run_in_executor(None, sys.stdin.read)

    asyncio.run(main())
    """
)


def rows(path):
    with path.open(newline="") as fh:
        return {
            r["run"]: {k: v for k, v in r.items() if k not in TIMING} for r in csv.DictReader(fh)
        }


@pytest.fixture
def worker_elsewhere(tmp_path):
    pytest.importorskip("distributed")
    elsewhere = tmp_path / "worker"
    elsewhere.mkdir()
    proc = subprocess.Popen(
        [sys.executable, "-c", SERVER, "arm.urdf", "path.csv", "path.npz"],
        cwd=elsewhere, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
        text=True,
    )  # fmt: skip
    try:
        address = proc.stdout.readline().strip()
        assert address.startswith("tcp://127.0.0.1:"), address
        yield address
    finally:
        proc.stdin.close()
        try:
            proc.wait(timeout=60)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=10)


def test_sweep_with_a_relative_urdf_on_a_worker_elsewhere(tmp_path, monkeypatch, worker_elsewhere):
    client = tmp_path / "client"
    client.mkdir()
    (client / "arm.urdf").write_text(EXAMPLE_URDF.read_text())
    monkeypatch.chdir(client)
    args = ["sweep", "--robot", "urdf:arm.urdf", "--vary", "gains.Ko1=30,60", "--duration",
            "0.3", "--json"]  # fmt: skip
    local = CliRunner().invoke(app, [*args, "--jobs", "1", "--out", "local.csv"])
    assert local.exit_code == 0, local.output
    remote = CliRunner().invoke(app, [*args, "--cluster", worker_elsewhere, "--out", "remote.csv"])
    assert remote.exit_code == 0, remote.output
    counts = json.loads(remote.stdout)["counts"]
    assert counts == {"completed": 2, "stopped": 0, "refused": 0, "failed": 0}
    a, b = rows(client / "local.csv"), rows(client / "remote.csv")
    assert sorted(a) == sorted(b) == ["0", "1"]
    assert a == b  # every column but the timings, the sweep's hash included


def test_the_worker_cannot_read_the_file_itself(tmp_path, worker_elsewhere):
    """The check above is not vacuous: a configuration that carries no text is refused there."""
    from distributed import Client

    from robotfb.explore.runner import run_rows

    arm = tmp_path / "arm.urdf"
    arm.write_text(EXAMPLE_URDF.read_text())
    data = {"robot": {"name": "urdf", "path": str(arm)}, "simulation": {"duration": 0.1}}
    with Client(worker_elsewhere, timeout="30s") as c:
        got, _ = c.submit(run_rows, [(0, data)], 10.0, 1, pure=False).result(timeout=300)
    arm.unlink()  # the worker's hook refuses the file; here it is simply gone
    assert got[0]["status"] == "refused" and "not on this worker" in got[0]["message"]


@pytest.mark.parametrize("suffix", ["csv", "npz"])
def test_sweep_with_a_trajectory_file_on_a_worker_elsewhere(tmp_path, monkeypatch,
                                                           worker_elsewhere, suffix):  # fmt: skip
    """--trajectory file: the task carries the file's content (trajectories.from_file.carry),
    so a worker that cannot open it (another cwd, the audit hook) gives the local rows; an
    edited file is another sweep (--resume refuses, naming the file)."""
    import numpy as np

    client = tmp_path / "client"
    client.mkdir()
    t = np.linspace(0.0, 3.0, 7)
    x = np.vstack([0.95 + 0.005 * t, 0.65 + 0 * t]).T
    name = f"path.{suffix}"
    if suffix == "npz":
        np.savez(client / name, t=t, x=x)
    else:
        lines = [f"{a:.17g},{b:.17g},{c:.17g}\n" for a, (b, c) in zip(t, x, strict=True)]
        (client / name).write_text("".join(lines))
    monkeypatch.chdir(client)
    args = ["sweep", "--trajectory", "file", "--set", f"trajectory.path={name}", "--vary",
            "gains.Ko1=30,60", "--duration", "0.3", "--json"]  # fmt: skip
    local = CliRunner().invoke(app, [*args, "--jobs", "1", "--out", "local.csv"])
    assert local.exit_code == 0, local.output
    remote = CliRunner().invoke(app, [*args, "--cluster", worker_elsewhere, "--out", "remote.csv"])
    assert remote.exit_code == 0, remote.output
    assert json.loads(remote.stdout)["counts"]["completed"] == 2
    a, b = rows(client / "local.csv"), rows(client / "remote.csv")
    assert sorted(a) == ["0", "1"] and a == b
    if suffix == "csv":
        (client / name).write_text((client / name).read_text().replace("0.65", "0.651"))
        again = CliRunner().invoke(app, [*args, "--jobs", "1", "--out", "local.csv", "--resume"])
        assert again.exit_code == 2 and f"{name} changed since its rows were made" in again.output
