"""Pictures and videos of a bake without a browser: ``motes render``.

Each frame is drawn by matplotlib (the Agg backend, no display needed) as a
scatter of the particles, coloured as the viewer colours them (the same
viridis samples for quantities, the same Tableau 10 palette for sets, the
same colour ramps over life; :func:`colors`), sized by their radius, with
the springs as faint lines and the colliders in the viewer's colour where
each frame has them (translucent surfaces in 3-D, outlines in 2-D; see
:mod:`motes._draw`), seen by a :class:`Camera`. The frames go to

- an MP4 (H.264, through imageio and the ffmpeg that ``imageio-ffmpeg``
  ships),
- a GIF (Pillow, looping), or
- a folder of PNG files (``frame_000000.png``, ... one per frame, Pillow).

The output is written beside its destination under a temporary name and
renamed into place only when every frame is in it: an interrupted run (Ctrl-C),
a full disk or any other failure leaves nothing under the name asked for.

matplotlib, imageio and imageio-ffmpeg are optional (``pip install
"motes[render]"``); without them ``motes render`` says what to install.

Scenes are y-up (as the viewer); the pictures are too. Two-dimensional
bakes are drawn in the plane.
"""

from __future__ import annotations

import argparse
import errno
import math
import os
import re
import shutil
import sys
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from motes._draw import (
    BORN_LATER,
    COLLIDER_COLOR,
    COLOR_MODES,
    CONSTANT,
    PALETTE,
    VIRIDIS,
    Camera,
    Painter,
    RenderError,
    bounds,
    categorical,
    colors,
    diameters,
    frame_png,
    value_range,
    viridis,
)
from motes._errors import InputError, MotesError

if TYPE_CHECKING:
    from motes.bakes.reader import Bake

__all__ = [
    "BORN_LATER",
    "COLLIDER_COLOR",
    "COLOR_MODES",
    "CONSTANT",
    "FORMATS",
    "PALETTE",
    "VIRIDIS",
    "Camera",
    "Painter",
    "RenderError",
    "add_parser",
    "bounds",
    "categorical",
    "colors",
    "command",
    "diameters",
    "frame_png",
    "output_kind",
    "render",
    "value_range",
    "viridis",
]

EXIT_OK = 0
EXIT_USAGE = 2
EXIT_INTERRUPTED = 130

FORMATS = (".mp4", ".gif")
"""The video formats (by the extension of ``--out``); anything else without
an extension, or ending in ``/``, is a folder of PNG frames."""


# ---------------------------------------------------------------------------
# writing


def output_kind(out: str) -> str:
    """``mp4``, ``gif`` or ``frames`` (a folder) for ``--out``; RenderError otherwise."""
    p = Path(out)
    if out.endswith(("/", os.sep)) or p.is_dir():
        return "frames"
    suffix = p.suffix.lower()
    if suffix in FORMATS:
        return suffix[1:]
    if not suffix:
        return "frames"
    raise RenderError(
        f"--out {out}: cannot write {suffix} files; give a .mp4 or .gif file, "
        "or a folder (frames/) for PNG frames"
    )


def _writer(
    kind: str, path: Path, fps: float
) -> tuple[Callable[[np.ndarray], None], Callable[[], None]]:
    """(write one frame, finish) for ``kind`` at ``path`` (a temporary name)."""
    if kind == "frames":
        from PIL import Image

        path.mkdir()
        count = [0]

        def write_png(image: np.ndarray) -> None:
            Image.fromarray(image).save(path / f"frame_{count[0]:06d}.png")
            count[0] += 1

        return write_png, lambda: None
    if kind == "gif":
        from PIL import Image

        images: list[Any] = []

        def add(image: np.ndarray) -> None:
            images.append(Image.fromarray(image).quantize(colors=256, dither=Image.Dither.NONE))

        def save() -> None:
            if not images:
                raise RenderError("no frames to write")
            images[0].save(
                path,
                format="GIF",
                save_all=True,
                append_images=images[1:],
                duration=round(1000 / fps),
                loop=0,
            )

        return add, save
    try:
        import imageio.v2 as imageio
        import imageio_ffmpeg  # noqa: F401  (the ffmpeg binary)
    except ImportError:
        raise RenderError(
            'writing MP4 needs imageio and imageio-ffmpeg: pip install "motes[render]" '
            "(or write a .gif or a folder of PNG frames)"
        ) from None
    import imageio_ffmpeg

    written = [0]
    writer = imageio.get_writer(
        str(path),
        format="FFMPEG",
        mode="I",
        fps=fps,
        codec="libx264",
        macro_block_size=1,
        pixelformat="yuv420p",
        ffmpeg_log_level="error",
    )

    def append(image: np.ndarray) -> None:
        writer.append_data(image)
        written[0] += 1

    def close() -> None:
        writer.close()
        # ffmpeg's failures (a full disk among them) do not reach imageio:
        # count what the file holds
        try:
            count, _ = imageio_ffmpeg.count_frames_and_secs(str(path))
        except (RuntimeError, OSError) as e:
            raise OSError(errno.EIO, f"the video is unreadable ({e}); is the disk full?") from None
        if count != written[0]:
            raise OSError(
                errno.EIO, f"the video holds {count} of {written[0]} frames; is the disk full?"
            )

    return append, close


def _remove(path: Path) -> None:
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path, ignore_errors=True)
    else:
        try:
            path.unlink()
        except FileNotFoundError:
            pass


_FRAME_FILE = re.compile(r"frame_[0-9]{6}\.png")


def _check_replaceable(target: Path, kind: str) -> None:
    """``--force`` replaces only what ``motes render`` writes: a file of the
    same kind, or a folder holding nothing but ``frame_NNNNNN.png`` files."""
    if target.is_symlink():
        raise RenderError(f"{target} is a link; not replaced")
    if kind == "frames":
        if not target.is_dir():
            raise RenderError(f"{target} is a file, not a folder of frames; not replaced")
        others = [p.name for p in target.iterdir() if not _FRAME_FILE.fullmatch(p.name)]
        if others or any(not p.is_file() for p in target.iterdir()):
            raise RenderError(
                f"{target} holds other files than frame_NNNNNN.png ({', '.join(sorted(others)[:3])}"
                f"{', ...' if len(others) > 3 else ''}); not replaced"
            )
    elif not target.is_file():
        raise RenderError(f"{target} is not a file; not replaced")


def render(
    bake: Bake | str | os.PathLike[str],
    out: str | os.PathLike[str],
    *,
    camera: Camera | None = None,
    fps: float | None = None,
    color: str = "auto",
    width: int = 800,
    height: int = 600,
    frames: slice | None = None,
    springs: bool = True,
    axes: bool = True,
    colliders: bool = True,
    force: bool = False,
    progress: Callable[[int, int], None] | None = None,
) -> Path:
    """Draws the frames of ``bake`` (a :class:`~motes.bakes.Bake` or its
    folder) and writes them to ``out``: a ``.mp4``, a ``.gif``, or a folder
    of PNG frames; returns ``out``. ``fps`` (frames per second of video;
    default the bake's), ``width`` x ``height`` pixels, ``frames`` a slice
    of the bake's frames (default all); ``springs``, ``axes`` and
    ``colliders`` whether to draw them. ``progress(done, total)`` is called
    after each frame. ``out`` appears only when complete (it is written
    under a temporary name beside it); one that exists is replaced with
    ``force`` (only a file of the same kind, or a folder of nothing but
    ``frame_NNNNNN.png`` files: what ``motes render`` writes), else
    ``RenderError``."""
    from motes.bakes import Bake, open_bake

    kind = output_kind(str(out))
    if not isinstance(bake, Bake):
        bake = open_bake(bake)
    camera = camera or Camera()
    fps = float(fps if fps is not None else bake.manifest["fps"])
    if not (fps > 0 and math.isfinite(fps)):
        raise RenderError(f"--fps must be a positive number, got {fps:g}")
    for name, v in (("width", width), ("height", height)):
        if not 16 <= v <= 8192:
            raise RenderError(f"--size: the {name} must be in [16, 8192] pixels, got {v}")
    if kind == "mp4" and (width % 2 or height % 2):
        raise RenderError(f"--size {width}x{height}: an MP4's width and height must be even")
    chosen = list(range(len(bake)))[frames or slice(None)]
    if not chosen:
        raise RenderError(f"{bake.path}: no frames to render")
    target = Path(out)
    if target.exists() or target.is_symlink():
        if not force:
            raise RenderError(f"{target} exists (--force replaces it)")
        _check_replaceable(target, kind)
    if not target.parent.is_dir():
        raise RenderError(f"--out {out}: the folder {target.parent} does not exist")
    painter = Painter(
        bake,
        camera,
        chosen,
        color=color,
        width=width,
        height=height,
        springs=springs,
        axes=axes,
        colliders=colliders,
    )
    suffix = "" if kind == "frames" else target.suffix
    partial = target.parent / f".{target.stem}.partial-{os.getpid()}{suffix}"
    _remove(partial)
    try:
        write, finish = _writer(kind, partial, fps)
        for done, i in enumerate(chosen, start=1):
            write(painter.draw(i))
            if progress is not None:
                progress(done, len(chosen))
        finish()
        if target.exists() or target.is_symlink():
            _remove(target)
        os.replace(partial, target)
    except BaseException as e:
        _remove(partial)
        if isinstance(e, (KeyboardInterrupt, MotesError)):
            raise
        if isinstance(e, OSError):
            raise RenderError(f"cannot write {target}: {e.strerror or e}") from None
        if isinstance(e, Exception):  # imageio / ffmpeg: a broken pipe, a failed encoder
            raise RenderError(f"cannot write {target}: {e}") from None
        raise
    return target


# ---------------------------------------------------------------------------
# the command


def _floats(text: str, n: int, what: str) -> tuple[float, ...]:
    try:
        values = tuple(float(x) for x in text.split(","))
    except ValueError:
        values = ()
    if len(values) != n:
        raise RenderError(f"{what}: {n} comma-separated numbers, got {text!r}")
    return values


def _size(text: str) -> tuple[int, int]:
    w, _, h = text.lower().partition("x")
    try:
        return int(w), int(h)
    except ValueError:
        raise RenderError(f"--size: WIDTHxHEIGHT in pixels (800x600), got {text!r}") from None


def _slice(text: str) -> slice:
    try:
        parts = [int(x) if x else None for x in text.split(":")]
    except ValueError:
        parts = []
    if not 1 <= len(parts) <= 3:
        raise RenderError(f"--frames: START:STOP[:STEP] (Python's slice), got {text!r}")
    if len(parts) == 1:
        return slice(parts[0], None if parts[0] == -1 else (parts[0] or 0) + 1)
    return slice(*parts)


def add_parser(sub: Any) -> None:
    """Registers ``motes render`` in the ``motes`` command's subparsers."""
    r = sub.add_parser(
        "render",
        help="draw a bake's frames into a video (.mp4, .gif) or PNG frames, no browser needed",
        description=(
            "Draw each frame of a bake (matplotlib, coloured as the viewer colours it) and "
            "write them to a .mp4 (imageio-ffmpeg), a .gif, or a folder of PNG frames. "
            "The output appears only when complete. Needs the render extra: "
            'pip install "motes[render]".'
        ),
    )
    r.add_argument("bake", help="the bake folder (motes run SCENE --out DIR)")
    r.add_argument("--out", required=True, help="movie.mp4, movie.gif, or frames/ (PNG files)")
    r.add_argument("--force", action="store_true", help="replace --out if it exists")
    r.add_argument("--fps", type=float, default=None, help="frames per second (the bake's)")
    r.add_argument("--size", default="800x600", help="WIDTHxHEIGHT in pixels (800x600)")
    r.add_argument(
        "--color",
        default="auto",
        help=f"colour by: {', '.join(COLOR_MODES)}, attribute:NAME[:K] (auto)",
    )
    r.add_argument(
        "--azimuth", type=float, default=30.0, help="degrees about the up axis, 0 = from +z (30)"
    )
    r.add_argument("--elevation", type=float, default=20.0, help="degrees above the ground (20)")
    r.add_argument(
        "--distance", type=float, default=None, help="m from the target (default: frame all)"
    )
    r.add_argument(
        "--target", default=None, help="X,Y,Z (m) looked at (default: the particles' centre)"
    )
    r.add_argument("--fov", type=float, default=40.0, help="field of view, degrees (40)")
    r.add_argument("--frames", default=None, help="which frames, START:STOP[:STEP] (all)")
    r.add_argument("--no-springs", action="store_true", help="do not draw the springs")
    r.add_argument("--no-axes", action="store_true", help="hide the axes")
    r.add_argument("--no-colliders", action="store_true", help="do not draw the colliders")
    r.add_argument("--no-progress", action="store_true", help="do not show a progress bar")
    r.set_defaults(func=command)


def command(args: argparse.Namespace) -> int:
    """``motes render``: exit 0 when written, 2 on a bad input or an output
    that cannot be written (nothing is left under ``--out``), 130 on Ctrl-C."""
    from motes.bakes import open_bake

    try:
        output_kind(args.out)
        bake = open_bake(args.bake)
        camera = Camera(
            azimuth=args.azimuth,
            elevation=args.elevation,
            distance=args.distance,
            target=None if args.target is None else _floats(args.target, bake.dim, "--target"),
            fov=args.fov,
        )
        width, height = _size(args.size)
        chosen = None if args.frames is None else _slice(args.frames)
        from motes._bar import stderr_bar

        bar = stderr_bar(
            len(range(len(bake))[chosen or slice(None)]),
            "frame",
            args.no_progress or not sys.stderr.isatty(),
        )
        try:
            written = render(
                bake,
                args.out,
                camera=camera,
                fps=args.fps,
                color=args.color,
                width=width,
                height=height,
                frames=chosen,
                springs=not args.no_springs,
                axes=not args.no_axes,
                colliders=not args.no_colliders,
                force=args.force,
                progress=lambda done, total: bar.update(done - bar.n),
            )
        finally:
            bar.close()
    except KeyboardInterrupt:
        print(f"motes render: interrupted; nothing written to {args.out}", file=sys.stderr)
        return EXIT_INTERRUPTED
    except InputError as e:
        print(f"motes render: error: {e}", file=sys.stderr)
        return EXIT_USAGE
    print(f"motes render: wrote {written}")
    return EXIT_OK
