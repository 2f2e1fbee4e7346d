"""Whole runs computed once per version of the code and shared by every test, file and
xdist worker (docs/testing.md, "The run cache").

A run is stored as a pickle under ``<cache>/<code version>-<run id>/<key>.pkl``, where the
key is a hash of what the run is (the validated scenario's JSON, the name, the overrides, the
variant label) and the code version a hash of every file that can change a result (the
package's Python and C sources and its compiled extension, the controllers, the models, the
built-in scenarios) with the versions of Python, NumPy and MuJoCo. The first worker to ask for
a run takes the entry's file lock (``fcntl.flock``) and computes it; the others wait on the
lock and read what it wrote.

A folder serves one pytest run: the controller (``start_run``, from conftest's
``pytest_configure``) makes it, holds a lock on its ``.alive`` file while the run lasts, and
hands its name to the xdist workers in ``LFMUJOCO_RUN_CACHE_RUN``, and deletes it when the
run ends (``end_run``); it also deletes every folder whose run is over (its ``.alive`` not
locked: a run that was killed), of this version or another. So a run's results
are never read by a later pytest run, and a timing of the suite is never helped by an
earlier one.

The cache lives in ``.pytest_cache/lfmujoco-runs`` (git-ignored), or where the environment
variable ``LFMUJOCO_RUN_CACHE`` says; ``LFMUJOCO_RUN_CACHE=off`` computes every run afresh.
"""

import fcntl
import functools
import hashlib
import json
import os
import pickle
import shutil
import sys
import uuid
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
ENV = "LFMUJOCO_RUN_CACHE"
RUN_ENV = "LFMUJOCO_RUN_CACHE_RUN"
#: (folder, glob) of every file a run's result can depend on
SOURCES = (("lfmujoco", "**/*.py"), ("lfmujoco", "**/*.c"), ("lfmujoco", "*.so"), ("controllers", "**/*.py"),
           ("models", "**/*"), ("lfmujoco/scenarios", "*.toml"))


@functools.lru_cache(maxsize=None)
def code_version(root: Path = ROOT) -> str:
    """A hash of the files in ``SOURCES`` under ``root`` (their paths and their bytes) and of
    the versions of Python, NumPy and MuJoCo."""
    h = hashlib.sha256(_versions().encode())
    for folder, pattern in SOURCES:
        for path in sorted((root / folder).glob(pattern)):
            if not path.is_file() or "__pycache__" in path.parts or path.suffix == ".pyc":
                continue
            h.update(path.relative_to(root).as_posix().encode() + b"\0")
            h.update(hashlib.sha256(path.read_bytes()).digest())
    return h.hexdigest()[:24]


def run_key(scenario_json: str, name: str, overrides: dict, variant: str | None) -> str:
    """The key of one run: a hash of the validated scenario's JSON dump, the name it was
    loaded by, the overrides given and the variant's label."""
    what = json.dumps({"scenario": json.loads(scenario_json), "name": name, "overrides": overrides,
                       "variant": variant}, sort_keys=True, default=repr)
    return hashlib.sha256(what.encode()).hexdigest()[:32]


def cache_root() -> Path | None:
    """The cache's folder, or None when ``LFMUJOCO_RUN_CACHE=off``."""
    where = os.environ.get(ENV, "")
    if where.lower() in ("off", "0", "no"):
        return None
    return Path(where) if where else ROOT / ".pytest_cache" / "lfmujoco-runs"


def _versions() -> str:
    import mujoco  # noqa: PLC0415 - read only for the version, after conftest set MUJOCO_GL
    import numpy

    return f"python {sys.version}; numpy {numpy.__version__}; mujoco {mujoco.__version__}"


_ALIVE = {}  # folder -> the open .alive file of each run this process started: its lock lasts until end_run


def start_run(root: Path | None = None) -> Path | None:
    """Make this pytest run's folder under ``root`` (default ``cache_root()``), lock it alive,
    name it in ``LFMUJOCO_RUN_CACHE_RUN`` for the workers, and delete the folders of runs that
    are over. None when the cache is off."""
    root = cache_root() if root is None else root
    if root is None:
        return None
    folder = root / f"{code_version()}-{uuid.uuid4().hex[:12]}"
    folder.mkdir(parents=True)
    alive = open(folder / ".alive", "a+b")  # noqa: SIM115 - held open for the whole run
    fcntl.flock(alive, fcntl.LOCK_SH)
    _ALIVE[folder] = alive
    os.environ[RUN_ENV] = folder.name
    prune(root)
    return folder


def end_run(folder: Path | None = None) -> None:
    """Delete the folder of a run this process started (``folder``; default: every one), from
    conftest's ``pytest_unconfigure``: a run's results are not kept after it."""
    for started in [folder] if folder is not None else list(_ALIVE):
        alive = _ALIVE.pop(started)
        shutil.rmtree(started, ignore_errors=True)
        alive.close()


def prune(root: Path) -> list[str]:
    """Delete every folder under ``root`` whose run is over (no process holds its ``.alive``);
    the names deleted."""
    gone = []
    for folder in sorted(p for p in root.iterdir() if p.is_dir()):
        try:
            with open(folder / ".alive", "a+b") as alive:
                fcntl.flock(alive, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            continue  # a run still going
        except OSError:
            pass  # no .alive to open: not a run's folder as this version makes them
        shutil.rmtree(folder, ignore_errors=True)
        gone.append(folder.name)
    return gone


def run_dir() -> Path | None:
    """This pytest run's folder: the one the controller named, or, in a process started
    without one, a run of its own. None when the cache is off."""
    return _run_dir(cache_root(), os.environ.get(RUN_ENV))


@functools.lru_cache(maxsize=None)
def _run_dir(root: Path | None, name: str | None) -> Path | None:
    if root is None:
        return None
    if not name or name.split("-")[0] != code_version():
        return start_run(root)
    (root / name).mkdir(parents=True, exist_ok=True)
    return root / name


def cached(key: str, compute, directory: Path | None = None):
    """The value stored under ``key`` in ``directory``, or ``compute()``'s, stored there.

    One process computes while the others wait on the entry's lock. What is returned is
    always the stored copy as read back (the same object for the worker that computed it
    and for those that read it); an entry that does not unpickle (torn, or of a changed
    class) is computed again, and a value that does not pickle is returned as computed.
    """
    directory = run_dir() if directory is None else directory
    if directory is None:
        return compute()
    directory.mkdir(parents=True, exist_ok=True)
    path = directory / f"{key}.pkl"
    with open(directory / f"{key}.lock", "a+b") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # released when the file closes
        if path.exists():
            try:
                return _load(path)
            except Exception:  # noqa: BLE001 - any unreadable entry is recomputed
                path.unlink(missing_ok=True)
        value = compute()
        tmp = path.with_name(f"{path.name}.{os.getpid()}.tmp")
        try:
            with open(tmp, "wb") as f:
                pickle.dump(value, f, protocol=pickle.HIGHEST_PROTOCOL)
            os.replace(tmp, path)  # a reader never sees half a file
            return _load(path)
        except (pickle.PicklingError, TypeError, AttributeError, OSError):
            tmp.unlink(missing_ok=True)  # it does not pickle, or the folder went: the value as computed
            return value


def _load(path: Path):
    with open(path, "rb") as f:
        return pickle.load(f)
