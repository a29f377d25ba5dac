# Two commands on a fresh machine: `make demo` and `make test`. Both build .venv themselves.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test numerics lint browser docs pictures reproduce compare robustness realtime montecarlo learning faults detect bench mutate clean

$(STAMP): pyproject.toml native/pyproject.toml native/CMakeLists.txt native/src/core.cpp native/src/detect.cpp native/src/reload.cpp native/src/passes.hpp native/src/pseudo.hpp native/src/piecewise_adaptive_core/__init__.py
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev,docs,mujoco,cluster,native]'
	# the compiled core, against this venv's pin wheel (about a minute of C++ on 2 cores; README "Performance")
	$(BIN)/python -m pip install --quiet --no-build-isolation ./native
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/piecewise-adaptive demo --out out

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/mypy

# the browser tests drive a headless Chromium or Chrome (software WebGL), found by piecewise_adaptive.viz.browser;
# where none is found it installs one if it can (apt as root on Debian, as CI runs; else Playwright's own
# build, which needs the network), and otherwise says in one line that those tests are skipped. Never fails.
browser: $(STAMP)
	$(BIN)/python -m piecewise_adaptive.viz.browser --install

# the API reference from the docstrings, warnings as errors: docs/_build/html/index.html
docs: $(STAMP)
	$(BIN)/sphinx-build -W --keep-going -b html docs/site docs/_build/html

# then the numerically sensitive tests (marker `numerics`) again under OpenBLAS's Sandybridge kernel (AVX, no FMA:
# every x86-64 CPU of the last decade runs it, and its sums differ from the Haswell/SkylakeX kernels a machine picks
# by default), so that no bound or decision holds on one CPU's kernel only; x86-64 only
KERNEL ?= Sandybridge
test: lint browser
	$(BIN)/pytest
	$(MAKE) --no-print-directory numerics

numerics: $(STAMP)
	@if [ "$$(uname -m)" = x86_64 ]; then OPENBLAS_CORETYPE=$(KERNEL) $(BIN)/pytest -m numerics -n 2; \
	else echo "numerics: the second-kernel pass is for x86-64 OpenBLAS; skipped on $$(uname -m)"; fi

pictures: $(STAMP)
	$(BIN)/python examples/readme_pictures.py

reproduce: $(STAMP)
	mkdir -p docs/reproduction
	$(BIN)/piecewise-adaptive reproduce --out docs/reproduction --report docs/reproduction.md

compare: $(STAMP)
	mkdir -p docs/comparison
	$(BIN)/piecewise-adaptive compare --out docs/comparison --report docs/comparison.md

robustness: $(STAMP)
	mkdir -p docs
	$(BIN)/piecewise-adaptive robustness --report docs/robustness.md

realtime: $(STAMP)
	mkdir -p docs
	$(BIN)/piecewise-adaptive realtime --report docs/realtime.md

montecarlo: $(STAMP)
	mkdir -p docs
	$(BIN)/piecewise-adaptive montecarlo --report docs/montecarlo.md

learning: $(STAMP)
	mkdir -p docs
	$(BIN)/piecewise-adaptive learning --report docs/learning.md

faults: $(STAMP)
	mkdir -p docs
	$(BIN)/piecewise-adaptive faults --report docs/faults.md

detect: $(STAMP)
	mkdir -p docs/detection
	$(BIN)/piecewise-adaptive detect --report docs/detection.md --out docs/detection

bench: $(STAMP)
	$(BIN)/python benchmarks/speed.py
	$(BIN)/python benchmarks/step.py

# mutation testing of the core, not part of CI (hours on 2 cores): mutmut, ONE worker, module by module, each mutant
# against the fast tests of its module that reach its function. Verdicts are cached in mutants/: a second run redoes
# the survivors and the mutants without one (delete mutants/ to start over). Then docs/mutation.md from the
# verdicts and tests/mutation_notes.toml.
MUTATE_MODULES ?= model.parameters model.consistency simulation.integrators controllers estimators loop.realtime \
	simulation.sampled simulation.continuous model.urdf model.robot
mutate: $(STAMP)
	$(BIN)/python tests/mutation_run.py run $(MUTATE_MODULES)
	$(BIN)/python tests/mutation_run.py report docs/mutation.md $(MUTATE_MODULES)

clean:
	rm -rf $(VENV) out docs/_build .mypy_cache .ruff_cache .pytest_cache
