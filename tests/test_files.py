import pytest

from atr_tamp.files import atomic_write


def test_atomic_write_replaces_the_file_whole(tmp_path):
    path = tmp_path / "run" / "checkpoint.bin"
    atomic_write(path, lambda stream: stream.write(b"first"))
    atomic_write(path, lambda stream: stream.write(b"second"))
    assert path.read_bytes() == b"second"
    assert [p.name for p in path.parent.iterdir()] == ["checkpoint.bin"]


def test_a_failed_write_keeps_the_old_file_and_leaves_no_temporary(tmp_path):
    path = tmp_path / "curve.csv"
    atomic_write(path, lambda stream: stream.write(b"kept"))
    path.chmod(0o640)

    def crash(stream):
        stream.write(b"half")
        raise RuntimeError("killed midway")

    with pytest.raises(RuntimeError):
        atomic_write(path, crash)
    assert path.read_bytes() == b"kept"
    assert [p.name for p in tmp_path.iterdir()] == ["curve.csv"]
    atomic_write(path, lambda stream: stream.write(b"new"))
    assert path.stat().st_mode & 0o777 == 0o640
