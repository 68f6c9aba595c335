"""``--cluster`` addresses: checked before any connection, one line naming the flag."""

import pytest

from robotfb.errors import RobotfbError
from robotfb.explore import cluster

BAD_ADDRESSES = [
    ("", "empty"),
    ("   ", "empty"),
    ("somehost", "no port"),
    ("tcp://somehost", "no port"),
    ("tcp://somehost:", "port"),
    ("tcp://somehost:0", "1..65535"),
    ("tcp://somehost:99999", "1..65535"),
    ("tcp://somehost:port", "1..65535"),
    ("tcp://:8786", "host"),
    ("ucx://somehost:8786", "ucx://"),
    ("inproc://192.0.2.2/1/1", "inproc://"),
    ("ws://somehost:8786", "ws://"),
    ("tcp://[::1", "']'"),
    ("tcp://[zz::q]:8786", "IPv6"),
    ("tcp://::1:8786", "brackets"),
    ("tcp://[::1]", "no port"),
    ("tcp://some host:8786", "host"),
]


@pytest.mark.parametrize(("address", "msg"), BAD_ADDRESSES)
def test_cluster_addresses_are_checked_before_connecting(address, msg):
    with pytest.raises(RobotfbError, match="--cluster") as exc:
        cluster.check_address(address)
    assert msg in str(exc.value) and "\n" not in str(exc.value)


@pytest.mark.parametrize(
    ("address", "want"),
    [("tcp://h:8786", ("tcp", "h", 8786)), ("h:1", ("tcp", "h", 1)),
     ("tls://[::1]:8786", ("tls", "::1", 8786)),
     ("TCP://10.0.0.1:8786/", ("tcp", "10.0.0.1", 8786))],
)  # fmt: skip
def test_good_cluster_addresses(address, want):
    assert cluster.check_address(address) == want


def _children(pid: int) -> set[int]:
    """Every live (not zombie) descendant of ``pid``, from /proc."""
    import os

    parent = {}
    for d in os.listdir("/proc"):
        if d.isdigit():
            try:
                with open(f"/proc/{d}/stat") as f:
                    fields = f.read().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if fields[0] != "Z":
                parent[int(d)] = int(fields[1])
    out, todo = set(), [pid]
    while todo:
        p = todo.pop()
        kids = {c for c, pp in parent.items() if pp == p}
        out |= kids
        todo.extend(kids)
    return out


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


@pytest.mark.skipif(not __import__("sys").platform.startswith("linux"), reason="/proc")
@pytest.mark.parametrize("sig", ["SIGKILL", "SIGTERM"])
def test_local_cluster_workers_die_with_the_sweep(tmp_path, sig):
    """``sweep --cluster local``: SIGKILL or SIGTERM of the sweep while its LocalCluster
    workers run leaves no worker process alive 5 s later (cluster.DieWithParent)."""
    import signal
    import subprocess
    import sys
    import time
    from pathlib import Path

    exe = str(Path(sys.executable).with_name("robotfb"))
    out = tmp_path / "s.csv"
    proc = subprocess.Popen(
        [exe, "sweep", "--vary", "gains.Kc=5:50:5000", "--duration", "1", "--cluster", "local",
         "--jobs", "2", "--out", str(out)],
        cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )  # fmt: skip
    try:
        deadline = time.monotonic() + 120
        kids: set[int] = set()
        while time.monotonic() < deadline and proc.poll() is None:
            kids = _children(proc.pid)
            if len(kids) >= 2 and out.is_file() and out.read_text().count("\n") > 2:
                break  # workers running tasks: rows are written
            time.sleep(0.2)
        assert proc.poll() is None and len(kids) >= 2, "the sweep did not start its workers"
        kids = _children(proc.pid)
        proc.send_signal(getattr(signal, sig))
        proc.wait(timeout=30)
        time.sleep(5)
        left = {k: open(f"/proc/{k}/cmdline").read()[-80:] for k in kids if _alive(k)}
        assert left == {}, f"alive 5 s after {sig}: {left}"
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        for k in _children(proc.pid):
            try:
                os_kill = __import__("os").kill
                os_kill(k, signal.SIGKILL)
            except OSError:
                pass
