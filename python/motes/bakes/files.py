"""Reading a bake's files without trusting them: regular files only, no
symbolic links, every ``.npy`` checked against its header before it is read.

A bake folder may come from anywhere (a copy, a download, a disk that
failed), so nothing in it is opened the ordinary way:

- every path below the bake folder is opened one component at a time with
  ``O_NOFOLLOW`` (a link anywhere below the folder is refused, so nothing
  outside it is ever read) and ``O_NONBLOCK`` (opening a FIFO does not wait
  for a writer);
- what is opened must be a regular file (``stat.S_ISREG``): a device such as
  ``/dev/zero``, a FIFO or a socket is refused before a byte is read;
- a ``.npy`` is parsed with :mod:`numpy.lib.format`'s own header reader and
  its size must be exactly the header's plus the array's bytes;
- JSON files have a size limit.

The bake folder itself (the path the user names) may be a link.
"""

from __future__ import annotations

import errno
import hashlib
import json
import math
import os
import stat
import tokenize
from pathlib import Path, PurePosixPath
from typing import IO, Any

import numpy as np

from motes._errors import BakeError

__all__ = ["open_in", "read_array", "read_json", "read_npy_header"]

_CLOEXEC = getattr(os, "O_CLOEXEC", 0)
_NOFOLLOW = getattr(os, "O_NOFOLLOW", 0)
_NONBLOCK = getattr(os, "O_NONBLOCK", 0)
_DIRECTORY = getattr(os, "O_DIRECTORY", 0)


def _refusal(label: str, e: OSError) -> BakeError:
    if e.errno == errno.ELOOP:
        return BakeError(
            f"{label}: is a symbolic link (a bake holds only regular files and folders)"
        )
    if e.errno == errno.ENOTDIR:
        return BakeError(f"{label}: a part of its path is not a folder")
    return BakeError(f"{label}: cannot be read ({e.strerror})")


def open_in(root: Path, rel: str, label: str | None = None) -> IO[bytes]:
    """Opens the regular file ``root/rel`` for reading in binary.

    ``rel`` is a ``/``-separated path below ``root``; none of its parts may
    be a symbolic link. ``label`` names the file in messages (default: its
    path). Raises ``FileNotFoundError`` when it is missing,
    ``BakeError`` when it is a link, a device, a FIFO, a socket or a folder.
    """
    parts = PurePosixPath(rel).parts
    label = label or str(root / rel)
    try:
        fd = os.open(root, os.O_RDONLY | _DIRECTORY | _CLOEXEC)
    except FileNotFoundError:
        raise
    except OSError as e:
        raise _refusal(str(root), e) from None
    try:
        for part in parts[:-1]:
            sub = os.open(part, os.O_RDONLY | _DIRECTORY | _NOFOLLOW | _CLOEXEC, dir_fd=fd)
            os.close(fd)
            fd = sub
        flags = os.O_RDONLY | _NOFOLLOW | _NONBLOCK | _CLOEXEC
        ffd = os.open(parts[-1], flags, dir_fd=fd)
    except FileNotFoundError:
        raise
    except OSError as e:
        raise _refusal(label, e) from None
    finally:
        os.close(fd)
    mode = os.fstat(ffd).st_mode
    if not stat.S_ISREG(mode):
        os.close(ffd)
        kind = "a folder" if stat.S_ISDIR(mode) else "a device, a FIFO or a socket"
        raise BakeError(f"{label}: is {kind}, not a regular file")
    os.set_blocking(ffd, True)
    return os.fdopen(ffd, "rb")


def read_json(root: Path, rel: str, limit: int, label: str | None = None) -> Any:
    """The JSON document in the regular file ``root/rel`` of at most ``limit``
    bytes. Raises ``FileNotFoundError`` when missing, ``BakeError`` when it is
    not a regular file, too large or not JSON."""
    label = label or str(root / rel)
    with open_in(root, rel, label) as f:
        size = os.fstat(f.fileno()).st_size
        if size > limit:
            raise BakeError(f"{label}: {size} bytes, more than the {limit} a bake's JSON may have")
        data = f.read(limit + 1)
    try:
        return json.loads(data)
    except (ValueError, RecursionError) as e:
        raise BakeError(f"{label}: unreadable or corrupted ({str(e)[:200]})") from None


def read_npy_header(f: IO[bytes], label: str) -> tuple[tuple[int, ...], bool, np.dtype[Any]]:
    """The (shape, Fortran order, dtype) of the ``.npy`` header at the start
    of ``f`` (numpy's own reader, versions 1.0 and 2.0), leaving ``f`` at
    the first byte of the data; ``BakeError`` naming ``label`` when it is
    not one."""
    try:
        version = np.lib.format.read_magic(f)
        if version == (1, 0):
            shape, fortran, dtype = np.lib.format.read_array_header_1_0(f)
        elif version == (2, 0):
            shape, fortran, dtype = np.lib.format.read_array_header_2_0(f)
        else:
            raise ValueError(f"npy format version {version[0]}.{version[1]}")
    except (
        ValueError,
        SyntaxError,
        TypeError,
        OverflowError,
        MemoryError,
        EOFError,
        tokenize.TokenError,  # a header cut inside a bracket (a flipped bit: a quote)
    ) as e:
        raise BakeError(f"{label}: not a .npy array file ({str(e)[:200]})") from None
    return tuple(shape), bool(fortran), dtype


def read_array(
    root: Path,
    rel: str,
    shape: tuple[int, ...],
    dtype: str,
    *,
    mmap: bool = False,
    sha256: str | None = None,
    label: str | None = None,
) -> np.ndarray:
    """The ``.npy`` array ``root/rel``, which must have ``shape`` and ``dtype``
    (numpy's ``dtype.str``, e.g. ``"<f8"``) and exactly the size they give.

    With ``mmap`` the array is memory mapped read-only; else it is read.
    With ``sha256``, the file's whole content must have that digest (checked
    before the array is returned). ``BakeError`` names the file and what
    differs (as ``label``, default its path); ``FileNotFoundError`` when it
    is missing.
    """
    label = label or str(root / rel)
    with open_in(root, rel, label) as f:
        size = os.fstat(f.fileno()).st_size
        got_shape, fortran, got_dtype = read_npy_header(f, label)
        if got_dtype.hasobject or fortran:
            raise BakeError(f"{label}: not an array as motes writes it (objects or Fortran order)")
        if tuple(got_shape) != tuple(shape) or got_dtype.str != dtype:
            raise BakeError(
                f"{label}: holds a {got_dtype.str} array of shape {tuple(got_shape)}; "
                f"its record says {dtype} of shape {tuple(shape)}"
            )
        offset = f.tell()
        need = offset + math.prod(shape) * got_dtype.itemsize
        if size != need:
            raise BakeError(
                f"{label}: {size} bytes, but its header gives {need} "
                f"({'truncated' if size < need else 'extra bytes'})"
            )
        if sha256 is not None:
            f.seek(0)
            h = hashlib.sha256()
            while chunk := f.read(1 << 22):
                h.update(chunk)
            if h.hexdigest() != sha256:
                raise BakeError(f"{label}: is corrupted (its sha256 does not match the record)")
        if need == offset:
            return np.empty(shape, dtype=got_dtype)
        if mmap:
            return np.memmap(f, dtype=got_dtype, mode="r", offset=offset, shape=shape)
        f.seek(offset)
        data = f.read(need - offset)
        if len(data) != need - offset:
            raise BakeError(f"{label}: shorter than its header says (changed while read)")
        return np.frombuffer(data, dtype=got_dtype).reshape(shape).copy()
