import sys
from pathlib import Path

# The recorder (tests/replay/recorder.py) is imported by name from the replay tests
# (pytest runs in importlib mode, which puts no test folder on sys.path).
sys.path.insert(0, str(Path(__file__).parent))
