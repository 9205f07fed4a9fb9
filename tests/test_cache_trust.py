"""The model cache runs only code its owner wrote: each attack of a second user on the cache is refused.

The tests run as root (CI does) and play the other user, ``nobody`` (uid 65534): its files are files root wrote
and handed over with ``chown``, its process a shell started as that user. The victim is a fresh process of ours
(root) compiling a robot with ``MR_GYM_CACHE`` pointing at the cache under attack; every planted module carries a
payload that would write a marker file, and a refused attack is one whose marker never appears.
"""

from __future__ import annotations

import hashlib
import json
import os
import pickle
import stat
import subprocess
import sys
from pathlib import Path

import pytest

from mr_gym.symbolic import robots
from mr_gym.symbolic.compiler import module_path
from mr_gym.symbolic.compiler.cache import untrusted_dir

pytestmark = pytest.mark.skipif(os.getuid() != 0, reason="playing a second user needs root (chown, setuid)")

NOBODY = 65534
VICTIM = """
import sys
from mr_gym.symbolic import compile_model, robots
m = compile_model(robots.planar_2r(), progress=False)
m.forward_dynamics([0.1, 0.2], [0.0, 0.0], [0.0, 0.0])
print(m.source_path)
"""


def _victim(cache, tmpdir, **env):
    environ = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "NUMBA_CACHE_DIR")}
    environ.update(MR_GYM_CACHE=str(cache), TMPDIR=str(tmpdir), **env)
    out = subprocess.run([sys.executable, "-c", VICTIM], env=environ, cwd=tmpdir, capture_output=True, text=True,
                         timeout=600)  # fmt: skip
    assert out.returncode == 0, out.stderr
    return Path(out.stdout.strip().splitlines()[-1]), out.stderr


def _give_away(*paths):
    for p in paths:
        os.chown(p, NOBODY, NOBODY, follow_symlinks=False)


def _payload_module(path: Path, marker: Path):
    """A module with a valid checksum line whose import writes ``marker``: what an attacker would plant."""
    body = f"open({str(marker)!r}, 'w').write('pwned')\nSIGNATURES = {{}}\n"
    path.write_text(f"# sha256: {hashlib.sha256(body.encode()).hexdigest()}\n{body}")


@pytest.fixture
def world(tmp_path):
    """A sticky, world-writable temporary folder (as /tmp) and the marker no attack may write."""
    tmpdir = tmp_path / "tmp"
    tmpdir.mkdir()
    tmpdir.chmod(0o1777)
    return tmp_path, tmpdir, tmp_path / "PWNED"


def _module_name(cache):
    return module_path(robots.planar_2r(), Path(cache)).name


def test_a_shared_world_writable_folder_is_refused_and_its_planted_module_never_runs(world):
    """(a) Another user rewrites a generated module in a folder everyone may write, checksum and all."""
    tmp_path, tmpdir, marker = world
    shared = tmp_path / "shared"
    shared.mkdir()
    shared.chmod(0o1777)  # sticky or not: others may create files in it
    planted = shared / _module_name(shared)
    _payload_module(planted, marker)
    _give_away(planted)
    source, err = _victim(shared, tmpdir)
    assert not marker.exists()
    assert "cannot be used" in err and "writable by others" in err
    assert source.parent != shared and source.parent.name.startswith(f"mr-gym-cache-{os.getuid()}")


def test_a_swapped_numba_index_with_a_rewritten_manifest_is_never_read(world):
    """(b) A warm cache whose numba index (a pickle) another user replaced, and whose manifest it rewrote to match:
    in a folder others may write, or in a trusted folder with a file of theirs, the pickle is never loaded."""
    tmp_path, tmpdir, marker = world
    cache = tmp_path / "cache"
    source, _ = _victim(cache, tmpdir)  # warm: the module and numba's files, ours
    index = sorted((cache / "__pycache__").glob(f"{source.stem}.*.nbi"))[0]

    class Payload:
        def __reduce__(self):
            return (open, (str(marker), "w"))

    def swap():
        index.write_bytes(pickle.dumps(Payload()))
        manifest = source.with_name(source.stem + ".numba.json")
        sums = json.loads(manifest.read_text())
        sums[index.name] = hashlib.sha256(index.read_bytes()).hexdigest()
        manifest.write_text(json.dumps(sums))
        _give_away(index, manifest)

    swap()
    cache.chmod(0o777)
    _, err = _victim(cache, tmpdir)
    assert not marker.exists() and "cannot be used" in err
    cache.chmod(0o755)  # the folder is ours again, but the swapped files are another user's: never vouched for
    os.chown(cache, 0, 0)
    again, err = _victim(cache, tmpdir)
    assert not marker.exists() and again == source and "cannot be used" not in err
    assert index.stat().st_uid == os.getuid()  # the foreign index was removed and numba wrote its own


def test_a_private_fallback_made_first_by_another_user_is_not_used(world):
    """(c) The usual private name ``$TMPDIR/mr-gym-cache-<uid>`` made first by another user (with a module in it):
    a fresh folder of a random name, ours, mode 0700, is used instead."""
    tmp_path, tmpdir, marker = world
    usual = tmpdir / f"mr-gym-cache-{os.getuid()}"
    usual.mkdir()
    usual.chmod(0o777)
    planted = usual / _module_name(usual)
    _payload_module(planted, marker)
    _give_away(usual, planted)
    blocked = tmp_path / "a_file"
    blocked.write_text("the configured cache is a file: the fallback is needed")
    source, _err = _victim(blocked, tmpdir)
    assert not marker.exists()
    assert source.parent != usual and source.parent.name.startswith(f"mr-gym-cache-{os.getuid()}-")
    st = source.parent.stat()
    assert st.st_uid == os.getuid() and stat.S_IMODE(st.st_mode) == 0o700


def test_a_cache_folder_owned_by_another_user_warns_and_is_not_used(world):
    """(d) A folder of another user's, writable by it alone: one warning, a private cache."""
    tmp_path, tmpdir, marker = world
    theirs = tmp_path / "theirs"
    theirs.mkdir()
    planted = theirs / _module_name(theirs)
    _payload_module(planted, marker)
    _give_away(theirs, planted)
    source, err = _victim(theirs, tmpdir)
    assert not marker.exists()
    assert err.count("cannot be used") == 1 and f"owned by uid {NOBODY}" in err
    assert source.parent != theirs


def test_symbolic_links_in_the_cache_are_never_followed(world):
    """(e) The module, the lock and ``__pycache__`` as symbolic links: never followed (a link is not our module,
    the lock is made anew beside it, a linked ``__pycache__`` makes the folder unusable)."""
    tmp_path, tmpdir, marker = world
    cache = tmp_path / "cache"
    cache.mkdir()
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    target = elsewhere / "module.py"
    _payload_module(target, marker)
    name = _module_name(cache)
    (cache / name).symlink_to(target)
    lock_target = elsewhere / "created-through-the-lock"
    (cache / (name + ".lock")).symlink_to(lock_target)
    source, err = _victim(cache, tmpdir)
    assert not marker.exists() and not lock_target.exists()
    assert source == cache / name and not source.is_symlink()
    assert not (cache / (name + ".lock")).is_symlink()
    # a __pycache__ that is a link: the folder is not used
    other = tmp_path / "other"
    other.mkdir()
    (other / "__pycache__").symlink_to(elsewhere)
    source, err = _victim(other, tmpdir)
    assert source.parent != other and "cannot be used" in err and "symbolic link" in err


def test_the_lock_is_ours_alone_and_a_lock_held_long_names_its_file(world):
    """(f) Another user cannot open the lock (mode 0600) to hold it; one of our own processes holding it past
    ``MR_GYM_LOCK_TIMEOUT`` gets a message naming the file and what to do, not a silent stall."""
    tmp_path, tmpdir, _ = world
    cache = tmp_path / "cache"
    _victim(cache, tmpdir)
    lock = next(cache.glob("mr_model_*.py.lock"))
    assert stat.S_IMODE(lock.stat().st_mode) == 0o600
    os.chmod(tmp_path, 0o755)  # the folders on the way are readable, so only the lock's own mode stops them
    opened = subprocess.run(["/bin/sh", "-c", f"exec 3<'{lock}'"], user=NOBODY, group=NOBODY, extra_groups=[],
                            capture_output=True, text=True, timeout=60)  # fmt: skip
    assert opened.returncode != 0 and "Permission denied" in opened.stderr
    holder = subprocess.Popen(
        [sys.executable, "-c", f"import fcntl, time; f = open({str(lock)!r}); fcntl.flock(f, fcntl.LOCK_EX); "
         "print('held', flush=True); time.sleep(60)"],
        stdout=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        assert holder.stdout.readline().strip() == "held"
        for f in cache.glob("mr_model_*.py"):
            f.write_text("# damaged")  # a cold build is needed: it must take the lock
        environ = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
        environ.update(MR_GYM_CACHE=str(cache), TMPDIR=str(tmpdir), MR_GYM_LOCK_TIMEOUT="3")
        out = subprocess.run([sys.executable, "-c", VICTIM], env=environ, capture_output=True, text=True, timeout=120)
    finally:
        holder.kill()
    assert out.returncode != 0
    assert "waiting for the lock" in out.stderr and str(lock) in out.stderr
    assert "TimeoutError" in out.stderr and "delete the file" in out.stderr


def test_what_the_cache_writes_is_writable_by_its_owner_only(world):
    """Under a group-writable umask (002) the cache's files and folders, and numba's, are still the owner's
    alone to write, so the cache trusts itself on the next run."""
    tmp_path, tmpdir, _ = world
    cache = tmp_path / "cache" / "deep"
    environ = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    environ.update(MR_GYM_CACHE=str(cache), TMPDIR=str(tmpdir))
    code = "import os; os.umask(0o002)\n" + VICTIM
    for _ in range(2):
        out = subprocess.run([sys.executable, "-c", code], env=environ, capture_output=True, text=True, timeout=600)
        assert out.returncode == 0 and "cannot be used" not in out.stderr, out.stderr
    for p in [cache, *cache.rglob("*")]:
        assert not p.stat().st_mode & 0o022, (p, oct(p.stat().st_mode))
    assert untrusted_dir(cache) is None


def test_untrusted_dir_walks_the_folders_above(tmp_path):
    """A folder is only as safe as the folders above it: one another user may write (not sticky) spoils it."""
    inner = tmp_path / "open" / "inner"
    inner.mkdir(parents=True)
    assert untrusted_dir(inner) is None
    (tmp_path / "open").chmod(0o777)
    assert "the folder above it" in untrusted_dir(inner)
    (tmp_path / "open").chmod(0o1777)  # sticky, as /tmp: others cannot rename what is ours
    assert untrusted_dir(inner) is None
    os.chown(tmp_path / "open", NOBODY, NOBODY)
    assert f"owned by uid {NOBODY}" in untrusted_dir(inner)
