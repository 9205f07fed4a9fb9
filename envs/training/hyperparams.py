"""The tuned hyperparameters of ``hyperparams.toml``, merged: the algorithm's defaults, then the env's preset
(``preset = "ppo-fast"``: a shared block of ``[presets.NAME]``), then the env's own values. A table may hold
``env_kwargs`` too (``env_kwargs = {randomize = {payload_mass = [0, 3]}}``): the env arguments of its runs
(:func:`tuned_env_kwargs`), which rl-zoo3's YAML carries as its own ``env_kwargs``, and a ``curriculum``
(``curriculum = {start = 4.0}``: a :class:`~.curriculum.TorqueCurriculum`, :func:`tuned_curriculum`), which
rl-zoo3 has no place for.

This is the one reader of the file: ``mr-gym train``, ``mr-gym zoo-config`` and ``examples/cleanrl_ppo.py``
all take their values from :func:`tuned`.
"""

from __future__ import annotations

from pathlib import Path

from .errors import RunError

__all__ = [
    "HYPERPARAMS",
    "RUN_DEFAULTS",
    "RUN_TABLES",
    "load_hyperparams",
    "read_table",
    "toml_loads",
    "tuned",
    "tuned_curriculum",
    "tuned_env_kwargs",
    "tuned_run",
]

HYPERPARAMS = Path(__file__).resolve().parents[1] / "hyperparams.toml"

#: what a run is, beside the algorithm's hyperparameters, and its value where the table says nothing
RUN_DEFAULTS = {"n_envs": 1, "timesteps": 50_000}
#: a table's entries that are tables of the run, not of the algorithm: the env's arguments and a torque curriculum
RUN_TABLES = ("env_kwargs", "curriculum")


def toml_loads(text: str) -> dict:
    """TOML text as a dict (``tomllib``; ``tomli`` on Python 3.10)."""
    try:
        import tomllib
    except ImportError:  # Python 3.10
        import tomli as tomllib
    return tomllib.loads(text)


def read_table(path: Path = HYPERPARAMS) -> dict:
    """The hyperparameter file as written (``defaults``, ``presets`` and one table per env id)."""
    return toml_loads(Path(path).read_text())


def tuned(env_id: str, algo: str, table: dict | None = None) -> dict:
    """``algo``'s defaults, then the env's preset, then the env's own values (``n_envs`` and ``timesteps``
    included); ``table`` is :func:`read_table` unless given."""
    table = read_table() if table is None else table
    own = dict(table.get(env_id, {}).get(algo, {}))
    hp = dict(table["defaults"][algo])
    preset = own.pop("preset", None)
    if preset is not None:
        presets = table.get("presets", {})
        if preset not in presets:
            raise RunError(f"{env_id} {algo}: no preset {preset!r} in hyperparams.toml ({', '.join(presets)})")
        hp.update(presets[preset])
    hp.update(own)
    return hp


def load_hyperparams(env_id: str, algo: str, overrides: dict | None = None) -> dict:
    """The algorithm's hyperparameters for ``env_id`` (:func:`tuned`, without how many arms and steps: those are
    :func:`tuned_run`), then ``overrides``."""
    hp = {k: v for k, v in tuned(env_id, algo).items() if k not in RUN_DEFAULTS and k not in RUN_TABLES}
    hp.update(overrides or {})
    return hp


def tuned_run(env_id: str, algo: str) -> dict:
    """The tuned ``n_envs`` (arms trained on at once) and ``timesteps`` of ``algo`` on ``env_id``
    (``hyperparams.toml``; else :data:`RUN_DEFAULTS`)."""
    table = tuned(env_id, algo)
    return {k: int(table.get(k, v)) for k, v in RUN_DEFAULTS.items()}


def tuned_env_kwargs(env_id: str, algo: str, table: dict | None = None) -> dict:
    """The env arguments the table (:func:`read_table` unless given) gives ``algo``'s runs on ``env_id`` (its
    ``env_kwargs``; else none)."""
    env_kwargs = tuned(env_id, algo, table).get("env_kwargs", {})
    if not isinstance(env_kwargs, dict):
        raise RunError(f"{env_id} {algo}: env_kwargs in hyperparams.toml must be a table; got {env_kwargs!r}")
    return dict(env_kwargs)


def tuned_curriculum(env_id: str, algo: str, table: dict | None = None) -> dict:
    """The torque curriculum the table (:func:`read_table` unless given) gives ``algo``'s runs on ``env_id`` (its
    ``curriculum``, :class:`~.curriculum.TorqueCurriculum`'s fields; else none)."""
    curriculum = tuned(env_id, algo, table).get("curriculum", {})
    if not isinstance(curriculum, dict):
        raise RunError(f"{env_id} {algo}: curriculum in hyperparams.toml must be a table; got {curriculum!r}")
    return dict(curriculum)
