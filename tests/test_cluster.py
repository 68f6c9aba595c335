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
