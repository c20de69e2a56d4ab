"""Reading a bake's frame arrays for the viewer, checked: the bake was
verified when it was opened, but the server runs for hours and the files
can change under it. :class:`VerifiedArrays` reads a frame file only if it
is a regular file below the bake folder (opened as every bake file is, by
:func:`motes.bakes.files.open_in`: no link, FIFO or device, so no read
that never ends) of a plausible size (of the shape its frame gives), and checks its sha256 against the frame's
record before the bytes it read are served — once per version of the file
(its inode, size and modification time): a file rewritten after it was
checked is checked again. A file that fails raises ``BakeError`` naming it.
"""

from __future__ import annotations

import hashlib
import io
import math
import os
import threading
from pathlib import Path, PurePosixPath
from typing import Any

import numpy as np

from motes._errors import BakeError
from motes.bakes.files import open_in, read_npy_header

__all__ = ["VerifiedArrays"]

HEADER_ROOM = 1 << 16
"""Bytes allowed for a .npy header (numpy's own limit for version 1/2 headers is far less)."""


class VerifiedArrays:
    """Reads the arrays of one bake's frames, each file checked against the
    sha256 of its record once per version of the file."""

    def __init__(self) -> None:
        self._checked: dict[str, tuple[int, int, int, int]] = {}
        """path -> (device, inode, size in bytes, mtime in ns) of the version whose sha256 matched."""
        self._lock = threading.Lock()

    def read(
        self,
        root: Path,
        rel: str,
        info: dict[str, Any],
        what: str,
        shape: tuple[int, ...],
        kind: str = "f",
    ) -> np.ndarray:
        """The array of the file ``root/rel`` (``rel`` below the bake folder
        ``root``, opened by :func:`motes.bakes.files.open_in`: no link, no
        special file) of record ``info`` (``file``, ``sha256``), which must
        hold numbers of numpy kind ``kind`` (``"f"`` floats, ``"u"``
        unsigned integers) of 8 bytes at most in C order and of ``shape``;
        ``what`` names the frame in errors."""
        name = PurePosixPath(rel).name
        label = f"{what}: {name}"
        limit = math.prod(shape) * 8 + HEADER_ROOM
        try:
            with open_in(root, rel, label) as f:
                st = os.fstat(f.fileno())
                if st.st_size > limit:
                    raise BakeError(
                        f"{label} is {st.st_size} bytes, more than an array of shape {shape} can be"
                    )
                data = f.read(limit + 1)
        except FileNotFoundError:
            raise BakeError(f"{label} is missing") from None
        except OSError as e:
            raise BakeError(f"{label} cannot be read ({e.strerror})") from None
        version = (st.st_dev, st.st_ino, len(data), st.st_mtime_ns)
        key = str(root / rel)
        with self._lock:
            known = self._checked.get(key) == version
        if not known:
            if hashlib.sha256(data).hexdigest() != info.get("sha256"):
                raise BakeError(f"{label} is corrupted (its sha256 does not match the record)")
            with self._lock:
                self._checked[key] = version
        return self._array(data, label, shape, kind)

    def _array(self, data: bytes, label: str, shape: tuple[int, ...], kind: str) -> np.ndarray:
        """The array of the .npy bytes ``data``, without a copy."""
        f = io.BytesIO(data)
        got, fortran, dtype = read_npy_header(f, label)
        if got != shape or dtype.kind != kind or dtype.itemsize > 8 or fortran:
            what = "numbers" if kind == "f" else "unsigned integers"
            raise BakeError(
                f"{label} holds a {dtype} array of shape {got}, not {shape} {what} in C order"
            )
        if len(data) - f.tell() != math.prod(shape) * dtype.itemsize:
            raise BakeError(f"{label} is {len(data)} bytes, not what its header says")
        array: np.ndarray = np.frombuffer(data, dtype=dtype, offset=f.tell()).reshape(shape)
        return array
