"""A sweep's identity (robotfb.explore.identity): the digests it keys on, and what --resume
refuses, naming what differs."""

from pathlib import Path

import pytest

from robotfb.errors import RobotfbError
from robotfb.explore import identity as idn


def _ident(**kw):
    base = {"sweep": "s-1", "config": "c", "files": {}, "transient": 10.0, "robotfb": "1",
            "plugins": {}}  # fmt: skip
    return base | kw


def test_digested_keys_on_the_carried_digest_not_the_content():
    a = {"trajectory": {"name": "file", "path": "p.csv", "file_data": ("p.csv", "ab12", "AAAA")}}
    b = {"trajectory": {"name": "file", "path": "p.csv", "file_data": ("p.csv", "ab12", "BBBB")}}
    assert (
        idn.digested(a)
        == idn.digested(b)
        == {"trajectory": {"name": "file", "path": "p.csv", "file_data": ["p.csv", "ab12"]}}
    )
    plain = {"trajectory": {"name": "paper"}}
    assert idn.digested(plain) is plain
    assert idn.digest([1, {"b": 2, "a": 1}]) == idn.digest([1, {"a": 1, "b": 2}])


def test_file_digests_are_sha256_of_the_named_files(tmp_path):
    import hashlib

    f = tmp_path / "a.urdf"
    f.write_bytes(b"<robot/>")
    found = {}
    idn.file_digests({"robot": {"path": str(f)}, "x": [{"path": str(tmp_path / "none")}]}, found)
    assert found == {str(f): hashlib.sha256(b"<robot/>").hexdigest()[:16]}


def test_check_identity_names_what_differs():
    out = Path("s.csv")
    old = {"identity": _ident(files={"p.csv": "1111"})}
    with pytest.raises(RobotfbError, match=r"p\.csv changed since its rows were made"):
        idn.check_identity(old, _ident(files={"p.csv": "2222"}, sweep="s-2"), out, True)
    with pytest.raises(RobotfbError, match=r"another --transient \(10.0; this sweep's is 5.0\)"):
        idn.check_identity(old, _ident(files={"p.csv": "1111"}, transient=5.0), out, True)
    with pytest.raises(RobotfbError, match="made from other files"):
        idn.check_identity(old, _ident(), out, True)
    with pytest.raises(RobotfbError, match="no identity record"):
        idn.check_identity(None, _ident(), out, True)
    idn.check_identity(None, _ident(), out, False)
    idn.check_identity(old, _ident(files={"p.csv": "1111"}), out, True)
