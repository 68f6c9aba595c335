"""``--cluster ADDRESS``: the address checked before any connection, and a connection whose
every wait is bounded.

An address is ``tcp://host:port`` or ``tls://host:port`` (a bare ``host:port`` is tcp; an IPv6
host goes in brackets, ``tcp://[::1]:8786``). Anything else (empty, another protocol such as
``ucx://`` or ``inproc://``, no host, no port, a port outside 1..65535, a bad IPv6 address) is
refused with one line naming the flag. Then: nothing listening is said at once; a port where no
Dask scheduler greets within :data:`CONNECT_TIMEOUT` s (a scheduler sends its handshake first)
is refused, as is a scheduler without a worker after :data:`WORKER_TIMEOUT` s.

``--cluster local`` starts a LocalCluster (:func:`local`) whose worker processes die with this
process however it ends (SIGKILL and SIGTERM included): a worker plugin
(:class:`DieWithParent`) gives each the local workers' mechanism,
:func:`robotfb.sim.batch.die_with_parent`. Dask's own watch of its parent is a Python thread,
which a worker busy in a compiled run can hold off for seconds.
"""

from __future__ import annotations

import os
from typing import Any

from distributed import WorkerPlugin

from robotfb.errors import RobotfbError

CONNECT_TIMEOUT = 10.0
"""Seconds ``--cluster ADDRESS`` waits for the scheduler to answer."""
WORKER_TIMEOUT = 10.0
"""Seconds ``--cluster ADDRESS`` waits for the scheduler to have a worker."""
SCHEMES = ("tcp", "tls")


def check_address(address: str) -> tuple[str, str, int]:
    """``(scheme, host, port)`` of a ``--cluster`` scheduler address.

    Raises
    ------
    RobotfbError
        For an empty address, another protocol than tcp / tls, no host or port, a port out of
        1..65535 or a bad IPv6 address.
    """
    import ipaddress

    where = f"--cluster {address!r}"
    text = address.strip()
    if not text:
        raise RobotfbError(
            "--cluster: the address is empty; give 'local' or a scheduler address such as "
            "tcp://host:8786"
        )
    scheme, sep, rest = text.partition("://")
    if not sep:
        scheme, rest = "tcp", text
    scheme = scheme.lower()
    if scheme not in SCHEMES:
        raise RobotfbError(
            f"{where}: the protocol {scheme}:// is not supported here; give "
            f"{' or '.join(s + '://' for s in SCHEMES)}host:port (or 'local')"
        )
    rest = rest.rstrip("/")
    if rest.startswith("["):
        host, close, tail = rest[1:].partition("]")
        if not close:
            raise RobotfbError(f"{where}: an IPv6 address needs its closing ']'")
        try:
            ipaddress.IPv6Address(host)
        except ValueError:
            raise RobotfbError(f"{where}: {host!r} is not an IPv6 address") from None
        if not tail.startswith(":"):
            raise RobotfbError(f"{where}: no port (e.g. tcp://[{host}]:8786)")
        port_text = tail[1:]
    else:
        if rest.count(":") > 1:
            raise RobotfbError(f"{where}: an IPv6 address goes in brackets, e.g. tcp://[::1]:8786")
        host, colon, port_text = rest.partition(":")
        if not colon:
            raise RobotfbError(f"{where}: no port (e.g. {scheme}://{host or 'host'}:8786)")
    if not host or any(c.isspace() or c in "/@?#" for c in host):
        raise RobotfbError(f"{where}: no valid host name")
    if not port_text.isdigit() or not 1 <= int(port_text) <= 65535:
        raise RobotfbError(f"{where}: the port must be a number in 1..65535 (got {port_text!r})")
    return scheme, host, int(port_text)


def connect(address: str) -> Any:
    """A Client of the scheduler at ``address`` with a worker, within the time limits."""
    import socket
    import threading

    import dask
    from distributed import Client

    scheme, host, port = check_address(address)
    silent = RobotfbError(
        f"--cluster {address}: no Dask scheduler answered within {CONNECT_TIMEOUT:g} s (is it a "
        "scheduler's port?)"
    )
    try:  # nothing listens: say so at once; a Dask scheduler greets first (its handshake)
        with socket.create_connection((host, port), timeout=CONNECT_TIMEOUT) as sock:
            if scheme == "tcp":
                sock.settimeout(CONNECT_TIMEOUT)
                try:
                    if not sock.recv(1):
                        raise silent
                except TimeoutError:
                    raise silent from None
    except OSError as exc:
        raise RobotfbError(f"--cluster {address}: cannot connect: {exc}") from None
    url = address.strip() if "://" in address else f"tcp://{address.strip()}"
    limit = f"{CONNECT_TIMEOUT:g}s"
    got: dict[str, Any] = {}

    def connect() -> None:
        try:
            with dask.config.set({"distributed.comm.timeouts.connect": limit}):
                got["client"] = Client(url, timeout=limit)
        except Exception as exc:  # a port that is not a Dask scheduler, a failed handshake
            got["error"] = exc

    th = threading.Thread(target=connect, daemon=True)  # a hard bound on the whole handshake
    th.start()
    th.join(2 * CONNECT_TIMEOUT + 1)
    if "client" not in got:
        exc = got.get("error")
        if exc is None:
            raise silent
        first = (str(exc).splitlines() or [""])[0]
        raise RobotfbError(f"{silent}: {type(exc).__name__}: {first}") from None
    client = got["client"]
    try:
        client.wait_for_workers(1, timeout=WORKER_TIMEOUT)
    except Exception:
        client.close()
        raise RobotfbError(
            f"--cluster {address}: the scheduler has no workers (none joined within "
            f"{WORKER_TIMEOUT:g} s); start some with: dask worker {url}"
        ) from None
    return client


class DieWithParent(WorkerPlugin):
    """A worker plugin: a worker process that is a child of process ``parent`` dies with it
    (:func:`robotfb.sim.batch.die_with_parent`: the kernel's parent-death signal and a watch
    of the parent's pid)."""

    def __init__(self, parent: int) -> None:
        self.parent = parent

    def setup(self, worker: Any) -> None:  # pragma: no cover - in workers
        """Run in each worker process when it joins."""
        from robotfb.sim.batch import die_with_parent

        if os.getppid() == self.parent:  # a worker process of this process's LocalCluster
            die_with_parent(self.parent)


def local(workers: int) -> tuple[Any, Any]:
    """``(LocalCluster, Client)`` of ``workers`` single-threaded worker processes that die
    with this process (:class:`DieWithParent`)."""
    from distributed import Client, LocalCluster

    lc = LocalCluster(n_workers=workers, threads_per_worker=1, dashboard_address=None)
    client = Client(lc)
    client.register_plugin(DieWithParent(os.getpid()), name="robotfb-die-with-parent")
    return lc, client
