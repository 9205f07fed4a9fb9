# Two commands do all the set-up on a fresh machine:
#   make demo   - creates .venv, installs mr-gym with its core dependencies only, runs the main job on its default
#   make test   - creates .venv, installs mr-gym with its test extras, runs the whole test suite
VENV   ?= .venv
PYTHON ?= python3
PY      = $(VENV)/bin/python
# PyTorch first, pinned to the CPU build this machine carries, so that
# stable-baselines3 does not pull a multi-GB CUDA build. Elsewhere: make TORCH=torch
TORCH  ?= torch==2.13.0

# The oldest Gymnasium the project supports (pyproject's floor), run over the env tests in the same venv.
GYM_OLDEST ?= 1.1.0

# Ray RLlib pins Gymnasium 1.2.2: its test runs in a virtual environment of its own.
VENV_RLLIB ?= .venv-rllib
# torchrl, skrl and Tianshou (the clients extra) are tested in theirs, apart from [dev]
VENV_CLIENTS ?= .venv-clients

.PHONY: demo test test-oldest test-rllib test-clients lint bench notebooks site handout browser clean

$(VENV)/.installed-%: pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q "$(TORCH)"
	$(PY) -m pip install -q -e ".[$*]"
	touch $@

# the demo imports only mr-gym's core (the math, the envs, the model-based baselines): no torch, no [dev]
$(VENV)/.installed-demo: pyproject.toml
	@echo "make demo: installing mr-gym and its core dependencies into $(VENV) (numpy, scipy, sympy, symengine, numba, gymnasium, pillow, yourdfpy)"
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e .
	touch $@

demo: $(VENV)/.installed-demo
	$(PY) -m mr_gym

# the site's test (tests/test_site.py) opens its pages in a real headless Chromium: Debian's, installed here
# when it is missing and this is a root shell with apt (CI); elsewhere install it yourself, or the test skips
browser:
	@command -v chromium >/dev/null || command -v chromium-browser >/dev/null || \
	  { if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null; then \
	      (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null); \
	    else echo "no Chromium here: tests/test_site.py will be skipped (apt-get install chromium)"; fi; }

test: $(VENV)/.installed-dev browser
	$(PY) -m pytest -q -n 2 --dist loadgroup --durations=15

test-oldest: $(VENV)/.installed-dev
	rm -rf .gym-oldest && $(PY) -m pip install -q --no-deps --target .gym-oldest "gymnasium==$(GYM_OLDEST)"
	PYTHONPATH=.gym-oldest $(PY) -c "import gymnasium; assert gymnasium.__version__ == '$(GYM_OLDEST)', gymnasium.__version__"
	PYTHONPATH=.gym-oldest $(PY) -m pytest -q -n 2 tests/test_envs.py tests/test_house.py -k "not model_based_baselines"

test-rllib:
	test -x $(VENV_RLLIB)/bin/python || $(PYTHON) -m venv $(VENV_RLLIB)
	$(VENV_RLLIB)/bin/python -m pip install -q --upgrade pip
	$(VENV_RLLIB)/bin/python -m pip install -q "$(TORCH)"
	$(VENV_RLLIB)/bin/python -m pip install -q -e ".[rllib]" "pytest>=8" "hypothesis>=6.100"
	MR_GYM_REQUIRE_RLLIB=1 $(VENV_RLLIB)/bin/python -m pytest -q -s tests/test_rllib.py

test-clients:
	test -x $(VENV_CLIENTS)/bin/python || $(PYTHON) -m venv $(VENV_CLIENTS)
	$(VENV_CLIENTS)/bin/python -m pip install -q --upgrade pip
	$(VENV_CLIENTS)/bin/python -m pip install -q "$(TORCH)"
	$(VENV_CLIENTS)/bin/python -m pip install -q -e ".[clients]" "pytest>=8" "hypothesis>=6.100"
	MR_GYM_REQUIRE_CLIENTS=1 $(VENV_CLIENTS)/bin/python -m pytest -q tests/test_clients.py

lint: $(VENV)/.installed-dev
	$(VENV)/bin/ruff check mr_gym symbolic envs tests benchmarks examples docs/site
	$(VENV)/bin/ruff format --check mr_gym symbolic envs tests benchmarks examples docs/site

notebooks: $(VENV)/.installed-dev
	$(VENV)/bin/jupyter lab notebooks/

# the course site: every notebook executed as shipped, as static HTML in build/site (open build/site/index.html);
# also refreshes the two screenshots of docs/teaching.md
site: $(VENV)/.installed-dev browser
	$(PY) docs/site/build.py --out build/site --screenshots docs/site

# student copies of the notebooks, worked solutions removed, in handouts/
handout: $(VENV)/.installed-dev
	$(PY) -m mr_gym.teaching.handout notebooks --out handouts

bench: $(VENV)/.installed-dev
	$(PY) -m benchmarks

clean:
	rm -rf $(VENV) $(VENV_RLLIB) $(VENV_CLIENTS) .pytest_cache .ruff_cache .hypothesis .gym-oldest build handouts
