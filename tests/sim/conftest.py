import sys
from pathlib import Path

# Stand-ins (tests/sim/standins.py) are imported by name from the sim and bench tests
# (pytest runs in importlib mode, which puts no test folder on sys.path).
sys.path.insert(0, str(Path(__file__).parent))
