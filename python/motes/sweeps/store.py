"""A sweep's folder: its record (``sweep.json``), its results (a Zarr store,
``results.zarr``, that xarray opens) and the runs' bakes (``bakes/``).

The results hold one variable per metric over the dimensions of the runs
(one per swept key, or ``run``), vectors with one more, ``axis``; every
array is chunked one run to a chunk, so writing a run's values (a region
write) touches no other run's chunk. A run's ``status`` (0 not run yet, 1
done, 2 failed, with its ``error``) is written after its values: a run is
recorded only once complete, and ``--resume`` runs those still at 0.
The client writes every region as the runs come back, so the workers
need no shared folder, and no two writes race.

``sweep.json`` names the sweep (scene, parameters, design, metrics,
bakes, motes version): a folder holding another sweep is refused.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from motes._errors import InputError
from motes.sweeps.design import Design
from motes.sweeps.task import BUILTIN, FAILED, OK, Result

__all__ = ["RECORD", "RESULTS", "Store", "identity", "open_results", "read_record"]

RECORD = "sweep.json"
RESULTS = "results.zarr"
BAKES = "bakes"
FORMAT = 1
AXES = ("x", "y", "z")


def identity(record: dict[str, Any]) -> str:
    """The hash that names a sweep: of all its record says but its own id."""
    body = {k: v for k, v in record.items() if k != "id"}
    text = json.dumps(body, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()


def read_record(folder: Path) -> dict[str, Any] | None:
    """The record of the sweep in ``folder``, None if it has none;
    ``InputError`` if it is not one."""
    path = folder / RECORD
    if not path.is_file():
        return None
    try:
        record = json.loads(path.read_text())
    except (OSError, ValueError) as e:
        raise InputError(f"{path}: not a sweep's record ({e})") from None
    if not isinstance(record, dict) or record.get("format") != FORMAT:
        raise InputError(f"{path}: not a sweep's record of format {FORMAT}")
    return record


def _differences(a: dict[str, Any], b: dict[str, Any]) -> list[str]:
    names = {
        "scene": "the scene",
        "design": "the parameters or the design",
        "metrics": "the metrics",
        "bake": "--bake",
        "motes_version": "the motes version",
    }
    return [say for key, say in names.items() if a.get(key) != b.get(key)]


def _coord(values: tuple[Any, ...]) -> np.ndarray:
    """A parameter's values as a coordinate (a vector or table value as its JSON)."""
    if all(isinstance(v, (int, float, bool)) for v in values):
        return np.asarray(values)
    # text as variable-length strings (Zarr 3 has no specified fixed-length ones)
    return np.asarray([v if isinstance(v, str) else json.dumps(v) for v in values], dtype=object)


class Store:
    """The results of a sweep in ``folder``."""

    def __init__(self, folder: Path, record: dict[str, Any], design: Design, dim: int) -> None:
        self.folder = folder
        self.record = record
        self.design = design
        self.dim = dim
        self._group: Any = None
        self._arrays: dict[str, Any] = {}

    @property
    def path(self) -> Path:
        return self.folder / RESULTS

    # -- making and opening ---------------------------------------------------

    @staticmethod
    def check(folder: Path, record: dict[str, Any], *, force: bool) -> dict[str, Any] | None:
        """What ``folder`` holds, checked before anything starts (nothing
        written): the record of this sweep there, None if it holds none (or
        ``force`` replaces it); ``InputError`` if it holds another sweep or
        something else."""
        if folder.exists() and not folder.is_dir():
            raise InputError(f"--out {folder}: is a file, not a folder")
        held = read_record(folder) if folder.is_dir() else None
        if force and folder.is_dir() and any(folder.iterdir()):
            if held is None:
                raise InputError(
                    f"--out {folder}: holds files that are not a sweep; --force replaces only a "
                    "sweep's folder"
                )
            return None
        if held is not None:
            if held.get("motes_version") != record["motes_version"]:
                raise InputError(
                    f"{folder}: a sweep of motes {held.get('motes_version')}, this is "
                    f"{record['motes_version']}; its runs would not give the same bits"
                )
            if held.get("id") != record["id"]:
                differs = ", ".join(_differences(held, record)) or "its record"
                raise InputError(
                    f"--out {folder}: holds a different sweep ({differs} differ); give another "
                    "folder, --force to replace it, or --resume to continue the one there"
                )
            return held
        if folder.is_dir() and any(folder.iterdir()):
            raise InputError(f"--out {folder}: is not empty and holds no sweep")
        return None

    @classmethod
    def prepare(
        cls, folder: Path, record: dict[str, Any], design: Design, dim: int, *, force: bool
    ) -> Store:
        """The store of the sweep ``record`` in ``folder``: made (the folder
        missing or empty, or ``force``), or the one there if it holds this
        sweep; ``InputError`` if it holds another or something else."""
        store = cls(folder, record, design, dim)
        held = cls.check(folder, record, force=force)
        if held is None and folder.is_dir() and any(folder.iterdir()):
            shutil.rmtree(folder)  # --force, of a sweep's folder
        if held is not None:
            if not store.path.is_dir():
                store._create()
            return store
        folder.mkdir(parents=True, exist_ok=True)
        tmp = folder / (RECORD + ".tmp")
        tmp.write_text(json.dumps(record, indent=2))
        os.replace(tmp, folder / RECORD)
        store._create()
        return store

    def _template(self) -> Any:
        import dask.array as da
        import xarray as xr

        design = self.design
        dims = design.dims()
        shape = design.shape
        chunks = (1,) * len(shape)
        data: dict[str, Any] = {}
        for name, (unit, description, per_axis) in BUILTIN.items():
            integer = name in ("particles", "steps")
            if per_axis:
                arr = da.full((*shape, self.dim), np.nan, chunks=(*chunks, self.dim))
                var = xr.Variable((*dims, "axis"), arr)
            else:
                fill: Any = -1 if integer else np.nan
                arr = da.full(shape, fill, dtype=np.int64 if integer else np.float64, chunks=chunks)
                var = xr.Variable(dims, arr)
            var.attrs = (
                {"units": unit, "long_name": description} if unit else {"long_name": description}
            )
            data[name] = var
        status = xr.Variable(dims, da.zeros(shape, dtype=np.int8, chunks=chunks))
        status.attrs = {
            "long_name": "0: not run yet, 1: done, 2: failed (see error)",
            "flag_values": [0, 1, 2],
            "flag_meanings": "missing done failed",
        }
        data["status"] = status
        data["error"] = xr.Variable(dims, np.full(shape, "", dtype=object))
        data["error"].attrs = {"long_name": "why the run failed (empty if it did not)"}
        coords: dict[str, Any] = {"axis": np.asarray(AXES[: self.dim], dtype=object)}
        for key, values in design.coords().items():
            coords[key] = (dims[0], _coord(values)) if design.along_runs else _coord(values)
        if design.along_runs:
            coords["run"] = np.arange(design.size)
        ds = xr.Dataset(data, coords=coords)
        ds.attrs = self._attrs()
        return ds

    def _attrs(self) -> dict[str, Any]:
        return {
            "title": self.record.get("title") or self.record["source"],
            "motes_sweep": self.record["id"],
            "design": self.design.kind,
            "swept": [p.key for p in self.design.params],  # in the order given
            "scene": self.record["source"],
            "motes_version": self.record["motes_version"],
        }

    def _create(self) -> None:
        ds = self._template()
        tmp = self.folder / (RESULTS + ".tmp")
        if tmp.exists():
            shutil.rmtree(tmp)
        encoding = {"error": {"chunks": (1,) * len(self.design.shape)}}
        ds.to_zarr(tmp, mode="w-", compute=False, consolidated=False, encoding=encoding)
        os.replace(tmp, self.path)

    def group(self) -> Any:
        import zarr

        if self._group is None:
            self._group = zarr.open_group(self.path, mode="r+")
            self._arrays = dict(self._group.arrays())  # opened once: metadata reads are slow
        return self._group

    def array(self, name: str) -> Any:
        """The Zarr array of variable ``name``, None if the store has none."""
        self.group()
        return self._arrays.get(name)

    # -- the runs -------------------------------------------------------------

    def status(self) -> np.ndarray:
        """Each run's status, flat in run order."""
        return np.asarray(self.array("status")[...]).reshape(-1)

    def _add(self, name: str, value: np.ndarray) -> None:
        """Makes the variable of a user metric from its first value."""
        import dask.array as da
        import xarray as xr

        dims = self.design.dims()
        shape = self.design.shape
        extra = tuple(f"{name}_{k}" for k in range(value.ndim))
        dtype = value.dtype if value.dtype.kind in "fcb" else np.dtype(np.float64)
        if value.dtype.kind in "iu":
            dtype = np.dtype(np.float64)  # NaN marks a run without it
        fill: Any = False if dtype.kind == "b" else np.nan
        arr = da.full(
            (*shape, *value.shape),
            fill,
            dtype=dtype,
            chunks=(*(1,) * len(shape), *value.shape),
        )
        ds = xr.Dataset({name: xr.Variable((*dims, *extra), arr)}, attrs=self._attrs())
        ds[name].attrs = {"long_name": f"metric {name} (a function of the final system)"}
        ds.to_zarr(self.path, mode="a", compute=False, consolidated=False)
        self._group = None

    def _checked(self, result: Result) -> Result:
        """``result``, or a failed run where a user metric's value is not a
        number or an array of numbers of the shape of the other runs' (its
        variable is made from the first value)."""
        lead = len(self.design.shape)
        for name, value in result.values.items():
            value = np.asarray(value)
            if value.dtype.kind not in "biufc":
                error = f"metric {name!r}: not a number or an array of numbers ({value.dtype})"
                return Result(result.index, FAILED, error, {})
            if self.array(name) is None:
                self._add(name, value)
            want = tuple(self.array(name).shape[lead:])
            if value.shape != want:
                error = f"metric {name!r}: shape {value.shape}, other runs gave {want}"
                return Result(result.index, FAILED, error, {})
        return result

    def write(self, results: Sequence[Result]) -> list[Result]:
        """Records runs: their values, then their status (last), each
        variable in one write for them all (each run's chunks its own).
        Returns the results as recorded (a metric of the wrong shape makes
        a failed run)."""
        results = [self._checked(r) for r in results]
        if not results:
            return results
        names = sorted({name for r in results for name in r.values})
        for name in names:
            have = [r for r in results if name in r.values]
            values = np.stack([np.asarray(r.values[name]) for r in have])
            _put(self.array(name), [self.design.place(r.index) for r in have], values)
        places = [self.design.place(r.index) for r in results]
        _put(self.array("error"), places, np.asarray([r.error for r in results], dtype=object))
        status = [r.status if r.status in (OK, FAILED) else FAILED for r in results]
        _put(self.array("status"), places, np.asarray(status, dtype=np.int8))
        return results


def _put(array: Any, places: list[tuple[int, ...]], values: np.ndarray) -> None:
    """Writes ``values[i]`` (a number or an array, the trailing dimensions)
    at ``places[i]`` of ``array``, in one coordinate selection."""
    n = len(places)
    trailing = values.shape[1:]
    lead = np.asarray(places, dtype=np.int64).reshape(n, -1).T
    shape = (n, *trailing)
    coords = [np.broadcast_to(c.reshape((n,) + (1,) * len(trailing)), shape) for c in lead]
    grids: np.ndarray = np.indices(trailing)  # one index array per trailing dimension
    coords += [np.broadcast_to(grids[k][None], shape) for k in range(len(trailing))]
    array.vindex[tuple(c.ravel() for c in coords)] = values.reshape(-1)


def open_results(folder: str | os.PathLike[str]) -> Any:
    """The Dataset of the sweep in ``folder`` (see :func:`motes.open_sweep`)."""
    from motes.sweeps.task import need

    need()
    import xarray as xr

    path = Path(folder)
    record = read_record(path) if path.is_dir() else None
    if record is None or not (path / RESULTS).is_dir():
        raise InputError(f"{path}: holds no sweep (no sweep.json and results.zarr)")
    ds = xr.open_dataset(path / RESULTS, engine="zarr", consolidated=False, chunks=None)
    # the built-in metrics first, then the sweep's own, then status and error
    names = [str(n) for n in ds.data_vars]
    first = [n for n in BUILTIN if n in names]
    last = ["status", "error"]
    ds = ds[first + sorted(n for n in names if n not in first and n not in last) + last]
    ds.attrs["folder"] = str(path)
    return ds
