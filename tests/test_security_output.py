"""Output is written safely: only a regular file (or nothing) is replaced, atomically;
a FIFO and standard output ('-o -') are written through; a device node, socket or
directory is refused and left as it is. Through RenderImage.save and the CLI."""

import os
import socket
import stat
import threading

import pytest
from helpers import PNG, one_line_error, run_cli

from symgen import InputError
from symgen.render.image import RenderImage


def _img():
    return RenderImage.empty(2, 3)


def _cli(*args, timeout=180, **kw):
    """A 4 x 4 render whose output (bytes) goes where args say."""
    return run_cli("render", "schwarzschild", "--size", "4x4", "-q", *args, timeout=timeout, text=False, **kw)


@pytest.mark.skipif(os.geteuid() != 0, reason="mknod needs root")
def test_a_device_node_is_not_replaced(tmp_path):
    dev = tmp_path / "null"
    os.mknod(dev, stat.S_IFCHR | 0o666, os.makedev(1, 3))  # a copy of /dev/null
    with pytest.raises(InputError, match=r"character device.*only regular files"):
        _img().save(dev)
    assert stat.S_ISCHR(os.lstat(dev).st_mode)
    one_line_error(_cli("-o", dev), dev, "character device")
    assert stat.S_ISCHR(os.lstat(dev).st_mode)
    assert [p.name for p in tmp_path.iterdir()] == ["null"]  # no temporary file left


def test_a_socket_is_not_replaced(tmp_path):
    path = tmp_path / "sock"
    s = socket.socket(socket.AF_UNIX)
    s.bind(str(path))
    try:
        with pytest.raises(InputError, match="socket"):
            _img().save(path)
        assert stat.S_ISSOCK(os.lstat(path).st_mode)
    finally:
        s.close()


def _read_fifo(path, box):
    with open(path, "rb") as fh:
        box["data"] = fh.read()


@pytest.mark.parametrize("how", ["api", "cli"])
def test_a_fifo_is_written_through(tmp_path, how):
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    box = {}
    reader = threading.Thread(target=_read_fifo, args=(fifo, box), daemon=True)
    reader.start()
    if how == "api":
        _img().save(fifo)
    else:
        out = _cli("-o", fifo)
        assert out.returncode == 0, out.stderr.decode()[-2000:]
    reader.join(60)
    assert not reader.is_alive(), "nothing was written into the FIFO"
    assert box["data"].startswith(PNG)
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode)  # still a FIFO, not replaced by a file


def test_dash_writes_the_png_to_standard_output(tmp_path):
    out = _cli("-o", "-", cwd=tmp_path)
    assert out.returncode == 0, out.stderr.decode()[-2000:]
    assert out.stdout.startswith(PNG)
    import io

    from PIL import Image

    assert Image.open(io.BytesIO(out.stdout)).size == (4, 4)
    assert not (tmp_path / "-").exists()


def test_a_symlink_keeps_pointing_at_the_replaced_file(tmp_path):
    target = tmp_path / "real.png"
    target.write_bytes(b"old")
    link = tmp_path / "link.png"
    link.symlink_to(target)
    _img().save(link)
    assert link.is_symlink() and target.read_bytes().startswith(PNG)


def test_a_regular_file_is_replaced_atomically_keeping_its_mode(tmp_path):
    f = tmp_path / "out.png"
    f.write_bytes(b"old")
    os.chmod(f, 0o640)
    ino = os.stat(f).st_ino
    _img().save(f)
    assert f.read_bytes().startswith(PNG) and stat.S_IMODE(os.stat(f).st_mode) == 0o640
    assert os.stat(f).st_ino != ino  # a new file renamed over the old one
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.png"]


def test_cli_output_into_a_directory_or_missing_folder_is_one_line(tmp_path):
    one_line_error(_cli("-o", tmp_path), tmp_path)
    one_line_error(_cli("-o", tmp_path / "missing" / "x.png"), "missing")
