import sys
from pathlib import Path

_HERE = str(Path(__file__).resolve().parent)
if _HERE not in sys.path:  # appended: a folder put first would shadow tests/conftest.py
    sys.path.append(_HERE)
