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
each kernel in ``__pycache__`` beside the module, written the first time the
kernel is used; a manifest of their checksums, extended after each such compile,
lets a damaged file be found and removed before numba reads it. A valid warm cache is loaded without taking the lock or
writing anything, so a read-only cache (shared by a lab, baked into an image)
works; one that cannot be used at all gives one warning and a private cache.
"""

from __future__ import annotations

import contextlib
import fcntl
import functools
import hashlib
import importlib.util
import json
import os
import sys
import tempfile
from pathlib import Path

__all__ = [
    "cache_dir",
    "checked_source",
    "clear_numba_cache",
    "damaged_numba_files",
    "generator_hash",
    "import_generated",
    "locked",
    "module_name",
    "module_path",
    "private_cache_dir",
    "record_numba_cache",
    "writable_dir",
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
    "robots/model.py",
    "jit/linalg.py",
    "jit/angles.py",
)


@functools.cache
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


def module_path(robot, directory: Path | None = None, part: str = "core") -> Path:
    """The path of one part of the generated model of ``robot`` in ``directory`` (default :func:`cache_dir`)."""
    suffix = "" if part == "core" else f"_{part}"
    return Path(directory or cache_dir()) / f"mr_model_{robot.name}_{robot.key()}_{generator_hash()}{suffix}.py"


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


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def write_atomic(path: Path, text: str, checksum: bool = True) -> None:
    """Write ``text`` to ``path`` (behind its checksum line), atomically, readable as the umask allows
    (a cache shared by a lab or baked into an image is read by other users)."""
    if checksum:
        text = f"# sha256: {hashlib.sha256(text.encode()).hexdigest()}\n{text}"
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.stem, suffix=".tmp")
    with os.fdopen(fd, "w") as fh:
        fh.write(text)
    os.chmod(tmp, 0o666 & ~_umask())
    os.replace(tmp, path)


def _numba_files(path: Path) -> list[Path]:
    """numba's cache files of the module at ``path`` (not its temporary ``*.tmp.<pid>`` files mid-write)."""
    return sorted(f for f in (path.parent / "__pycache__").glob(f"{path.stem}.*") if ".tmp" not in f.name)


def _manifest(path: Path) -> Path:
    return path.with_name(path.stem + ".numba.json")


def clear_numba_cache(path: Path) -> None:
    """Remove numba's cached machine code of the module at ``path`` (and its manifest)."""
    for f in [*_numba_files(path), _manifest(path)]:
        with contextlib.suppress(OSError):
            f.unlink()


def _sums(path: Path) -> dict:
    try:
        return json.loads(_manifest(path).read_text())
    except (OSError, ValueError):
        return {}


def record_numba_cache(path: Path) -> None:
    """Record the SHA-256 sum of each of numba's cache files of the module as it is now, after kernels were
    compiled in this process, under the module's lock. numba writes each file whole (a temporary file, then a
    rename) and rewrites an index when it adds a kernel's overload, so the sums are taken afresh each time,
    the last writer's; temporary files are never recorded. A read-only cache records nothing."""
    try:
        with locked(path.with_name(path.name + ".lock")):
            sums = {f.name: hashlib.sha256(f.read_bytes()).hexdigest() for f in _numba_files(path)}
            write_atomic(_manifest(path), json.dumps(sums, indent=0), checksum=False)
    except OSError:
        pass


def damaged_numba_files(path: Path) -> list[Path]:
    """numba's cache files of the module that its manifest does not vouch for: changed since they were
    recorded, or never recorded (a crash between numba's write and the record, or damage).

    numba reads its cache without checking it, and a damaged file can abort the whole process
    (``LLVM ERROR``), so these are removed before the module is imported (numba then compiles
    those kernels afresh). With ``NUMBA_CACHE_DIR`` set numba keeps its cache elsewhere, and no
    file is checked.
    """
    if os.environ.get("NUMBA_CACHE_DIR"):
        return []
    sums = _sums(path)
    bad = []
    for f in _numba_files(path):
        try:
            if sums.get(f.name) != hashlib.sha256(f.read_bytes()).hexdigest():
                bad.append(f)
        except OSError:
            bad.append(f)
    return bad


def writable_dir(directory: Path) -> str | None:
    """``None`` if ``directory`` exists (or can be made) and this process can write there, else the reason."""
    try:
        directory.mkdir(parents=True, exist_ok=True)
        tempfile.TemporaryFile(dir=directory).close()
    except OSError as e:
        return f"{type(e).__name__}: {e.strerror or e}"
    return None


def private_cache_dir() -> Path:
    """A cache of this user's own, where the configured one cannot be used."""
    return Path(tempfile.gettempdir()) / f"mr-gym-cache-{os.getuid()}"


def module_name(path: Path) -> str:
    """The name the generated module at ``path`` is imported under (the same in every cache folder)."""
    return f"mr_gym_generated_{path.stem}"


def import_generated(path: Path):
    """Import the generated module at ``path`` under a name of its own (numba's cache re-imports it by name)."""
    name = module_name(path)
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod  # before executing: numba's cache re-imports the module by name
    try:
        spec.loader.exec_module(mod)
    except BaseException:
        del sys.modules[name]
        raise
    return mod
