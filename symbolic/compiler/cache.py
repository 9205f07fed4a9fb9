"""The disk cache of generated model modules: keys, locking, atomic writes, checksums, loading.

A robot's module lives in :func:`cache_dir` (``$MR_GYM_CACHE``, else
``$XDG_CACHE_HOME/mr-gym``, else ``~/.cache/mr-gym``) under a name keyed by a
hash of the robot (:meth:`~mr_gym.symbolic.robots.Robot.key`) and of the
generator's own source (:func:`generator_hash`), so editing the compiler or the
derivation rebuilds every model. It is written atomically (a temporary file,
then ``os.replace``) with a first line holding the SHA-256 of the rest, under
an exclusive file lock: processes compiling the same robot at once derive it
once, the others wait and load. A file whose checksum does not match (a crash
mid-write, a full disk) is rebuilt. numba keeps its own machine-code cache of
each kernel in ``__pycache__`` beside the module.
"""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import importlib.util
import os
import sys
import tempfile
from pathlib import Path

__all__ = [
    "cache_dir",
    "checked_source",
    "clear_numba_cache",
    "generator_hash",
    "import_generated",
    "locked",
    "module_path",
    "write_atomic",
]

_SYMBOLIC = Path(__file__).resolve().parents[1]
#: the sources whose text determines the generated code
_GENERATOR_SOURCES = (
    "compiler/generate.py",
    "compiler/printer.py",
    "compiler/template.py",
    "dynamics.py",
    "kinematics.py",
    "rigid_motions.py",
    "_backend.py",
    "robots.py",
)


def generator_hash() -> str:
    """A hash of the generator's sources and of the numba, SymEngine and Python versions."""
    import numba
    import symengine

    h = hashlib.sha256()
    for name in _GENERATOR_SOURCES:
        h.update((_SYMBOLIC / name).read_bytes())
    h.update(f"numba {numba.__version__} symengine {symengine.__version__} py {sys.version_info[:2]}".encode())
    return h.hexdigest()[:12]


def cache_dir() -> Path:
    """Where generated models live: ``$MR_GYM_CACHE``, ``$XDG_CACHE_HOME/mr-gym`` or ``~/.cache/mr-gym``."""
    if os.environ.get("MR_GYM_CACHE"):
        return Path(os.environ["MR_GYM_CACHE"])
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "mr-gym"


def module_path(robot, directory: Path | None = None) -> Path:
    """The path of the generated module of ``robot`` in ``directory`` (default :func:`cache_dir`)."""
    return Path(directory or cache_dir()) / f"mr_model_{robot.name}_{robot.key()}_{generator_hash()}.py"


@contextlib.contextmanager
def locked(path: Path):
    """An exclusive ``flock`` on ``path`` (created if missing) for the duration of the block."""
    with open(path, "a+") as fh:
        fcntl.flock(fh, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)


def checked_source(path: Path) -> str | None:
    """The cached source if it exists and its checksum line matches, else None."""
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError):
        return None
    head, _, body = text.partition("\n")
    if head != f"# sha256: {hashlib.sha256(body.encode()).hexdigest()}":
        return None
    return body


def write_atomic(path: Path, body: str) -> None:
    """Write ``body`` to ``path`` behind its checksum line, atomically."""
    text = f"# sha256: {hashlib.sha256(body.encode()).hexdigest()}\n{body}"
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.stem, suffix=".tmp")
    with os.fdopen(fd, "w") as fh:
        fh.write(text)
    os.replace(tmp, path)


def clear_numba_cache(path: Path) -> None:
    """Remove numba's cached machine code of the module at ``path``."""
    for f in (path.parent / "__pycache__").glob(f"{path.stem}.*"):
        with contextlib.suppress(OSError):
            f.unlink()


def import_generated(path: Path):
    """Import the generated module at ``path`` under a name of its own (numba's cache re-imports it by name)."""
    name = f"mr_gym_generated_{path.stem}"
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod  # before executing: numba's cache re-imports the module by name
    try:
        spec.loader.exec_module(mod)
    except BaseException:
        del sys.modules[name]
        raise
    return mod
