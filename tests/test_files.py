import os

import pytest

from strandrisk.fields.files import atomic_path, write_bytes_atomic


def test_atomic_write_replaces_or_leaves_the_old_file_and_no_temporary(tmp_path):
    target = tmp_path / "sub" / "record.json"
    write_bytes_atomic(target, b"first")
    assert target.read_bytes() == b"first"
    assert oct(os.stat(target).st_mode & 0o777) == oct(0o644)
    with pytest.raises(RuntimeError), atomic_path(target) as tmp:
        tmp.write_bytes(b"half")
        raise RuntimeError("killed mid-write")
    assert target.read_bytes() == b"first"  # untouched
    assert sorted(p.name for p in target.parent.iterdir()) == ["record.json"]  # no leftovers
    write_bytes_atomic(target, b"second")
    assert target.read_bytes() == b"second"
