PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: venv demo domains test lint format bench notebooks docs clean

$(STAMP): pyproject.toml integrations/up/pyproject.toml integrations/ros2/pyproject.toml integrations/bt/pyproject.toml
	test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[all]' -e integrations/up -e integrations/ros2 -e integrations/bt
	@echo "compiling the numba kernels once (about 20 s)"
	$(BIN)/python -c "from filterplan.corridors.plan import warm_up; warm_up()"
	touch $(STAMP)

venv: $(STAMP)

demo: $(STAMP)
	$(BIN)/python -m filterplan.demo --out demo-output

# the demo plan's PDDL/HDDL/ANML exports people browse (checked by tests/symbolic/test_symbolic.py)
domains: $(STAMP)
	$(BIN)/python -m filterplan.symbolic.demo domains/demo

test: $(STAMP)
	$(BIN)/python -m pytest -q

lint: $(STAMP)
	$(BIN)/ruff check src tests integrations benchmarks
	$(BIN)/ruff format --check src tests integrations benchmarks

format: $(STAMP)
	$(BIN)/ruff format src tests integrations benchmarks
	$(BIN)/ruff check --fix src tests integrations benchmarks

bench: $(STAMP)
	$(BIN)/python benchmarks/bench_navigation.py
	$(BIN)/python benchmarks/bench_corridors.py

docs: $(STAMP)
	$(BIN)/python -m mkdocs build --strict -d site

notebooks: $(STAMP)
	$(BIN)/python -c "from filterplan.bench.runner import run_notebooks; run_notebooks('docs/notebooks', 'bench-output/notebooks', full=True)"

clean:
	rm -rf $(VENV) demo-output site
