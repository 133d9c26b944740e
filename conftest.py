"""pytest: make every package's pure library importable without sourcing the catkin workspace."""

import sys
from pathlib import Path

_ROOT = Path(__file__).resolve().parent
for _lib in sorted(_ROOT.glob("src/*/src")):
    if str(_lib) not in sys.path:
        sys.path.insert(0, str(_lib))
