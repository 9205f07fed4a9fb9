"""The house rules: install names that cannot clash, ids that work in any process, one direction of imports,
no module reading another's private names, README figures that are the benchmark's own."""

from __future__ import annotations

import ast
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = {"symbolic": ROOT / "symbolic", "envs": ROOT / "envs", "mr_gym": ROOT / "mr_gym"}


def _python(code, cwd, **env):
    """A fresh interpreter of the project's venv, in ``cwd`` (outside the repository), that never imported us."""
    environ = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    environ.update(env)
    return subprocess.run(
        [sys.executable, "-c", code], cwd=cwd, capture_output=True, text=True, env=environ, timeout=600
    )


def test_a_users_own_envs_package_does_not_shadow_ours(tmp_path):
    """An RL project's common layout: its own ``envs/`` folder. Ours installs as ``mr_gym.envs`` beside it."""
    (tmp_path / "envs").mkdir()
    (tmp_path / "envs" / "__init__.py").write_text("WHOSE = 'the user'\n")
    (tmp_path / "symbolic.py").write_text("WHOSE = 'the user too'\n")
    code = (
        "import envs, symbolic, gymnasium as gym\n"
        "env = gym.make('mr_gym:mr/Reach2R-v0')\n"
        "obs, info = env.reset(seed=0)\n"
        "import mr_gym.symbolic as S\n"
        "print(envs.WHOSE, '|', symbolic.WHOSE, '|', obs.shape, '|', S.robots.ur5().n)\n"
    )
    out = _python(code, tmp_path)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "the user | the user too | (12,) | 6"


@pytest.mark.parametrize("name", ["envs", "symbolic"])
def test_no_generic_top_level_module_is_installed(tmp_path, name):
    out = _python(f"import {name}", tmp_path)
    assert out.returncode != 0 and f"No module named '{name}'" in out.stderr


def test_module_id_form_works_in_a_process_that_never_imported_us(tmp_path):
    code = (
        "import sys, gymnasium as gym\n"
        "assert 'mr_gym' not in sys.modules\n"
        "e = gym.make('mr_gym:mr/ReachUR5-v0')\n"
        "v = gym.make_vec('mr_gym:mr/Reach2R-v0', num_envs=3, vectorization_mode='vector_entry_point')\n"
        "print(e.reset(seed=0)[0].shape, v.reset(seed=0)[0].shape, type(v).__name__)\n"
    )
    out = _python(code, tmp_path)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["(27,)", "(3,", "12)", "ReachVectorEnv"]
    plain = _python("import gymnasium as gym; gym.make('mr/Reach2R-v0')", tmp_path)
    assert plain.returncode != 0 and "mr" in plain.stderr  # the plain id needs the import (or the module: form)


def _modules():
    for pkg, folder in PACKAGES.items():
        for path in sorted(folder.rglob("*.py")):
            yield pkg, path, ast.parse(path.read_text())


def _imported(tree, path):
    """Absolute names of every module ``tree`` imports (relative imports resolved against the repository folder)."""
    rel = path.relative_to(ROOT).with_suffix("").parts
    here = ["mr_gym", *rel] if rel[0] != "mr_gym" else list(rel)
    if here[-1] == "__init__":
        here = here[:-1]
        here.append("__init__")
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            yield from (a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = here[: len(here) - node.level]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module
            yield mod
            yield from (f"{mod}.{a.name}" for a in node.names)


def test_imports_run_one_way():
    """``envs`` imports ``symbolic``, never the reverse; inside ``symbolic`` only the compiler (and the package's
    ``__init__``) import the compiler, so the derivation never depends on it; nothing imports the old top-level names."""
    problems = []
    for pkg, path, tree in _modules():
        names = set(_imported(tree, path))
        if pkg == "symbolic" and any(n.startswith("mr_gym.envs") for n in names):
            problems.append(f"{path.name} (symbolic) imports envs")
        in_compiler = "compiler" in path.parts
        if pkg == "symbolic" and not in_compiler and path.name != "__init__.py":
            if any(n.startswith("mr_gym.symbolic.compiler") for n in names):
                problems.append(f"{path.name} imports the compiler")
        for n in names:
            if n.split(".")[0] in ("envs", "symbolic"):
                problems.append(f"{path.relative_to(ROOT)} imports the top-level name {n}")
    assert not problems, problems


def test_no_module_reads_another_modules_private_names():
    problems = []
    for _pkg, path, tree in _modules():
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom):
                problems += [f"{path.name}: imports {a.name}" for a in node.names if re.match(r"_[^_]", a.name)]
            elif isinstance(node, ast.Attribute) and re.match(r"_[^_]", node.attr):
                base = node.value
                own = isinstance(base, ast.Name) and (base.id in ("self", "cls") or base.id[0].isupper())
                if not own and not (isinstance(base, ast.Call) and ast.unparse(base.func) == "super"):
                    problems.append(f"{path.relative_to(ROOT)}:{node.lineno}: {ast.unparse(node)}")
    assert not problems, problems


def _blocks(text):
    return dict(re.findall(r"<!-- results:(\w+) -->\n(.*?)<!-- /results -->", text, flags=re.S))


def test_readme_figures_are_the_benchmarks_own():
    """Every measured table in the README is a block that ``make bench`` writes, equal to ``benchmarks/RESULTS.md``."""
    readme = (ROOT / "README.md").read_text()
    results = (ROOT / "benchmarks" / "RESULTS.md").read_text()
    ours, theirs = _blocks(readme), _blocks(results)
    assert set(ours) >= {"dynamics", "envs", "baselines", "ik", "build"}, sorted(ours)
    for name, block in ours.items():
        assert block == theirs.get(name), f"README block {name!r} differs from benchmarks/RESULTS.md"
