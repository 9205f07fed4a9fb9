"""The disk cache of generated model modules: keys, trust, locking, atomic writes, checksums, loading.

A robot's module lives in :func:`cache_dir` (``$MR_GYM_CACHE``, else ``$XDG_CACHE_HOME/mr-gym``, else
``~/.cache/mr-gym``) under a name keyed by a hash of the robot (:meth:`~mr_gym.symbolic.robots.Robot.key`)
and of the generator's own source (:func:`generator_hash`), so editing the compiler or the derivation
rebuilds every model. The parametric module, whose kernels take the inertial parameters as an argument, is
keyed by the kinematic chain alone (:func:`kinematic_key`), so robots that differ only in their inertias,
damping, limits or names share it. It is written atomically (a temporary file, then ``os.replace``) with a first line
holding the SHA-256 of the rest, under an exclusive file lock: processes compiling the same robot at once
derive it once, the others wait and load. A file whose checksum does not match (a crash mid-write) is
rebuilt. numba keeps its own machine-code cache of each kernel in ``__pycache__`` beside the module; a
manifest of their checksums, rewritten after each compile, lets a damaged file be found and removed before
numba reads it.

What is trusted (as ssh's ``StrictModes``): a generated module is imported, and numba's files beside it
read, only from a folder that is owned by this user or by root and writable by no one else, whose every
parent folder is owned by this user or root and writable by no one else (or sticky, as ``/tmp``), and
whose ``__pycache__`` is the same; each file must be a regular file (never a symbolic link, opened with
``O_NOFOLLOW``) owned by this user or root and writable by no one else. The checksums catch damage; the
ownership and modes keep out other users' code. A folder that fails is not used: one warning names why,
and a private cache is used instead (:func:`private_cache_dir`: created with mode 0700, a fresh random name
if the usual one is not this user's). Everything this module writes is writable by its owner only. A valid
warm cache is loaded without taking the lock or writing anything, so a read-only cache (shared by a lab,
owned by root, baked into an image) works. The lock file is this user's own (mode 0600); a lock held long
says which file and what to do, and gives up after ``$MR_GYM_LOCK_TIMEOUT`` seconds (default 1800).
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import functools
import hashlib
import importlib.util
import json
import os
import stat
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from .generate import CHAIN_PARTS, free_parameters, kinematic_chain

__all__ = [
    "DISK_FULL",
    "NO_SPACE",
    "cache_dir",
    "cache_problem",
    "checked_source",
    "clear_numba_cache",
    "damaged_numba_files",
    "generator_hash",
    "import_generated",
    "in_memory",
    "kinematic_key",
    "locked",
    "make_dirs",
    "module_name",
    "module_path",
    "os_reason",
    "private_cache_dir",
    "read_trusted",
    "record_numba_cache",
    "untrusted_dir",
    "writable_dir",
    "write_atomic",
    "write_error",
]

_SYMBOLIC = Path(__file__).resolve().parents[1]
#: the sources whose text determines the generated code
_GENERATOR_SOURCES = (
    "compiler/generate.py",
    "compiler/printer.py",
    "compiler/template.py",
    "compiler/template_parametric.py",
    "compiler/template_derivatives.py",
    "parameters.py",
    "dynamics.py",
    "kinematics.py",
    "rigid_motions.py",
    "_backend.py",
    "robots/model.py",
    "jit/linalg.py",
    "jit/angles.py",
)


#: the generator's sources as this process imported them (read on import, as the templates are: a source edited
#: while a process runs does not give that process's modules the new name)
_SOURCES = hashlib.sha256(b"".join((_SYMBOLIC / name).read_bytes() for name in _GENERATOR_SOURCES)).hexdigest()


@functools.cache
def generator_hash() -> str:
    """A hash of the generator's sources (:data:`_SOURCES`) and of the numba, SymEngine and Python versions."""
    import numba
    import symengine

    h = hashlib.sha256(_SOURCES.encode())
    h.update(f"numba {numba.__version__} symengine {symengine.__version__} py {sys.version_info[:2]}".encode())
    return h.hexdigest()[:12]


def cache_dir() -> Path:
    """Where generated models live: ``$MR_GYM_CACHE``, ``$XDG_CACHE_HOME/mr-gym`` or ``~/.cache/mr-gym``."""
    if os.environ.get("MR_GYM_CACHE"):
        return Path(os.environ["MR_GYM_CACHE"])
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "mr-gym"


def kinematic_key(robot) -> str:
    """A hash of what a parametric model's equations depend on, its
    :func:`~mr_gym.symbolic.compiler.generate.kinematic_chain`: the joint count, ``Slist``, ``M``, ``Mlist`` (the
    link frames, at the nominal centres of mass) and ``gravity``, rounded to 12 decimals; not the inertias
    (``Glist``), damping, limits or names."""
    chain = kinematic_chain(robot)
    h = hashlib.sha256(f"chain of {chain.n} joints".encode())
    for a in (chain.Slist, chain.M, chain.Mlist, chain.gravity):
        h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()[:16]


def module_path(robot, directory: Path | None = None, part: str = "core", free=None) -> Path:
    """The path of one part of the generated model of ``robot`` in ``directory`` (default :func:`cache_dir`):
    the parametric part and the regressor under :func:`kinematic_key` (no robot name), the others under the
    robot's name and key. A parametric part that reads only the parameters ``free``
    (:func:`~mr_gym.symbolic.compiler.generate.free_parameters`) is named by them too."""
    directory = Path(directory or cache_dir())
    free = free_parameters(robot.n, free)
    if part in CHAIN_PARTS:
        suffix = "" if part == "parametric" else f"_{part}"
        if not free.all():
            suffix = "_free" + hashlib.sha256(np.packbits(free).tobytes()).hexdigest()[:12]
        return directory / f"mr_model_parametric_n{robot.n}_{kinematic_key(robot)}_{generator_hash()}{suffix}.py"
    suffix = "" if part == "core" else f"_{part}"
    return directory / f"mr_model_{robot.name}_{robot.key()}_{generator_hash()}{suffix}.py"


def _owners() -> tuple[int, int]:
    return (os.getuid(), 0)


def _mode_problem(path, st, what: str) -> str | None:
    if st.st_uid not in _owners():
        return f"{what} {path} is owned by uid {st.st_uid}, not by this user ({os.getuid()}) or root"
    if st.st_mode & 0o022:
        return f"{what} {path} is writable by {'others' if st.st_mode & 0o002 else 'its group'} (mode {st.st_mode & 0o7777:o})"
    return None


def untrusted_dir(directory: Path) -> str | None:
    """Why the folder ``directory`` may not hold code we run, or ``None`` (see the module docstring): it and
    each folder above it (symbolic links resolved; a link on the way must be this user's or root's) owned by
    this user or root and writable by no one else; a folder above may be world-writable if sticky (``/tmp``)."""
    given = Path(os.path.abspath(directory))
    try:
        st = os.lstat(given)
        if stat.S_ISLNK(st.st_mode) and st.st_uid not in _owners():
            return f"{given} is a symbolic link owned by uid {st.st_uid}"
        real = Path(os.path.realpath(given))
        st = os.stat(real)
    except OSError as e:
        return f"{given}: {e.strerror or e}"
    if not stat.S_ISDIR(st.st_mode):
        return f"{given} is not a folder"
    problem = _mode_problem(real, st, "folder")
    if problem is not None:
        return problem
    for parent in real.parents:
        st = os.stat(parent)
        if st.st_uid not in _owners():
            return f"the folder above it, {parent}, is owned by uid {st.st_uid}"
        if st.st_mode & 0o022 and not st.st_mode & stat.S_ISVTX:
            return f"the folder above it, {parent}, is writable by others and not sticky (mode {st.st_mode & 0o7777:o})"
    return None


def read_trusted(path: Path) -> bytes | None:
    """The bytes of ``path`` if it is a file we may trust: a regular file (opened without following a symbolic
    link, checked on the open descriptor) owned by this user or root and writable by no one else; else ``None``."""
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW | os.O_CLOEXEC)
    except OSError:
        return None
    with os.fdopen(fd, "rb") as fh:
        st = os.fstat(fh.fileno())
        if not stat.S_ISREG(st.st_mode) or _mode_problem(path, st, "file") is not None:
            return None
        return fh.read()


def _lock_timeout() -> float:
    try:
        return float(os.environ.get("MR_GYM_LOCK_TIMEOUT", 1800))
    except ValueError:
        return 1800.0


@contextlib.contextmanager
def locked(path: Path, notice: float = 10.0):
    """An exclusive ``flock`` on ``path`` for the duration of the block: a file of this user's own (created
    with mode 0600, never through a symbolic link, which is removed). A lock still held after ``notice``
    seconds says so on stderr, naming the file; after ``$MR_GYM_LOCK_TIMEOUT`` seconds it gives up
    (``TimeoutError``)."""
    flags = os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW | os.O_CLOEXEC
    try:
        fd = os.open(path, flags, 0o600)
    except OSError as e:
        if e.errno != errno.ELOOP:
            raise
        os.unlink(path)  # a symbolic link where our lock belongs: never followed
        fd = os.open(path, flags, 0o600)
    with os.fdopen(fd, "r+") as fh:
        problem = _mode_problem(path, os.fstat(fd), "lock file")
        if problem is not None:
            raise PermissionError(f"mr-gym: {problem}; remove it")
        t0, said, timeout = time.monotonic(), False, _lock_timeout()
        notice = min(notice, timeout / 2)
        while True:
            try:
                fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
                break
            except BlockingIOError:
                waited = time.monotonic() - t0
                if waited > timeout:
                    raise TimeoutError(
                        f"mr-gym: gave up after {waited:.0f} s waiting for the lock {path}; another process holds "
                        "it (a compile of the same model). If none is running, delete the file, or set "
                        "MR_GYM_CACHE to another folder"
                    ) from None
                if waited > notice and not said:
                    said = True
                    print(
                        f"[mr-gym compile] waiting for the lock {path}: another process is compiling this model "
                        f"(it gives up after {timeout:.0f} s; if no such process runs, delete the file)",
                        file=sys.stderr,
                        flush=True,
                    )
                time.sleep(0.05)
        try:
            yield
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)


def checked_source(path: Path) -> str | None:
    """The cached module's whole text (its checksum line included) if it is a file we may trust
    (:func:`read_trusted`) and its checksum line matches the rest, else None."""
    data = read_trusted(path)
    try:
        text = data.decode() if data is not None else None
    except UnicodeDecodeError:
        return None
    if text is None:
        return None
    head, _, body = text.partition("\n")
    if head != f"# sha256: {hashlib.sha256(body.encode()).hexdigest()}":
        return None
    return text


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


#: the mode of what the cache writes: readable as the umask allows (a lab's shared cache is read by others),
#: writable by its owner only, whatever the umask
FILE_MODE, DIR_MODE = 0o644, 0o755


def write_atomic(path: Path, text: str, checksum: bool = True) -> None:
    """Write ``text`` to ``path`` (behind its checksum line), atomically: a fresh temporary file beside it
    (``mkstemp``), then ``os.replace`` (which replaces a symbolic link itself, never its target); mode
    :data:`FILE_MODE` within the umask."""
    if checksum:
        text = f"# sha256: {hashlib.sha256(text.encode()).hexdigest()}\n{text}"
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.stem, suffix=".tmp")
    try:
        with os.fdopen(fd, "w") as fh:
            fh.write(text)
            os.fchmod(fh.fileno(), FILE_MODE & ~_umask())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def make_dirs(directory: Path) -> None:
    """``directory`` and the folders above it that are missing, each with mode :data:`DIR_MODE` within the
    umask (never writable by others, whatever the umask)."""
    missing = []
    d = Path(os.path.abspath(directory))
    while not os.path.lexists(d):
        missing.append(d)
        d = d.parent
    for d in reversed(missing):
        with contextlib.suppress(FileExistsError):
            os.mkdir(d, DIR_MODE & ~_umask())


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
    data = read_trusted(_manifest(path))
    try:
        sums = json.loads(data) if data is not None else {}
    except ValueError:
        return {}
    return sums if isinstance(sums, dict) else {}


def record_numba_cache(path: Path) -> None:
    """Record the SHA-256 sum of each of numba's cache files of the module as it is now, after kernels were
    compiled in this process, under the module's lock. numba writes each file whole (a temporary file, then a
    rename) and rewrites an index when it adds a kernel's overload, so the sums are taken afresh each time,
    the last writer's; temporary files are never recorded. A read-only cache records nothing."""
    try:
        with locked(path.with_name(path.name + ".lock")):
            sums = {}
            for f in _numba_files(path):
                st = os.lstat(f)
                if stat.S_ISREG(st.st_mode) and st.st_uid == os.getuid() and st.st_mode & 0o022:
                    os.chmod(f, st.st_mode & 0o755)  # numba wrote it as the umask allows: ours alone to write
                data = read_trusted(f)
                if data is not None:
                    sums[f.name] = hashlib.sha256(data).hexdigest()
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
        data = read_trusted(f)  # a link, another user's file or one others may write is never vouched for
        if data is None or sums.get(f.name) != hashlib.sha256(data).hexdigest():
            bad.append(f)
    return bad


def write_error(directory: Path) -> OSError | None:
    """``None`` if ``directory`` exists (or can be made) and this process can write a file there (64 KiB, so a
    full disk says so here), else the error."""
    try:
        make_dirs(directory)
        with tempfile.TemporaryFile(dir=directory) as fh:
            fh.write(b"\0" * 65536)
            fh.flush()
            os.fsync(fh.fileno())
    except OSError as e:
        return e
    return None


def os_reason(error: OSError) -> str:
    """An ``OSError`` as a reason in a message: ``"OSError: No space left on device"``."""
    return f"{type(error).__name__}: {error.strerror or error}"


def writable_dir(directory: Path) -> str | None:
    """``None`` if this process can write a file in ``directory`` (:func:`write_error`), else the reason."""
    error = write_error(directory)
    return None if error is None else os_reason(error)


def cache_problem(directory: Path) -> str | None:
    """Why the cache folder ``directory`` may not be used for code we run (:func:`untrusted_dir`, for it and its
    ``__pycache__``), or ``None``; a folder that does not exist yet has no problem (it is made ours)."""
    if not os.path.lexists(directory):
        return None
    problem = untrusted_dir(directory)
    pycache = Path(directory) / "__pycache__"
    if problem is None and os.path.islink(pycache):  # numba would follow it
        problem = f"{pycache} is a symbolic link"
    elif problem is None and os.path.lexists(pycache):
        problem = untrusted_dir(pycache)
    return problem


def private_cache_dir() -> Path:
    """A cache of this user's own, where the configured one cannot be used: ``$TMPDIR/mr-gym-cache-<uid>``
    (created with mode 0700) if it is this user's and trusted (:func:`untrusted_dir`), else, when another user
    made that name first, a fresh folder of a random name (``mkdtemp``, mode 0700)."""
    usual = Path(tempfile.gettempdir()) / f"mr-gym-cache-{os.getuid()}"
    with contextlib.suppress(FileExistsError):
        os.mkdir(usual, 0o700)
    if cache_problem(usual) is None:
        return usual
    return Path(tempfile.mkdtemp(prefix=f"mr-gym-cache-{os.getuid()}-"))


def module_name(path: Path) -> str:
    """The name the generated module at ``path`` is imported under (the same in every cache folder)."""
    return f"mr_gym_generated_{path.stem}"


#: the errors of a disk without room (full, over quota): nothing more can be written beside a module there either
NO_SPACE = (errno.ENOSPC, errno.EDQUOT)
#: the errors of a disk that cannot take more (full, over quota, read-only)
DISK_FULL = (*NO_SPACE, errno.EROFS)


def in_memory(text: str) -> str:
    """A generated module's text with numba's disk cache turned off (``cache=True`` -> ``cache=False`` in its
    decorators): the module compiles in memory, for a process with no disk to write to."""
    return text.replace("cache=True", "cache=False")


def import_generated(path: Path, text: str | None = None):
    """Import the generated module at ``path`` under a name of its own (numba's cache re-imports it by name),
    executing the very text :func:`checked_source` read and checked (never the file read a second time): read
    here, or given as ``text`` by a caller that read it (or that keeps the module in memory: :func:`in_memory`)."""
    text = checked_source(path) if text is None else text
    if text is None:
        raise ImportError(f"mr-gym: {path} is not a module this cache wrote (a missing, damaged or untrusted file)")
    name = module_name(path)
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod  # before executing: numba's cache re-imports the module by name
    try:
        exec(compile(text, str(path), "exec"), mod.__dict__)
    except BaseException:
        del sys.modules[name]
        raise
    return mod
