"""A corruption corpus for bakes: every manifest and frame-record key removed
or retyped, every file truncated, extended, replaced by garbage, flipped,
linked (to /dev/zero, to a copy outside the bake), made a FIFO or a folder,
every folder linked or made a file. Each case must end in ``BakeError`` —
from ``open_bake``, reading every frame, ``export`` and ``resume`` — or give
data identical to the bake's; never a hang, never another exception.

The bake is a small one cut as if killed: 4 frames on disk, of which the
manifest lists 2, and 6 planned, so that resume has frames to compute and
frame records outside the manifest are exercised too. The cases are made
from the files and keys of that bake as found on disk (not from motes'
schema), with a fixed seed for the garbage.
"""

from __future__ import annotations

import copy
import json
import os
import random
import shutil
import signal
import subprocess
import sys
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from test_bake import small

import motes

HANG_S = 10


class Hang(Exception):
    pass


def _alarm(signum, frame):
    raise Hang


def _frames_equal(a: Path, b: Path) -> bool:
    """Whether the frames of bakes ``a`` and ``b`` are the same: the arrays
    byte for byte, the records as JSON (a missing final newline is no change)."""
    names = sorted(p.name for p in (a / "frames").iterdir())
    if names != sorted(p.name for p in (b / "frames").iterdir()):
        return False
    for name in names:
        files = sorted(f.name for f in (a / "frames" / name).iterdir())
        if files != sorted(f.name for f in (b / "frames" / name).iterdir()):
            return False
        for f in files:
            x, y = (a / "frames" / name / f).read_bytes(), (b / "frames" / name / f).read_bytes()
            if (json.loads(x) != json.loads(y)) if f.endswith(".json") else x != y:
                return False
    return True


@pytest.fixture(scope="module")
def corpus(tmp_path_factory):
    """The full bake, the cut one, and what reading and exporting the cut gives."""
    root = tmp_path_factory.mktemp("corpus")
    full = root / "full"
    motes.bake(small(duration=0.1), full)
    cut = root / "cut"
    shutil.copytree(full, cut)
    for folder in sorted((cut / "frames").iterdir())[4:]:
        shutil.rmtree(folder)
    manifest = json.loads((cut / "manifest.json").read_text())
    manifest["frames"] = manifest["frames"][:2]
    manifest["status"] = "running"
    (cut / "manifest.json").write_text(json.dumps(manifest, indent=1) + "\n")
    frames = [(np.array(f.positions), np.array(f.velocities), f.time) for f in motes.open_bake(cut)]
    assert len(frames) == 4
    csv = motes.export(cut, "csv", root / "ref.csv").read_bytes()
    return {"root": root, "full": full, "cut": cut, "frames": frames, "csv": csv}


def _check(corpus: dict[str, Any], bake: Path, work: Path) -> list[str]:
    """What is wrong with how motes treats the corrupted ``bake``: [] when
    every reader raised ``BakeError`` or gave the original data."""
    problems: list[str] = []

    def read_all(verify: bool) -> list[tuple[Any, Any, float]]:
        return [
            (np.array(f.positions), np.array(f.velocities), f.time)
            for f in motes.open_bake(bake, verify=verify)
        ]

    def same(got: list[tuple[Any, Any, float]]) -> bool:
        return len(got) == len(corpus["frames"]) and all(
            np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1]) and a[2] == b[2]
            for a, b in zip(got, corpus["frames"], strict=True)
        )

    steps: list[tuple[str, Callable[[], Any], Callable[[Any], bool]]] = [
        ("open_bake + read every frame", lambda: read_all(True), same),
        # unverified reading may give changed numbers, but of the right shapes
        (
            "open_bake(verify=False) + read",
            lambda: read_all(False),
            lambda got: all(x.shape == (306, 3) and v.shape == (306, 3) for x, v, _ in got),
        ),
        (
            "export csv",
            lambda: motes.export(bake, "csv", work / "out.csv").read_bytes(),
            lambda got: got == corpus["csv"],
        ),
        ("resume", lambda: motes.resume(bake), lambda got: _frames_equal(corpus["full"], bake)),
    ]
    old = signal.signal(signal.SIGALRM, _alarm)
    try:
        for name, run, ok in steps:
            signal.setitimer(signal.ITIMER_REAL, HANG_S)
            try:
                got = run()
            except motes.BakeError:
                continue
            except Hang:
                problems.append(f"{name}: still running after {HANG_S} s")
                continue
            except Exception as e:
                problems.append(f"{name}: {type(e).__name__}: {e}")
                continue
            finally:
                signal.setitimer(signal.ITIMER_REAL, 0)
            if not ok(got):
                problems.append(f"{name}: no BakeError, and not the bake's data")
    finally:
        signal.signal(signal.SIGALRM, old)
    return problems


# -- the cases ------------------------------------------------------------------


def _retyped(value: Any) -> Any:
    """A value of another JSON type."""
    if isinstance(value, bool):
        return "yes"
    if isinstance(value, str):
        return 7
    if isinstance(value, (int, float)):
        return str(value)
    if value is None:
        return "none"
    if isinstance(value, list):
        return {"x": 1}
    return [1]


def _key_paths(data: Any, path: tuple = ()) -> Iterator[tuple]:
    """Every key of a JSON document (for lists: their first element)."""
    if isinstance(data, dict):
        for k, v in data.items():
            yield (*path, k)
            yield from _key_paths(v, (*path, k))
    elif isinstance(data, list) and data:
        yield (*path, 0)
        yield from _key_paths(data[0], (*path, 0))


def _edit(doc: Any, path: tuple, how: str) -> Any:
    doc = copy.deepcopy(doc)
    parent = doc
    for k in path[:-1]:
        parent = parent[k]
    if how == "remove":
        del parent[path[-1]]
    else:
        parent[path[-1]] = _retyped(parent[path[-1]])
    return doc


def _json_cases(bake: Path, rel: str) -> list[tuple[str, Callable[[Path], None]]]:
    doc = json.loads((bake / rel).read_text())
    cases = []
    for path in _key_paths(doc):
        for how in ("remove", "retype"):

            def apply(b: Path, path=path, how=how) -> None:
                (b / rel).write_text(json.dumps(_edit(doc, path, how), indent=1))

            cases.append((f"{rel}:{how} {'.'.join(map(str, path))}", apply))
    return cases


def _file_cases(bake: Path, rel: str, outside: Path) -> list[tuple[str, Callable[[Path], None]]]:
    data = (bake / rel).read_bytes()
    rng = random.Random(f"{rel}")
    garbage = bytes(rng.randrange(256) for _ in range(len(data)))
    flip = rng.randrange(len(data))
    flipped = data[:flip] + bytes([data[flip] ^ 1 << rng.randrange(8)]) + data[flip + 1 :]

    def write(content: bytes) -> Callable[[Path], None]:
        return lambda b: (b / rel).write_bytes(content)

    def special(kind: str) -> Callable[[Path], None]:
        def apply(b: Path) -> None:
            (b / rel).unlink()
            if kind == "fifo":
                os.mkfifo(b / rel)
            elif kind == "folder":
                (b / rel).mkdir()
            elif kind == "outside":  # the same bytes, outside the bake
                outside.write_bytes(data)
                (b / rel).symlink_to(outside)
            else:
                (b / rel).symlink_to(kind)

        return apply

    return [
        (f"{rel}: emptied", write(b"")),
        (f"{rel}: half", write(data[: len(data) // 2])),
        (f"{rel}: one byte short", write(data[:-1])),
        (f"{rel}: one byte more", write(data + b"\0")),
        (f"{rel}: garbage", write(garbage)),
        (f"{rel}: a flipped bit at {flip}", write(flipped)),
        (f"{rel}: a link to /dev/zero", special("/dev/zero")),
        (f"{rel}: a link to /dev/urandom", special("/dev/urandom")),
        (f"{rel}: a link to a copy outside", special("outside")),
        (f"{rel}: a FIFO", special("fifo")),
        (f"{rel}: a folder", special("folder")),
    ]


def _folder_cases(bake: Path, rel: str, outside: Path) -> list[tuple[str, Callable[[Path], None]]]:
    def link(b: Path) -> None:
        shutil.move(b / rel, outside)
        (b / rel).symlink_to(outside)

    def file(b: Path) -> None:
        shutil.rmtree(b / rel)
        (b / rel).write_bytes(b"")

    return [(f"{rel}/: a link to a copy outside", link), (f"{rel}/: a file", file)]


def _cases(corpus: dict[str, Any], kind: str) -> list[tuple[str, Callable[[Path], None]]]:
    cut, outside = corpus["cut"], corpus["root"] / "outside"
    files = sorted(str(p.relative_to(cut)) for p in cut.rglob("*") if p.is_file())
    folders = sorted(str(p.relative_to(cut)) for p in cut.rglob("*") if p.is_dir())
    if kind == "manifest keys":
        return _json_cases(cut, "manifest.json")
    if kind == "frame record keys":  # frame 3: a frame the manifest does not list
        return _json_cases(cut, "frames/000003/frame.json")
    if kind == "files":
        return [c for rel in files for c in _file_cases(cut, rel, outside)]
    return [c for rel in folders for c in _folder_cases(cut, rel, outside)]


@pytest.mark.parametrize("kind", ["manifest keys", "frame record keys", "files", "folders"])
def test_every_corruption_of_a_bake_ends_in_bake_error_or_identical_data(corpus, tmp_path, kind):
    cases = _cases(corpus, kind)
    assert len(cases) >= 10
    failures = []
    for i, (name, apply) in enumerate(cases):
        work = tmp_path / f"{i}"
        work.mkdir()
        bake = shutil.copytree(corpus["cut"], work / "b", symlinks=True)
        outside = corpus["root"] / "outside"
        if outside.is_dir() and not outside.is_symlink():
            shutil.rmtree(outside)
        elif os.path.lexists(outside):
            outside.unlink()
        apply(bake)
        failures += [f"{name}: {p}" for p in _check(corpus, bake, work)]
        shutil.rmtree(work)
    assert not failures, "\n".join(failures)


@pytest.mark.parametrize(
    "rel,how",
    [
        ("manifest.json", "fifo"),
        ("static/springs.npy", "/dev/zero"),
        ("frames/000003/velocities.npy", "fifo"),
        ("frames/000003/frame.json", "/dev/urandom"),
    ],
)
def test_special_files_do_not_hang_the_command_line(corpus, tmp_path, rel, how):
    bake = shutil.copytree(corpus["cut"], tmp_path / "b")
    (bake / rel).unlink()
    if how == "fifo":
        os.mkfifo(bake / rel)
    else:
        (bake / rel).symlink_to(how)
    for args in (
        ["run", "--resume", bake, "--no-progress"],
        ["export", bake, "--format", "vtk", "--out", tmp_path / "vtk"],
    ):
        r = subprocess.run(
            [sys.executable, "-m", "motes", *map(str, args)],
            capture_output=True,
            text=True,
            timeout=30,
        )
        assert r.returncode == 2 and rel.split("/")[-1] in r.stderr, r.stderr
        assert "Traceback" not in r.stderr and "internal error" not in r.stderr


# -- version 3: frames that contradict themselves, with every checksum right ----


@pytest.fixture(scope="module")
def living_cut(tmp_path_factory):
    """A bake of a changing population (``tests/living.py``) with attributes,
    cut as the corpus's: 4 frames on disk, of which the manifest lists 2."""
    import living

    from motes.bakes import writer

    root = tmp_path_factory.mktemp("living")
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(writer, "Runner", living.LivingRunner)
        motes.bake(small(duration=0.1), root / "full")
    cut = shutil.copytree(root / "full", root / "cut")
    for folder in sorted((cut / "frames").iterdir())[4:]:
        shutil.rmtree(folder)
    manifest = json.loads((cut / "manifest.json").read_text())
    manifest["frames"] = manifest["frames"][:2]
    manifest["status"] = "running"
    (cut / "manifest.json").write_text(json.dumps(manifest, indent=1) + "\n")
    return cut


def _arrays(bake: Path, index: int) -> dict[str, np.ndarray]:
    folder = bake / "frames" / f"{index:06d}"
    return {p.name[: -len(".npy")]: np.load(p) for p in folder.glob("*.npy")}


def _swap_ids(a: dict[str, np.ndarray]) -> dict[str, Any]:
    ids = a["ids"].copy()
    ids[[3, 4]] = ids[[4, 3]]
    return {"arrays": {"ids": ids}}


def _duplicate_id(a: dict[str, np.ndarray]) -> dict[str, Any]:
    ids = a["ids"].copy()
    ids[5] = ids[4]
    return {"arrays": {"ids": ids}}


def _rename_file(key: str, file: str) -> Callable[[Path, int], None]:
    """A record whose attribute ``temperature`` is listed as ``key`` with ``file``."""

    def apply(bake: Path, index: int) -> None:
        for rel in (f"frames/{index:06d}/frame.json",):
            record = json.loads((bake / rel).read_text())
            info = record["files"].pop("attribute.temperature")
            record["files"][key] = dict(info, file=file)
            (bake / rel).write_text(json.dumps(record))
        import living

        living.rewrite_frame(bake, index, {})  # the record's checksum made right again

    return apply


# (name, the change, what the error must name); frames 3 (not in the manifest's
# list) and 1 (in it) are changed in turn
V3_CASES: list[tuple[str, Any, str]] = [
    (
        "ids.npy one shorter than positions",
        lambda a: {"arrays": {"ids": a["ids"][:-1]}},
        r"files\.ids \(ids\.npy\): shape \[\d+\], but the frame's particles",
    ),
    (
        "every array one shorter but positions",
        lambda a: {
            "arrays": {k: v[:-1] for k, v in a.items() if k != "positions"},
            "particles": len(a["ids"]) - 1,
        },
        r"files\.positions \(positions\.npy\): shape",
    ),
    ("ids not ascending", _swap_ids, r"ids\.npy: ids\[4\] = \d+ after \d+: not ascending"),
    ("an id twice", _duplicate_id, r"ids\.npy: ids\[5\] = \d+ after \d+: a duplicate"),
    (
        "an id not below next_id",
        lambda a: {"next_id": int(a["ids"][-1])},
        r"ids\.npy: id \d+ is not below the record's next_id",
    ),
    ("ids as int64", lambda a: {"arrays": {"ids": a["ids"].astype(np.int64)}}, r"ids\.npy.*'<u8'"),
    (
        "an attribute one shorter",
        lambda a: {"arrays": {"attribute.temperature": a["attribute.temperature"][:-1]}},
        r"attribute\.temperature\.npy\): shape \[\d+\], but the frame's particles",
    ),
    (
        "an attribute of shape (n, 1)",
        lambda a: {"arrays": {"attribute.age": a["attribute.age"][:, None]}},
        r"attribute\.age\.npy\): shape \[\d+, 1\]",
    ),
    (
        "an attribute in float32",
        lambda a: {"arrays": {"attribute.age": a["attribute.age"].astype(np.float32)}},
        r"attribute\.age\.npy\): dtype '<f4', not '<f8'",
    ),
    (
        "a mass of zero",
        lambda a: {
            "arrays": {"masses": np.where(np.arange(len(a["masses"])) == 2, 0.0, a["masses"])}
        },
        r"masses\.npy: masses\[2\] = 0\.0",
    ),
    (
        "a mass of NaN",
        lambda a: {
            "arrays": {"masses": np.where(np.arange(len(a["masses"])) == 1, np.nan, a["masses"])}
        },
        r"masses\.npy: masses\[1\] = nan",
    ),
    ("no ids.npy", lambda a: {"arrays": {"ids": None}}, r"lacks \['ids'\]"),
    (
        "a file of no kind",
        lambda a: {"arrays": {"extra": a["ids"]}},
        r"files\.extra \(extra\.npy\): not a file",
    ),
    (
        "attribute.../x.npy",
        _rename_file("attribute.../x", "attribute.../x.npy"),
        r"attribute\.\.\./x",
    ),
    (
        "attribute.Temp.npy",
        _rename_file("attribute.Temp", "attribute.Temp.npy"),
        r"attribute\.Temp",
    ),
    (
        "an attribute's file that is another's",
        _rename_file("attribute.temperature", "attribute.age.npy"),
        r"files\.attribute\.temperature \(attribute\.age\.npy\): file 'attribute\.age\.npy', not",
    ),
    (
        "a key with a terminal's control characters",
        _rename_file("attribute.\x1b[2J", "attribute.temperature.npy"),
        r"files\.'attribute\.\\x1b\[2J' \(attribute\.temperature\.npy\)",
    ),
    (
        "a file outside the frame",
        _rename_file("attribute.temperature", "../../manifest.json"),
        r"attribute\.temperature\.file: String should match pattern",
    ),
]


@pytest.mark.parametrize("index", [3, 1])
@pytest.mark.parametrize("name,change,match", V3_CASES, ids=[c[0] for c in V3_CASES])
def test_a_version_3_frame_that_contradicts_itself_is_a_bake_error_naming_the_file(
    living_cut, tmp_path, name, change, match, index
):
    """Each change is made with every checksum right (as someone editing a
    bake would), so only the checks of the arrays against the record and of
    what they hold can find it: open_bake, unverified reading of the frame,
    export and resume must each end in ``BakeError`` naming the file."""
    import living

    bake = Path(shutil.copytree(living_cut, tmp_path / "b"))
    if callable(change) and change.__name__ == "apply":
        change(bake, index)
    else:
        edit = change(_arrays(bake, index))
        living.rewrite_frame(bake, index, edit.pop("arrays", {}), **edit)
    with pytest.raises(motes.BakeError, match=match) as e:
        motes.open_bake(bake)
    assert f"frame {index}" in str(e.value) or f"frames[{index}]" in str(e.value)

    def lazily() -> None:
        f = motes.open_bake(bake, verify=False)[index]
        _ = f.ids, f.masses, f.positions, f.attributes

    for run in (
        lazily,
        lambda: motes.export(bake, "csv", tmp_path / "x.csv"),
        lambda: motes.resume(bake),
    ):
        with pytest.raises(motes.BakeError, match=match):
            run()
