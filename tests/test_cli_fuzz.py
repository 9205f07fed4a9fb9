"""The CLI's promise under random input: whatever ``--hp`` and ``--env-kwarg`` are given, ``mr-gym train --check``
exits 0 or 2; on 2 stderr is exactly one line ``mr-gym: ...``; and nothing is written under ``--out``."""

from __future__ import annotations

import contextlib
import io
import json
import math
import tempfile
from pathlib import Path

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mr_gym.envs import cli, training
from mr_gym.envs.training.limits import HYPERPARAMETERS

ENV = "mr/Reach2R-v0"


def _run(argv) -> tuple[int, str]:
    """``cli.main(argv)`` in this process: its exit status and what it wrote to stderr."""
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        try:
            status = cli.main(argv)
        except SystemExit as e:
            status = e.code
    return status, err.getvalue()


def _toml_float(x: float) -> str:
    if math.isnan(x):
        return "nan"
    return ("inf" if x > 0 else "-inf") if math.isinf(x) else repr(x)


scalars = st.one_of(
    st.integers(-(2**63), 2**63 - 1).map(str),
    st.integers(-5, 5000).map(str),
    st.floats(allow_nan=True, allow_infinity=True).map(_toml_float),
    st.sampled_from(["true", "false", "True", "nan", "-0.0", "1e308", "1e-320", "0x10", "0o7", "1_000", "10**12"]),
    st.sampled_from(["1979-05-27", "1979-05-27T07:32:00Z", "07:32:00", "1979-05-27 07:32:00.999"]),
    st.sampled_from(["lin_3e-4", "lin_nan", "lin_-1", "lin_", "auto", "auto_0.1", "auto_inf", "future", "final"]),
    st.text(max_size=12).map(json.dumps),  # a quoted TOML string
)
toml_values = st.recursive(
    scalars,
    lambda inner: st.one_of(
        st.lists(inner, max_size=4).map(lambda xs: "[" + ", ".join(xs) + "]"),
        st.dictionaries(st.sampled_from(["pi", "vf", "qf", "a", "tip_link"]), inner, max_size=3).map(
            lambda d: "{" + ", ".join(f"{k} = {v}" for k, v in d.items()) + "}"
        ),
    ),
    max_leaves=6,
)
plausible = st.one_of(  # values in or near the ranges, so that many commands get as far as building the model
    st.integers(-1, 300).map(str),
    st.floats(0, 1.5).map(repr),
    st.sampled_from(["true", "false", "[64, 64]", "{pi = [32], vf = [32]}", "{pi = [8], qf = [8]}", "lin_1e-3"]),
)
values = st.one_of(plausible, toml_values, st.text(max_size=20))  # raw text: a bare word, or broken TOML
hp_keys = st.one_of(st.sampled_from([*HYPERPARAMETERS, "n_envs", "timesteps", "device", "policy"]), st.text(max_size=8))
env_keys = st.one_of(st.sampled_from(sorted(training.env_arguments(ENV))), st.text(max_size=8))
items = st.one_of(
    st.tuples(st.just("--hp"), hp_keys, values),
    st.tuples(st.just("--env-kwarg"), env_keys, values),
    st.tuples(st.sampled_from(["--hp", "--env-kwarg"]), st.text(max_size=10), st.just(None)),  # no '=' at all
)


def _argv(out: Path, algo: str, pairs) -> list[str]:
    argv = ["train", "--check", "--env", ENV, "--algo", algo, "--timesteps", "64", "--out", str(out)]
    if algo == "ppo":
        argv += ["--n-envs", "2"]
    for flag, key, value in pairs:
        argv += [flag, key if value is None else f"{key}={value}"]
    return argv


def _holds_the_promise(argv, out: Path):
    status, err = _run(argv)
    assert status in (0, 2), (argv, status, err)
    if status == 2:
        lines = [line for line in err.splitlines() if not line.startswith("[mr-gym compile]")]
        assert len(lines) == 1 and lines[0].startswith("mr-gym: "), (argv, err)
    assert not out.exists() and list(out.parent.iterdir()) == [], argv  # --check writes nothing, nor a refusal
    return status


def test_the_fuzz_can_pass_and_fail():
    """The harness itself: a good command passes, a bad one is refused (first builds compile here, not below)."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "out"
        for algo in ("ppo", "sac"):
            assert _holds_the_promise(_argv(out, algo, [("--hp", "gamma", "0.9")]), out) == 0
        assert _holds_the_promise(_argv(out, "ppo", [("--hp", "gamma", "nan")]), out) == 2


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(algo=st.sampled_from(["ppo", "sac"]), pairs=st.lists(items, min_size=1, max_size=3))
def test_random_hyperparameters_and_env_arguments_hold_the_promise(algo, pairs):
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "out"
        _holds_the_promise(_argv(out, algo, pairs), out)
