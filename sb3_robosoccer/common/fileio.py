"""Atomic file output: a file is either written whole or not at all."""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path

__all__ = ["NotAFolderError", "atomic_path", "check_folder"]


class NotAFolderError(ValueError):
    """An output folder is, or lies below, a regular file."""


def check_folder(path: str | os.PathLike[str]) -> Path:
    """Check that ``path`` is a folder or can be made one (nothing above it is a file).

    :return: the path
    :raises NotAFolderError: ``path`` or a folder above it exists and is not a folder
    """
    path = Path(path)
    for above in (path, *path.parents):
        if above.exists():
            if not above.is_dir():
                where = "is a file" if above == path else f"{above} is a file"
                raise NotAFolderError(f"{path}: {where}, not a folder")
            break
    return path


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; on success rename it onto ``path``.

    If the body raises (or is interrupted), the temporary file is removed and ``path``
    keeps whatever it held before. The temporary name keeps the suffix, so writers that
    choose a format by suffix (matplotlib, pandas) behave as for ``path``.
    """
    path = Path(path)
    if path.parent and not path.parent.exists():
        path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=f".tmp{path.suffix}", dir=path.parent)
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        yield tmp_path
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp_path, 0o666 & ~umask)  # mkstemp makes 0600; give the usual mode
        os.replace(tmp_path, path)
    finally:
        with contextlib.suppress(FileNotFoundError):
            tmp_path.unlink()
