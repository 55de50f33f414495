"""pytest runs in importlib mode: the beds shared by the engine's tests (beds.py) are put
on the path here."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
