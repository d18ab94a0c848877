"""Atomic output files: readable as open() would make them, permissions kept on replace."""

from __future__ import annotations

import os
import stat

from px4_smc.io_util import atomic_write_text


def _mode(p) -> int:
    return stat.S_IMODE(os.stat(p).st_mode)


def test_new_file_gets_the_umask_mode_not_mkstemps_0600(tmp_path):
    mask = os.umask(0o022)
    try:
        import importlib

        import px4_smc.io_util as io_util

        importlib.reload(io_util)  # the mode is read from the umask at import
        p = tmp_path / "report.md"
        io_util.atomic_write_text(p, "x\n")
        assert _mode(p) == 0o644 and p.read_text() == "x\n"
    finally:
        os.umask(mask)
        importlib.reload(io_util)


def test_replacing_keeps_the_files_permissions(tmp_path):
    p = tmp_path / "gains.yaml"
    p.write_text("old\n")
    os.chmod(p, 0o640)
    atomic_write_text(p, "new\n")
    assert _mode(p) == 0o640 and p.read_text() == "new\n"
    assert [q.name for q in tmp_path.iterdir()] == ["gains.yaml"]  # no temporary left behind
