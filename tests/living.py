"""A population that changes between frames by a fixed rule, for testing
bakes of changing n before emitters exist.

:class:`LivingRunner` advances each frame in two halves and, halfway,
changes the population by :func:`change` — a rule of the frame index and
the particles' ids alone: :data:`BIRTHS` are born with
closed-form positions, velocities, masses and attributes, and some die. A
run resumed at any frame makes the same changes, so its frames must be
bitwise those of a run never interrupted.

Run as a script it is ``motes`` with that runner in place of the frame
driver: ``python tests/living.py run SCENE --out DIR`` (and ``--resume``),
so that a test can kill a real process in the middle of such a bake.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

import motes
from motes.runner import Runner

BIRTHS = 8
"""Particles born per frame."""


def dies(ids: np.ndarray, k: int) -> np.ndarray:
    """Whether each particle of ``ids`` dies in the change before frame ``k``:
    about one in twenty, a different set each frame."""
    return (ids.astype(np.uint64) * np.uint64(2654435761) + np.uint64(k)) % np.uint64(20) == 0


def temperature(k: int, j: int) -> float:
    """The temperature given to the ``j``-th particle born before frame ``k``."""
    return 300.0 + 10.0 * k + j


def newborns(k: int, dim: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Positions (m), velocities (m/s) and masses (kg) of the particles born
    before frame ``k``."""
    j = np.arange(BIRTHS, dtype=np.float64)
    x = np.stack([0.1 * j, 1.0 + 0.01 * k + 0 * j, 0.05 * np.sin(j)], axis=1)[:, :dim]
    v = np.stack([0.3 + 0 * j, 1.5 - 0.1 * j, -0.2 * j], axis=1)[:, :dim]
    return x, v, 0.5 + 0.1 * j


def attribute_names(ps: motes.ParticleSystem) -> list[str]:
    """``ps.attribute_names``, a property now, a method in the contract to come."""
    names = ps.attribute_names
    return list(names() if callable(names) else names)


def change(ps: motes.ParticleSystem, k: int) -> None:
    """The change before frame ``k`` (k >= 1)."""
    # `age` is the engine's: from the first change on, every step adds its
    # length to every particle's
    for name in ("age", "temperature", "radius"):
        if name not in attribute_names(ps):
            ps.add_attribute(name, 0.0)
    x, v, m = newborns(k, ps.dim)
    new = ps.add_particles(x, v, m)
    t = np.array(ps.attribute("temperature"))  # a writable copy
    t[new] = [temperature(k, j) for j in range(BIRTHS)]
    ps.set_attribute("temperature", t)
    r = np.array(ps.attribute("radius"))
    r[new] = 0.02
    ps.set_attribute("radius", r)
    a = np.array(ps.attribute("age"))
    a[new] = 0.0
    ps.set_attribute("age", a)
    # then the deaths, newborns included: the newest id may be gone at once
    gone = np.flatnonzero(dies(ps.ids, k))
    if len(gone):
        ps.remove_particles(gone)


class LivingRunner(Runner):
    """The frame driver, with :func:`change` halfway through each frame."""

    def to_frame(self, k: int) -> int:
        if k <= self.frame:
            return 0
        taken = self.advance_to((self.time_of(k - 1) + self.time_of(k)) / 2)
        assert isinstance(self.system, motes.ParticleSystem)
        change(self.system, k)
        taken += self.advance_to(self.time_of(k))
        self.frame = k
        return taken


def install() -> None:
    """Makes bakes (``motes.bake``, ``motes.resume``, ``motes run``) use
    :class:`LivingRunner`."""
    from motes.bakes import writer

    writer.Runner = LivingRunner  # type: ignore[misc]


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    install()
    from motes.cli import main

    sys.exit(main(sys.argv[1:]))


def rewrite_frame(
    bake: Path, index: int, arrays: dict[str, np.ndarray | None], **record_keys: object
) -> None:
    """Replaces, adds (or, for None, removes) files of frame ``index`` of the
    bake folder ``bake`` by key (``"ids"``, ``"attribute.color"``), written
    with ``numpy.save``, and makes the frame's record say so — its files'
    sha256, shape and dtype, any ``record_keys``, and the record's own
    checksum as docs/bakes.md gives it — in ``frame.json`` and in the
    manifest's copy. What a bake's writer would have written, done without it."""
    import hashlib
    import json

    folder = bake / "frames" / f"{index:06d}"
    record = json.loads((folder / "frame.json").read_text())
    for key, a in arrays.items():
        name = record["files"][key]["file"] if key in record["files"] else f"{key}.npy"
        if a is None:
            (folder / name).unlink()
            del record["files"][key]
            continue
        a = np.ascontiguousarray(a)
        np.save(folder / name, a, allow_pickle=False)
        record["files"][key] = {
            "file": name,
            "sha256": hashlib.sha256((folder / name).read_bytes()).hexdigest(),
            "shape": list(a.shape),
            "dtype": a.dtype.str,
        }
    record.update(record_keys)
    body = {k: v for k, v in record.items() if k != "sha256"}
    canonical = json.dumps(body, sort_keys=True, separators=(",", ":"))
    record["sha256"] = hashlib.sha256(canonical.encode()).hexdigest()
    (folder / "frame.json").write_text(json.dumps(record, indent=1))
    manifest = json.loads((bake / "manifest.json").read_text())
    if index < len(manifest["frames"]):
        manifest["frames"][index] = record
        (bake / "manifest.json").write_text(json.dumps(manifest, indent=1))
