"""Scenes: a simulation described in a TOML (or JSON) file.

The format is defined once, by the pydantic models of
:mod:`motes.scene.models`: they validate scene files, generate the JSON
Schema (``motes schema``) and the key reference of ``docs/scenes.md``
(``motes schema --markdown``). A scene is data: nothing in it can run code.

- :mod:`~motes.scene.document`: TOML and JSON text with the line and column
  of every key and value;
- :mod:`~motes.scene.models`: the format;
- :mod:`~motes.scene.problems`: what is wrong and where, and the translation
  of pydantic's errors;
- :mod:`~motes.scene.checks`: the checks that need the whole scene;
- :mod:`~motes.scene.compile`: a valid scene to a ready system;
- :mod:`~motes.scene.reference`: the JSON Schema and the key reference;
- here, :class:`Scene`, which ties them together.

Example::

    scene = motes.Scene.load("scenes/cloth.toml")
    ps = scene.build()          # a ready ParticleSystem
    motes.bake(scene, "cloth.bake")
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import ValidationError

from motes._errors import SceneError
from motes._motes import FlowSystem, ParticleSystem
from motes.ramps import Ramps
from motes.scene import compile as _compile
from motes.scene import document
from motes.scene import meshes as mesh_files
from motes.scene import overrides as _overrides
from motes.scene.checks import check, valid_parts
from motes.scene.models import (
    COLLIDER_MODELS,
    FLOW_INTEGRATORS,
    FORCE_MODELS,
    INTEGRATOR_NAMES,
    BallSet,
    BoxSet,
    ChainSprings,
    Collider,
    FlowField,
    Force,
    GridSet,
    GridSprings,
    LineSet,
    PairSprings,
    ParticleSet,
    Pin,
    PointsSet,
    RotationFlowField,
    SceneModel,
    Simulation,
    SpringGroup,
    UniformFlowField,
)
from motes.scene.overrides import Override
from motes.scene.problems import Problem, Problems, describe, pydantic_problems
from motes.scene.reference import json_schema, reference_markdown

# the models of the kinds scenes had before they were made from the
# declarations, under their old names
GravityForce = FORCE_MODELS["gravity"]
DragForce = FORCE_MODELS["drag"]
AttractorForce = FORCE_MODELS["attractor"]
VortexForce = FORCE_MODELS["vortex"]
NBodyForce = FORCE_MODELS["nbody"]
PlaneCollider = COLLIDER_MODELS["plane"]

__all__ = [
    "COLLIDER_MODELS",
    "FLOW_INTEGRATORS",
    "FORCE_MODELS",
    "INTEGRATOR_NAMES",
    "AttractorForce",
    "BallSet",
    "BoxSet",
    "ChainSprings",
    "Collider",
    "DragForce",
    "FlowField",
    "Force",
    "GravityForce",
    "GridSet",
    "GridSprings",
    "LineSet",
    "NBodyForce",
    "PairSprings",
    "ParticleSet",
    "Pin",
    "PlaneCollider",
    "PointsSet",
    "Problem",
    "RotationFlowField",
    "Scene",
    "SceneModel",
    "SetLayout",
    "Simulation",
    "SpringGroup",
    "UniformFlowField",
    "VortexForce",
    "json_schema",
    "reference_markdown",
]


@dataclass(frozen=True)
class SetLayout:
    """Where a particle set lives in the system: particles ``start`` to ``start + count``."""

    name: str
    start: int
    count: int
    particle_radius: float | None


_SPRING_CONSTANTS = {"name", "stiffness", "damping", "rest_length"}


def _same_topology(a: SceneModel, b: SceneModel) -> bool:
    """Whether two scenes have the same particles and spring pairs (their
    springs may differ in name, constants and rest length)."""

    def pairs(m: SceneModel) -> list[dict[str, Any]]:
        return [g.model_dump(exclude=_SPRING_CONSTANTS) for g in m.springs]

    return a.particles == b.particles and pairs(a) == pairs(b)


class Scene:
    """A validated scene: its settings and parts, and the text it came from.

    Build one with :meth:`load`, :meth:`from_toml`, :meth:`from_json` or
    :meth:`from_dict`; every problem of the input is reported at once as a
    :class:`~motes.SceneError` whose ``problems`` name file, line, column and
    key path.
    """

    def __init__(self, model: SceneModel, text: str, fmt: str, source: str) -> None:
        self.model = model
        self.text = text
        """The scene as given (TOML or JSON text)."""
        self.format = fmt
        self.source = source
        self._groups: list[tuple[np.ndarray, SpringGroup]] | None = None

    # -- loading -----------------------------------------------------------

    @classmethod
    def load(
        cls,
        path: str | os.PathLike[str],
        *,
        overrides: Mapping[str, Any] | Sequence[Override] = (),
    ) -> Scene:
        """Reads and validates a scene file (``.toml``, or ``.json`` for JSON).

        ``overrides`` replace keys of the file before it is validated: a
        mapping of key path to value (``{"simulation.duration": 2.0,
        "forces[0].strength": 5.0}``, see :mod:`motes.scene.overrides`).
        A scene with overrides keeps its text as JSON, with them applied."""
        p = Path(path)
        try:
            if p.exists() and not p.is_dir() and not p.is_file():  # reading would never end
                raise SceneError(
                    [Problem(str(p), None, None, "", "is not a regular file (a device or a FIFO)")]
                )
            raw = p.read_bytes()
        except IsADirectoryError:
            raise SceneError(
                [Problem(str(p), None, None, "", "is a folder, not a scene file")]
            ) from None
        except OSError as e:
            raise SceneError(
                [Problem(str(p), None, None, "", f"cannot read: {e.strerror}")]
            ) from None
        fmt = "json" if p.suffix.lower() == ".json" else "toml"
        return cls._parse(raw, fmt, str(p), p.parent, overrides=overrides)

    @classmethod
    def from_toml(
        cls,
        text: str,
        source: str = "<string>",
        folder: str | os.PathLike[str] | None = None,
        *,
        meshes: dict[int, tuple[Any, Any]] | None = None,
        overrides: Mapping[str, Any] | Sequence[Override] = (),
    ) -> Scene:
        """Validates a scene given as TOML text; its mesh files (``path``
        of a triangle mesh) are read from ``folder`` (without one, a scene
        that names a file is refused). ``meshes``: the (vertices,
        triangles) of collider i's mesh file, taken instead of reading it
        (a bake's own copy); ``overrides`` as for :meth:`load`."""
        return cls._parse(
            text, "toml", source, None if folder is None else Path(folder), meshes, overrides
        )

    @classmethod
    def from_json(
        cls,
        text: str,
        source: str = "<string>",
        folder: str | os.PathLike[str] | None = None,
        *,
        meshes: dict[int, tuple[Any, Any]] | None = None,
        overrides: Mapping[str, Any] | Sequence[Override] = (),
    ) -> Scene:
        """Validates a scene given as JSON text (``folder``, ``meshes`` and
        ``overrides`` as for :meth:`from_toml`)."""
        return cls._parse(
            text, "json", source, None if folder is None else Path(folder), meshes, overrides
        )

    @classmethod
    def from_dict(
        cls,
        data: dict[str, Any],
        source: str = "<dict>",
        folder: str | os.PathLike[str] | None = None,
    ) -> Scene:
        """Validates a scene given as a dict of the same schema (``folder``
        as for :meth:`from_toml`)."""
        return cls._parse(
            json.dumps(data, indent=2), "json", source, None if folder is None else Path(folder)
        )

    @classmethod
    def _parse(
        cls,
        raw: bytes | str,
        fmt: str,
        source: str,
        folder: Path | None = None,
        meshes: dict[int, tuple[Any, Any]] | None = None,
        overrides: Mapping[str, Any] | Sequence[Override] = (),
    ) -> Scene:
        try:
            doc = document.parse(raw, source, fmt)
        except document.SyntaxProblem as e:
            raise SceneError([Problem(source, e.line, e.column, "", e.message)]) from None
        text = raw if isinstance(raw, str) else document.decode(raw)
        changes = _overrides.from_mapping(overrides)
        if changes:
            if not isinstance(doc.data, dict):
                raise SceneError(
                    [Problem(source, 1, 1, "", f"a scene is a table, got {describe(doc.data)}")]
                )
            changes = _overrides.apply(doc.data, changes)
            try:
                scene = cls._validate(doc, text, fmt, source, folder, meshes)
            except SceneError as e:
                raise SceneError(_overrides.relabel(e.problems, changes)) from None
            # the text says what was run: the file's data with the overrides
            text = json.dumps(doc.data, indent=2, default=str)
            return cls(scene.model, text, "json", source)
        return cls._validate(doc, text, fmt, source, folder, meshes)

    @classmethod
    def _validate(
        cls,
        doc: document.Document,
        text: str,
        fmt: str,
        source: str,
        folder: Path | None,
        meshes: dict[int, tuple[Any, Any]] | None = None,
    ) -> Scene:
        problems = Problems(doc)
        if not isinstance(doc.data, dict):
            problems.add((), f"a scene is a table of settings, got {describe(doc.data)}")
            raise SceneError(problems.items)
        if not doc.data:
            problems.add((), "the scene is empty: it needs at least one [[particles]] set")
            raise SceneError(problems.items)
        try:
            model = SceneModel.model_validate(doc.data)
        except ValidationError as e:
            pydantic_problems(e, doc, problems)
            parts = valid_parts(doc.data)
            parts.colliders = mesh_files.resolve(parts.colliders, problems, folder, meshes)
            check(parts, doc, problems)
            raise SceneError(problems.sorted()) from None
        # mesh files read into the model, before the checks that make the parts
        colliders = mesh_files.resolve(list(model.colliders), problems, folder, meshes)
        model = model.model_copy(update={"colliders": colliders})
        check(model, doc, problems)
        if problems.items:
            raise SceneError(problems.sorted())
        return cls(model, text, fmt, source)

    def with_model(self, model: SceneModel) -> Scene:
        """This scene with ``model`` in place of its own, for a model whose
        parts were changed and validated one by one (the live viewer's
        panel); its text becomes the model as JSON."""
        text = json.dumps(model.model_dump(mode="json", exclude_none=True), indent=2)
        scene = type(self)(model, text, "json", self.source)
        if self._groups is not None and _same_topology(self.model, model):
            scene._groups = [(p, g) for (p, _), g in zip(self._groups, model.springs, strict=True)]
        return scene

    # -- what it holds -----------------------------------------------------

    @property
    def simulation(self) -> Simulation:
        return self.model.simulation

    @property
    def dim(self) -> int:
        return self.model.simulation.dim

    def layout(self) -> list[SetLayout]:
        """The particle sets in the order they are added to the system."""
        out, start = [], 0
        for s in self.model.particles:
            n = s.size(self.dim)
            out.append(SetLayout(s.name, start, n, s.particle_radius))
            start += n
        return out

    @property
    def ramps(self) -> Ramps:
        """The scene's ``[ramps]``: colour and size over normalised age, for
        drawing (empty when it has none)."""
        table = self.model.ramps
        if table is None:
            return Ramps()
        return Ramps.from_json(table.model_dump(exclude_none=True))

    @property
    def n_particles(self) -> int:
        return sum(s.size(self.dim) for s in self.model.particles)

    def __repr__(self) -> str:
        sim = self.simulation
        return (
            f"Scene({self.source!r}, dim={sim.dim}, particles={self.n_particles}, "
            f"integrator={sim.integrator!r}, frames={sim.frames})"
        )

    # -- building ----------------------------------------------------------

    def build(self) -> ParticleSystem | FlowSystem:
        """A ready system: a ``ParticleSystem`` (or a ``FlowSystem`` for
        ``system = "flow"``) at t = 0, the same bit for bit for the same scene."""
        return _compile.build(self)

    def springs(self) -> np.ndarray:
        """The (m, 2) particle index pairs of every spring, in build order."""

        pairs = [p for p, _ in self.spring_groups()]
        return np.concatenate(pairs) if pairs else np.zeros((0, 2), dtype=np.int64)

    def spring_groups(self) -> list[tuple[np.ndarray, SpringGroup]]:
        """(global index pairs, group) of each spring group, made once (the
        scene does not change; do not modify the arrays)."""
        if self._groups is None:
            self._groups = _compile.spring_groups(self)
        return self._groups
