"""`provenance.json`: what produced the files of a run folder (a benchmark, a training run).

One record per run, appended, so a folder that was resumed keeps its whole history:

    {"format": 1, "runs": [{"started_utc": ..., "ended_utc": ..., "status": ..., "command_line": [...],
                            "git": {"revision": ..., "dirty": ..., "root": ...} | null, "packages": {...},
                            "agrnav_source": ..., "python": {...}, "platform": ..., "machine": ...,
                            "cpu_model": ..., "cpu_count": ..., "cpus_usable": ..., "torch_threads": ...,
                            "extra": {...}}, ...]}

`write_provenance` appends a record at the start of a run (`ended_utc` and `status` null);
`finish_provenance` completes the last one when the run ends; `recorded_run` does both around a block
(status `completed`, `failed` with the error, or `interrupted`). The git fields describe the source tree
of the agrnav package that ran, when that tree is a git checkout holding the package (an installed copy
inside some other repository is not one): `revision` = HEAD, `dirty` = tracked files differ from HEAD;
otherwise `git` is null. Nothing here fails a run for want of git, /proc or a package; a
provenance.json that is not this format is a BadInputFileError naming it (docs/CONTRACTS.md,
"Provenance").
"""

from __future__ import annotations

import contextlib
import importlib.metadata
import json
import os
import platform
import subprocess
import sys
from collections.abc import Iterator
from datetime import UTC, datetime
from pathlib import Path

from agrnav.errors import BadArgumentError, BadInputFileError

FILE_NAME = "provenance.json"
FORMAT = 1
#: Distributions whose versions each record lists (null where not installed).
PACKAGES = ("agrnav", "numpy", "scipy", "torch", "numba")


def utc_now() -> str:
    """The current time, ISO 8601 in UTC (seconds resolution)."""
    return datetime.now(UTC).isoformat(timespec="seconds")


def _git(args: list[str], cwd: Path) -> str | None:
    try:
        r = subprocess.run(["git", *args], cwd=cwd, capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return None
    return r.stdout if r.returncode == 0 else None


def package_source() -> Path:
    """The folder of the agrnav package that is running."""
    import agrnav

    return Path(agrnav.__file__).resolve().parent


def git_state(source: Path | None = None) -> dict | None:
    """{"revision", "dirty", "root"} of the git checkout holding `source` (default: the running agrnav
    package) as a tracked folder, else None; never raises."""
    src = Path(source) if source is not None else package_source()
    try:
        top = _git(["rev-parse", "--show-toplevel"], src)
        if top is None:
            return None
        root = Path(top.strip())
        marker = src / "__init__.py" if (src / "__init__.py").is_file() else src
        # the package must be tracked there: a copy installed into a venv inside another repository is not
        if _git(["ls-files", "--error-unmatch", str(marker.relative_to(root))], root) is None:
            return None
        head = _git(["rev-parse", "HEAD"], root)
        status = _git(["status", "--porcelain", "--untracked-files=no"], root)
    except (OSError, ValueError):
        return None
    if head is None:
        return None
    return {"revision": head.strip(), "dirty": None if status is None else bool(status.strip()), "root": str(root)}


def package_versions(names=PACKAGES) -> dict[str, str | None]:
    """Installed version of each distribution (importlib.metadata), None where it is not installed."""
    out = {}
    for name in names:
        try:
            out[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            out[name] = None
    return out


def cpu_model() -> str | None:
    """The CPU's model name (/proc/cpuinfo, else platform.processor()), None when neither says."""
    try:
        with open("/proc/cpuinfo", encoding="utf-8", errors="replace") as f:
            for line in f:
                key, _, value = line.partition(":")
                if key.strip() in ("model name", "Model", "Hardware", "cpu model") and value.strip():
                    return value.strip()
    except OSError:
        pass
    return platform.processor() or None


def _torch_threads() -> int | None:
    torch = sys.modules.get("torch")  # only when the run imported it: never imported for this
    try:
        return int(torch.get_num_threads()) if torch is not None else None
    except Exception:  # noqa: BLE001 - a half-imported torch: no figure rather than no run
        return None


def run_record(command_line: list[str] | None = None, extra: dict | None = None) -> dict:
    """One run's record as of now (see the module docstring), `ended_utc` and `status` null."""
    if extra is not None and not isinstance(extra, dict):
        raise BadArgumentError(f"provenance extra: expected a dict or None, found {type(extra).__name__}")
    try:
        usable = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        usable = None
    return {
        "started_utc": utc_now(), "ended_utc": None, "status": None,
        "command_line": [str(a) for a in (sys.argv if command_line is None else command_line)],
        "git": git_state(), "packages": package_versions(), "agrnav_source": str(package_source()),
        "python": {"version": platform.python_version(), "implementation": platform.python_implementation(),
                   "executable": sys.executable},
        "platform": platform.platform(), "machine": platform.machine(), "cpu_model": cpu_model(),
        "cpu_count": os.cpu_count(), "cpus_usable": usable, "torch_threads": _torch_threads(),
        "extra": dict(extra or {}),
    }


def read_provenance(folder: str | Path) -> dict:
    """The provenance of `folder` ({"format": 1, "runs": []} when it has none yet)."""
    p = Path(folder) / FILE_NAME
    if not p.is_file():
        return {"format": FORMAT, "runs": []}
    try:
        data = json.loads(p.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise BadInputFileError(f"{p}: expected a provenance JSON file, found unreadable content ({e}); "
                                f"move it away to start a new history") from None
    if not (isinstance(data, dict) and isinstance(data.get("runs"), list)):
        raise BadInputFileError(f"{p}: expected a JSON object with a 'runs' list, found "
                                f"{type(data).__name__} {sorted(data) if isinstance(data, dict) else ''}")
    return data


def _write(folder: Path, data: dict) -> Path:
    p = folder / FILE_NAME
    tmp = p.with_name(p.name + ".tmp")
    tmp.write_text(json.dumps(data, indent=2, default=str) + "\n", encoding="utf-8")
    os.replace(tmp, p)
    return p


def write_provenance(folder: str | Path, command_line: list[str] | None = None, extra: dict | None = None) -> Path:
    """Append a record of the run starting now to `folder`/provenance.json (created with the folder if
    needed); `command_line` defaults to sys.argv; `extra` (JSON-able) is stored under "extra". Returns the
    file's path. Call `finish_provenance` when the run ends."""
    f = Path(folder)
    f.mkdir(parents=True, exist_ok=True)
    data = read_provenance(f)
    data["runs"].append(run_record(command_line, extra))
    return _write(f, data)


def finish_provenance(folder: str | Path, status: str = "completed", extra: dict | None = None) -> Path:
    """Complete the last record of `folder`/provenance.json: `ended_utc` = now, `status`, `extra` merged
    into its "extra", and torch's thread count if the run imported torch since it started."""
    f = Path(folder)
    data = read_provenance(f)
    if not data["runs"]:
        raise BadInputFileError(f"{f / FILE_NAME}: expected a run started by write_provenance, found none")
    run = data["runs"][-1]
    run["ended_utc"] = utc_now()
    run["status"] = status
    if run.get("torch_threads") is None:
        run["torch_threads"] = _torch_threads()
    if extra:
        run.setdefault("extra", {}).update(extra)
    return _write(f, data)


@contextlib.contextmanager
def recorded_run(folder: str | Path, command_line: list[str] | None = None,
                 extra: dict | None = None) -> Iterator[Path]:
    """`write_provenance` before the block, `finish_provenance` after it: status `completed`, `failed`
    (with the error under extra.error) or `interrupted` (KeyboardInterrupt); the exception goes on."""
    path = write_provenance(folder, command_line, extra)
    try:
        yield path
    except KeyboardInterrupt:
        finish_provenance(folder, "interrupted")
        raise
    except BaseException as e:
        finish_provenance(folder, "failed", {"error": f"{type(e).__name__}: {e}"})
        raise
    finish_provenance(folder, "completed")


__all__ = ["FILE_NAME", "PACKAGES", "cpu_model", "finish_provenance", "git_state", "package_versions",
           "read_provenance", "recorded_run", "run_record", "utc_now", "write_provenance"]
