"""motes in a Jupyter notebook, executed by nbclient in a real kernel: a
bake's frame shows as a picture, and ``motes.view`` of a bake and of a
ParticleSystem shows the viewer's page inline, an IFrame to a server that
answers."""

from __future__ import annotations

import base64
import io
import re
from pathlib import Path

import pytest

import motes

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")
pytest.importorskip("ipykernel")
pytest.importorskip("matplotlib")

ROOT = Path(__file__).resolve().parents[1]
pytestmark = pytest.mark.skipif(
    not (ROOT / "python" / "motes" / "_web" / "index.html").exists(),
    reason="the viewer's page is not built (npm ci && npm run build in web/)",
)


@pytest.fixture(scope="module")
def chain(tmp_path_factory):
    text = (ROOT / "scenes" / "chain.toml").read_text().replace("duration = 6.0", "duration = 0.1")
    out = tmp_path_factory.mktemp("chain") / "chain.bake"
    return motes.bake(motes.Scene.from_toml(text), out)


def _run(cells: list[str]) -> list[list[dict]]:
    nb = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell(c) for c in cells])
    client = nbclient.NotebookClient(nb, timeout=120, kernel_name="python3")
    client.execute()
    return [cell["outputs"] for cell in nb.cells]


def _iframe(outputs: list[dict]) -> str:
    html = [o["data"]["text/html"] for o in outputs if "text/html" in o.get("data", {})]
    assert len(html) == 1, outputs
    return html[0]


def test_notebook_shows_frames_and_the_viewer_inline(chain):
    from PIL import Image

    outputs = _run(
        [
            f"import motes, urllib.request\nbake = motes.open_bake({str(chain.path)!r})\nbake[1]",
            "server = motes.view(bake)",
            "print(urllib.request.urlopen(server.url).status, server.url)",
            "import numpy as np\n"
            "ps = motes.ParticleSystem(dim=3)\n"
            "chain = ps.add_particles([[0.1 * i, 1.0, 0.0] for i in range(5)], masses=0.05)\n"
            "ps.pin(chain[0])\n"
            "ps.add_force(motes.Springs(np.c_[chain[:-1], chain[1:]], stiffness=100.0))\n"
            "ps.add_force(motes.Gravity())\n"
            "live = motes.view(ps)",
            "print(urllib.request.urlopen(live.url).status, live.url)\nserver.stop(); live.stop()",
        ]
    )
    # the frame: a PNG picture of it
    png = [o["data"]["image/png"] for o in outputs[0] if "image/png" in o.get("data", {})]
    assert len(png) == 1
    with Image.open(io.BytesIO(base64.b64decode(png[0]))) as im:
        assert im.format == "PNG" and im.size == (640, 480)
    # the bake's viewer: an IFrame to the server, which serves the page
    status, url = "".join(o.get("text", "") for o in outputs[2]).split()
    assert status == "200"
    html = _iframe(outputs[1])
    assert re.search(r"<iframe\b", html) and f'src="{url}"' in html.replace("&amp;", "&")
    # a live system's viewer too
    status, url = "".join(o.get("text", "") for o in outputs[4]).split()
    assert status == "200"
    html = _iframe(outputs[3])
    assert re.search(r"<iframe\b", html) and f'src="{url}"' in html.replace("&amp;", "&")
