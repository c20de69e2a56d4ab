"""Writes python/motes/_kinds.pyi, the stubs of the classes made from the
engine's declarations (one per force and collider kind).

    python scripts/stubs.py          # write it
    python scripts/stubs.py --check  # exit 1 when it is out of date
"""

import sys
from pathlib import Path

from motes import _kinds

FILE = Path(__file__).resolve().parent.parent / "python" / "motes" / "_kinds.pyi"

if __name__ == "__main__":
    text = _kinds.stub_text()
    if "--check" in sys.argv:
        ok = FILE.exists() and FILE.read_text() == text
        print(f"{FILE.name}: {'current' if ok else 'out of date (python scripts/stubs.py)'}")
        sys.exit(0 if ok else 1)
    FILE.write_text(text)
    print(f"wrote {FILE}")
