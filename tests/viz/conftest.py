import sys
from pathlib import Path

# The sim stand-ins (tests/sim/standins.py) drive the episodes drawn here (pytest's importlib mode
# puts no test folder on sys.path).
sys.path.insert(0, str(Path(__file__).parents[1] / "sim"))
