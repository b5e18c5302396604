import sys
from pathlib import Path

# Worker processes (spawn) and Ray tasks import the stand-in trial functions of fakes.py by module
# name; pytest's importlib mode puts no test folder on sys.path, so we do (children inherit it).
sys.path.insert(0, str(Path(__file__).parent))
