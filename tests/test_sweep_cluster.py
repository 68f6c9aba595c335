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
    blocked = sys.argv[1]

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
        [sys.executable, "-c", SERVER, "arm.urdf"],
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
