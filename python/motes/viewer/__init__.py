"""The browser viewer: plays a bake, or runs a live simulation you can poke.

- :mod:`~motes.viewer.protocol`: the binary frame format and the commands
  from the page, checked before use;
- :mod:`~motes.viewer.session`: what is shown, a bake or a live system;
- :mod:`~motes.viewer.server`: the Starlette app, its uvicorn thread and
  ``motes.view``.

The page itself is built from ``web/`` into ``motes/_web``. See
``docs/viewer.md``.
"""

from motes.viewer.protocol import CommandError, frame_bytes, parse_command, topology_bytes
from motes.viewer.server import Server, view
from motes.viewer.session import BakeSession, LiveSession, live_session_for_scene

__all__ = [
    "BakeSession",
    "CommandError",
    "LiveSession",
    "Server",
    "frame_bytes",
    "live_session_for_scene",
    "parse_command",
    "topology_bytes",
    "view",
]
