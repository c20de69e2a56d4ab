"""motes render: videos and frames read back with imageio and Pillow, the
viewer's colours, the errors (nothing half-written left), Ctrl-C, the
progress bar only on a terminal; a bake's frame as a notebook picture."""

from __future__ import annotations

import fcntl
import io
import os
import pty
import re
import resource
import signal
import struct
import subprocess
import sys
import termios
import time
from pathlib import Path

import numpy as np
import pytest

import motes
from motes import render

imageio = pytest.importorskip("imageio.v3")
pytest.importorskip("matplotlib")
from PIL import Image  # noqa: E402  (matplotlib's dependency)

ROOT = Path(__file__).resolve().parents[1]
MOTES = [sys.executable, "-m", "motes"]


@pytest.fixture(scope="module")
def cloth(tmp_path_factory):
    text = (ROOT / "scenes" / "cloth.toml").read_text()
    text = text.replace("counts = [48, 1, 48]", "counts = [8, 1, 6]").replace(
        "indices = [0, 47]", "indices = [0, 7]"
    )
    text = text.replace("duration = 3.0", "duration = 0.3")
    out = tmp_path_factory.mktemp("cloth") / "cloth.bake"
    return motes.bake(motes.Scene.from_toml(text), out)


@pytest.fixture(scope="module")
def flow2d(tmp_path_factory):
    text = (ROOT / "scenes" / "flow.toml").read_text()
    text = text.replace("duration = 12.566370614359172", "duration = 0.2").replace(
        "count = 2000", "count = 40"
    )
    out = tmp_path_factory.mktemp("flow") / "flow.bake"
    return motes.bake(motes.Scene.from_toml(text), out)


def _cli(*args, **kw):
    return subprocess.run([*MOTES, *map(str, args)], capture_output=True, text=True, **kw)


def _leftovers(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if ".partial" in p.name)


# ---------------------------------------------------------------------------
# what is written, read back


def test_mp4_has_every_frame_at_its_size_and_fps(cloth, tmp_path):
    out = tmp_path / "movie.mp4"
    r = _cli("render", cloth.path, "--out", out, "--size", "320x240", "--fps", "12")
    assert r.returncode == 0, r.stderr
    import imageio.v2 as iio2  # its ffmpeg reader (imageio-ffmpeg)

    reader = iio2.get_reader(out, format="FFMPEG")
    fps = reader.get_meta_data()["fps"]
    frames = np.stack([image for image in reader])  # noqa: C416 (list() asks len(): inf)
    reader.close()
    assert fps == pytest.approx(12)
    assert frames.shape == (len(cloth), 240, 320, 3)
    assert _leftovers(tmp_path) == []


def test_gif_has_every_frame_at_its_size_and_duration(cloth, tmp_path):
    out = tmp_path / "movie.gif"
    r = _cli("render", cloth.path, "--out", out, "--size", "200x150", "--fps", "10")
    assert r.returncode == 0, r.stderr
    with Image.open(out) as gif:
        assert gif.n_frames == len(cloth)
        assert gif.size == (200, 150)
        assert gif.info["duration"] == 100  # ms: 1 / 10 fps
        assert gif.info["loop"] == 0


def test_frames_folder_and_a_slice_of_frames(cloth, tmp_path):
    out = tmp_path / "frames"
    r = _cli("render", cloth.path, "--out", f"{out}/", "--size", "160x120", "--frames", "1::2")
    assert r.returncode == 0, r.stderr
    names = sorted(p.name for p in out.iterdir())
    assert names == [f"frame_{k:06d}.png" for k in range(len(range(1, len(cloth), 2)))]
    for name in names:
        with Image.open(out / name) as im:
            assert im.size == (160, 120) and im.mode == "RGB"


def test_two_dimensional_bakes_are_drawn_in_the_plane(flow2d, tmp_path):
    out = render.render(flow2d, tmp_path / "flow.gif", width=120, height=100, color="set")
    with Image.open(out) as gif:
        assert gif.n_frames == len(flow2d) and gif.size == (120, 100)


# ---------------------------------------------------------------------------
# the viewer's colours


def _viewer_table(name: str) -> np.ndarray:
    """A colour table of web/src/colormap.ts, parsed from the page's source."""
    text = (ROOT / "web" / "src" / "colormap.ts").read_text()
    body = text.split(f"const {name}")[1].split("];")[0]
    rows = re.findall(r"\[([-0-9.e]+), ([-0-9.e]+), ([-0-9.e]+)\]", body)
    return np.array(rows, dtype=np.float64)


def test_colour_tables_are_the_viewers():
    assert np.array_equal(render.VIRIDIS, _viewer_table("VIRIDIS"))
    assert np.array_equal(render.PALETTE, _viewer_table("PALETTE"))


def test_viridis_is_matplotlibs():
    from matplotlib import colormaps

    # at the samples, matplotlib's table (of 256); between them, within linear's error
    at = np.linspace(0, 1, len(render.VIRIDIS))
    assert np.abs(render.viridis(at) - colormaps["viridis"](at)[:, :3]).max() < 0.005
    t = np.linspace(0, 1, 1001)
    assert np.abs(render.viridis(t) - colormaps["viridis"](t)[:, :3]).max() < 0.06
    assert np.array_equal(render.viridis([-1.0, np.nan, 2.0]), render.VIRIDIS[[0, 0, -1]])


def test_speed_colours_map_the_bakes_range(cloth):
    span = render.value_range(cloth, "speed", range(len(cloth)))
    speeds = [np.linalg.norm(f.velocities, axis=1) for f in cloth]
    assert span == (0.0, max(s.max() for s in speeds))
    frame = cloth[len(cloth) - 1]
    rgb = render.colors(frame, "speed", span)
    fastest = int(np.argmax(speeds[-1]))
    assert np.allclose(rgb[fastest], render.viridis(speeds[-1][fastest] / span[1]))


def test_a_single_set_is_drawn_in_the_first_palette_colour(cloth, tmp_path):
    out = render.render(
        cloth, tmp_path / "f", color="set", springs=False, axes=False, frames=slice(0, 1)
    )
    image = np.asarray(Image.open(out / "frame_000000.png"), dtype=np.int64)
    colours, counts = np.unique(image.reshape(-1, 3), axis=0, return_counts=True)
    not_white = [(c, k) for c, k in zip(colours, counts, strict=True) if c.min() < 240]
    most = max(not_white, key=lambda ck: ck[1])[0]
    # matplotlib's depth shading lightens far points; the nearest are drawn as given
    blue = np.round(255 * render.PALETTE[0])
    assert np.abs(image.reshape(-1, 3) - blue).sum(axis=1).min() <= 3, most


def test_camera_frames_all_by_default_and_takes_a_distance():
    cam = render.Camera()
    target, half = cam.framed(np.array([0.0, 0.0, -1.0]), np.array([2.0, 4.0, 1.0]))
    assert np.array_equal(target, [1.0, 2.0, 0.0]) and half == pytest.approx(2.2)
    cam = render.Camera(distance=3.0, target=(1.0, 1.0, 1.0), fov=90.0)
    target, half = cam.framed(np.zeros(3), np.ones(3))
    assert np.array_equal(target, [1.0, 1.0, 1.0]) and half == pytest.approx(3.0)


def test_a_2d_camera_puts_each_particle_where_its_target_and_distance_say(flow2d, tmp_path):
    """Each particle's pixel from the camera's closed form (the view's
    half-width at the target is distance * tan(fov / 2), the axes' box a
    fixed part of the picture) is drawn; a pixel far from every particle is not."""
    size, half, target = 400, 1.5, np.array([0.2, -0.1])
    camera = render.Camera(target=tuple(target), distance=half / np.tan(np.radians(20.0)))
    out = render.render(
        flow2d, tmp_path / "f", camera=camera, color="set", width=size, height=size,
        axes=False, frames=slice(0, 1),
    )  # fmt: skip
    image = np.asarray(Image.open(out / "frame_000000.png"), dtype=np.int64)
    drawn = image.min(axis=2) < 200  # not the white background
    aspect = 0.87 / 0.83  # the axes' box: (0.1, 0.1) to (0.97, 0.93) of the picture
    x = flow2d[0].positions
    u = (x[:, 0] - target[0]) / (2 * half * aspect) + 0.5
    v = (x[:, 1] - target[1]) / (2 * half) + 0.5
    inside = (u > 0.02) & (u < 0.98) & (v > 0.02) & (v < 0.98)
    assert inside.sum() > len(x) // 2
    col = np.round((0.1 + 0.87 * u) * size).astype(int)
    row = np.round(size - (0.1 + 0.83 * v) * size).astype(int)
    for r, c in zip(row[inside], col[inside], strict=True):
        assert drawn[r - 1 : r + 2, c - 1 : c + 2].any(), (r, c)
    far = np.ones_like(drawn)
    far[: round(0.07 * size)] = False  # the title: the frame's time
    for r, c in zip(row, col, strict=True):
        far[max(r - 8, 0) : r + 9, max(c - 8, 0) : c + 9] = False
    assert not (drawn & far).any()


# ---------------------------------------------------------------------------
# errors: exit 2, a clear message, nothing left


def test_missing_bake(tmp_path):
    r = _cli("render", tmp_path / "nothing.bake", "--out", tmp_path / "m.gif")
    assert r.returncode == 2
    assert "nothing.bake" in r.stderr and "Traceback" not in r.stderr
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("name", ["movie.avi", "movie.txt", "movie.mp3"])
def test_bad_extension(cloth, tmp_path, name):
    r = _cli("render", cloth.path, "--out", tmp_path / name)
    assert r.returncode == 2
    assert ".mp4" in r.stderr and ".gif" in r.stderr and "Traceback" not in r.stderr
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    "args, words",
    [
        (["--size", "wide"], "--size"),
        (["--size", "321x240"], "even"),
        (["--fps", "0"], "--fps"),
        (["--target", "1,2"], "--target"),
        (["--color", "bogus"], "--color"),
        (["--distance", "-1"], "distance"),
    ],
)
def test_bad_options(cloth, tmp_path, args, words):
    r = _cli("render", cloth.path, "--out", tmp_path / "m.mp4", *args)
    assert r.returncode == 2 and words in r.stderr, r.stderr
    assert list(tmp_path.iterdir()) == []


def test_an_existing_output_is_kept_without_force(cloth, tmp_path):
    out = tmp_path / "m.gif"
    out.write_text("mine")
    r = _cli("render", cloth.path, "--out", out)
    assert r.returncode == 2 and "--force" in r.stderr
    assert out.read_text() == "mine"
    r = _cli("render", cloth.path, "--out", out, "--force", "--size", "64x48")
    assert r.returncode == 0
    with Image.open(out) as gif:
        assert gif.n_frames == len(cloth)


def test_force_replaces_only_what_render_writes(cloth, tmp_path):
    folder = tmp_path / "mine"
    folder.mkdir()
    (folder / "notes.txt").write_text("keep")
    (folder / "frame_000000.png").write_text("old")
    r = _cli("render", cloth.path, "--out", f"{folder}/", "--force", "--size", "64x48")
    assert r.returncode == 2 and "notes.txt" in r.stderr and "not replaced" in r.stderr
    assert sorted(p.name for p in folder.iterdir()) == ["frame_000000.png", "notes.txt"]
    # the bake itself is never replaced
    r = _cli("render", cloth.path, "--out", f"{cloth.path}/", "--force", "--size", "64x48")
    assert r.returncode == 2 and "not replaced" in r.stderr
    assert motes.open_bake(cloth.path).complete
    # an earlier render of frames is
    (folder / "notes.txt").unlink()
    r = _cli("render", cloth.path, "--out", f"{folder}/", "--force", "--size", "64x48")
    assert r.returncode == 0, r.stderr
    assert len(list(folder.iterdir())) == len(cloth)


def _limited(limit: int):
    def preexec() -> None:
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # the write fails with EFBIG instead
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    return preexec


@pytest.mark.parametrize("name, limit", [("m.gif", 4000), ("frames/", 4000), ("m.mp4", 1000)])
def test_full_disk_leaves_nothing(cloth, tmp_path, name, limit):
    r = _cli(
        "render", cloth.path, "--out", tmp_path / name, "--size", "320x240",
        preexec_fn=_limited(limit),
    )  # fmt: skip
    assert r.returncode == 2, r.stderr
    assert "cannot write" in r.stderr and "Traceback" not in r.stderr
    assert list(tmp_path.iterdir()) == []


def test_ctrl_c_stops_cleanly(cloth, tmp_path):
    out = tmp_path / "frames"
    p = subprocess.Popen(
        [
            *MOTES,
            "render",
            str(cloth.path),
            "--out",
            f"{out}/",
            "--size",
            "1600x1200",
        ],  # slow frames
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and not any(tmp_path.glob(".frames.partial-*/*.png")):
        time.sleep(0.05)
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=60)
    assert p.returncode == 130, err
    assert "interrupted" in err and "nothing written" in err and "Traceback" not in err
    assert list(tmp_path.iterdir()) == []


def test_progress_bar_only_on_a_terminal(cloth, tmp_path):
    r = _cli("render", cloth.path, "--out", tmp_path / "a.gif", "--size", "64x48")
    assert r.returncode == 0 and "frame/s" not in r.stderr and "it/s" not in r.stderr
    main, child = pty.openpty()
    fcntl.ioctl(child, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 100, 0, 0))  # 100 columns
    p = subprocess.Popen(
        [*MOTES, "render", str(cloth.path), "--out", str(tmp_path / "b.gif"), "--size", "64x48"],
        stderr=child,
        stdout=subprocess.DEVNULL,
    )
    os.close(child)
    seen = b""
    while True:
        try:
            chunk = os.read(main, 4096)
        except OSError:  # the child closed the terminal
            break
        if not chunk:
            break
        seen += chunk
    os.close(main)
    assert p.wait(timeout=60) == 0
    assert f"/{len(cloth)}".encode() in seen and b"frame" in seen


# ---------------------------------------------------------------------------
# notebooks


def test_a_frame_is_a_png_for_notebooks(cloth):
    png = cloth[1]._repr_png_()
    assert png is not None
    with Image.open(io.BytesIO(png)) as im:
        assert im.format == "PNG" and im.size == (640, 480)


# ---------------------------------------------------------------------------
# the colliders, where each frame has them


def _moving_sphere(out: Path) -> motes.Bake:
    """A sphere of radius 0.3 m at (0, 1, 0) moving at 1 m/s along +x,
    baked 1 s at 2 fps; two particles out of its way."""
    ps = motes.ParticleSystem(dim=3)
    ps.add_particles(np.array([[-1.5, 2.4, 0.0], [1.5, 2.4, 0.0]]))
    ps.add_collider(motes.Sphere(center=[0.0, 1.0, 0.0], radius=0.3, velocity=[1.0, 0.0, 0.0]))
    return motes.bake(ps, out, 1.0, 2, integrator="symplectic_euler", dt=1e-2)


def _collider_pixels(bake: motes.Bake, tmp_path: Path, camera: render.Camera, size: int):
    """Per frame, the pixels a render with colliders draws differently
    from one without them."""
    shown = render.render(
        bake, tmp_path / "with", camera=camera, width=size, height=size, axes=False
    )
    hidden = render.render(
        bake, tmp_path / "without", camera=camera, width=size, height=size, axes=False,
        colliders=False,
    )  # fmt: skip
    out = []
    for k in range(len(bake)):
        a = np.asarray(Image.open(shown / f"frame_{k:06d}.png"), dtype=np.int64)
        b = np.asarray(Image.open(hidden / f"frame_{k:06d}.png"), dtype=np.int64)
        out.append(np.abs(a - b).max(axis=2) > 8)
    return out


def test_a_sphere_collider_is_drawn_as_a_disc_that_moves_with_its_pose(tmp_path):
    """Seen from +z at the sphere's height, the sphere is a disc about the
    picture's middle at frame 0 (the camera looks at its centre) and 1 m to
    the right at 1 s; the disc's width over that shift is its diameter over
    1 m, a ratio no drawing constant enters."""
    bake = _moving_sphere(tmp_path / "b")
    size = 400
    camera = render.Camera(azimuth=0.0, elevation=0.0, target=(0.0, 1.0, 0.0), distance=4.0)
    masks = _collider_pixels(bake, tmp_path, camera, size)
    assert len(masks) == 3
    centres, widths = [], []
    for mask in masks:
        rows, cols = np.nonzero(mask)
        assert len(rows) > 100
        centres.append((cols.mean(), rows.mean()))
        width, height = np.ptp(cols) + 1, np.ptp(rows) + 1
        assert abs(width - height) <= 0.06 * width  # a disc, not an ellipse
        widths.append(width)
    # frame 0: the disc covers the middle of the picture, centred near it
    # (matplotlib's 3-D axes sit a few pixels off the picture's centre)
    assert masks[0][size // 2, size // 2]
    assert abs(centres[0][0] - size / 2) < 0.02 * size
    assert abs(centres[0][1] - size / 2) < 0.02 * size
    # at 1 s it has left the middle, moved right (+x) and not up or down
    assert not masks[-1][size // 2, size // 2]
    shift = centres[-1][0] - centres[0][0]
    assert shift > 0.1 * size and abs(centres[-1][1] - centres[0][1]) < 3
    assert widths[0] / shift == pytest.approx(0.6, rel=0.1)
    # half way at 0.5 s
    assert centres[1][0] - centres[0][0] == pytest.approx(shift / 2, rel=0.05)


def test_without_colliders_the_pictures_are_those_of_the_particles_alone(tmp_path):
    bake = _moving_sphere(tmp_path / "b")
    r = _cli(
        "render", bake.path, "--out", tmp_path / "cli", "--size", "200x200", "--no-colliders",
        "--no-axes",
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    alone = render.render(
        bake, tmp_path / "api", width=200, height=200, axes=False, colliders=False
    )
    drawn = render.render(bake, tmp_path / "drawn", width=200, height=200, axes=False)
    for k in range(len(bake)):
        a = np.asarray(Image.open(tmp_path / "cli" / f"frame_{k:06d}.png"))
        assert np.array_equal(a, np.asarray(Image.open(alone / f"frame_{k:06d}.png")))
        assert not np.array_equal(a, np.asarray(Image.open(drawn / f"frame_{k:06d}.png")))


@pytest.mark.parametrize("dim", [2, 3])
def test_every_kind_of_collider_is_drawn(dim, tmp_path):
    from matplotlib.patches import Polygon
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    z = [0.0] * (dim - 2)
    ps = motes.ParticleSystem(dim=dim)
    ps.add_particles(np.array([[-1.0, 2.0, *z], [1.0, -0.2, *z]]))
    ps.add_collider(motes.Plane(point=[0.0, -0.5, *z], normal=[0.2, 1.0, *z]))
    ps.add_collider(motes.Sphere(center=[-1.0, 1.0, *z], radius=0.4))
    ps.add_collider(motes.Box(center=[1.0, 1.0, *z], half_extents=[0.3, 0.1, *[0.2] * (dim - 2)]))
    ps.add_collider(motes.Capsule(a=[-1.5, -0.2, *z], b=[-0.5, 0.3, *z], radius=0.15))
    ps.add_collider(motes.Cylinder(a=[0.5, -0.2, *z], b=[1.5, 0.3, *z], radius=0.15))
    kinds = 5
    if dim == 3:
        ps.add_collider(
            motes.TriangleMesh(
                vertices=[[0.0, 0.0, 0.0], [0.5, 0.0, 0.0], [0.0, 0.5, 0.5]], triangles=[[0, 1, 2]]
            )
        )
        kinds = 6
    bake = motes.bake(ps, tmp_path / "b", 0.1, 10)
    painter = render.Painter(bake, render.Camera(), [0, 1])
    painter.draw(1)
    kind = Poly3DCollection if dim == 3 else Polygon
    assert sum(isinstance(a, kind) for a in painter.artists) == kinds
    masks = _collider_pixels(bake, tmp_path, render.Camera(), 200)
    assert all(m.sum() > 200 for m in masks)


def test_a_plane_is_cut_to_the_view_s_cube_as_the_closed_form_has_it():
    from motes._draw import plane_in_box

    lo, hi = -np.ones(3), np.ones(3)
    # the ground through the middle: the square of the cube's side
    square = plane_in_box(np.zeros(3), np.array([0.0, 1.0, 0.0]), lo, hi)
    assert len(square) == 4
    np.testing.assert_allclose(np.abs(square), np.broadcast_to([1.0, 0.0, 1.0], (4, 3)))
    # x + y + z = 0: the regular hexagon through the midpoints of six edges,
    # its corners sqrt(2) from the middle and 60 degrees apart, in order
    hexagon = plane_in_box(np.zeros(3), np.ones(3), lo, hi)
    assert len(hexagon) == 6
    np.testing.assert_allclose(np.linalg.norm(hexagon, axis=1), np.sqrt(2), rtol=1e-12)
    np.testing.assert_allclose(hexagon.sum(axis=1), 0.0, atol=1e-12)
    turns = np.einsum("ij,ij->i", hexagon, np.roll(hexagon, -1, axis=0)) / 2
    np.testing.assert_allclose(turns, np.cos(np.pi / 3), rtol=1e-12)
    # a plane that misses the cube draws nothing
    assert len(plane_in_box(np.array([0.0, 5.0, 0.0]), np.array([0.0, 1.0, 0.0]), lo, hi)) == 0


def test_a_2d_circle_collider_is_drawn_where_the_camera_and_its_pose_put_it(tmp_path):
    """In 2-D, a moving circle's pixels are centred where the camera's
    closed form (as in the 2-D camera test above) puts its centre at each
    frame's time, and span its diameter."""
    ps = motes.ParticleSystem(dim=2)
    ps.add_particles(np.array([[-1.8, 1.8], [1.8, -1.8]]))
    ps.add_collider(motes.Sphere(center=[-0.5, 0.2], radius=0.25, velocity=[1.0, 0.0]))
    bake = motes.bake(ps, tmp_path / "b", 1.0, 2, integrator="symplectic_euler", dt=1e-2)
    size, half, target = 400, 1.5, np.array([0.0, 0.0])
    camera = render.Camera(target=tuple(target), distance=half / np.tan(np.radians(20.0)))
    masks = _collider_pixels(bake, tmp_path, camera, size)
    aspect = 0.87 / 0.83  # the axes' box: (0.1, 0.1) to (0.97, 0.93) of the picture
    for frame, mask in zip(bake, masks, strict=True):
        centre = np.array([-0.5 + frame.time, 0.2])
        u = (centre[0] - target[0]) / (2 * half * aspect) + 0.5
        v = (centre[1] - target[1]) / (2 * half) + 0.5
        col, row = (0.1 + 0.87 * u) * size, size - (0.1 + 0.83 * v) * size
        rows, cols = np.nonzero(mask)
        assert abs(cols.mean() - col) < 1.5 and abs(rows.mean() - row) < 1.5
        # the diameter: 2 r over the view's height of 2 half, across 83% of the picture
        assert np.ptp(rows) + 1 == pytest.approx(2 * 0.25 / (2 * half) * 0.83 * size, abs=3)
