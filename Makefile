# Two commands for a fresh clone with only Python 3.11+:
#   make demo   set up .venv and run the main job
#   make test   set up .venv and run the tests
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
OUT    ?= runs/demo

.PHONY: demo test bench lint setup wheel clean

$(BIN)/pathfollow: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e ".[dev]"
	$(BIN)/pathfollow compile
	touch $(BIN)/pathfollow

setup: $(BIN)/pathfollow

demo: setup
	$(BIN)/pathfollow demo --out $(OUT) --force

test: setup
	$(BIN)/ruff check src tests benchmarks examples scripts
	$(BIN)/ruff format --check src tests benchmarks examples scripts
	$(BIN)/mypy
	$(BIN)/pytest -q

bench: setup
	$(BIN)/python benchmarks/run.py

# a wheel that carries the compiled kernels, compiled afresh (scripts/build_wheel.py): its
# first run after `pip install dist/pathfollow-*.whl` compiles nothing on a CPU of this kind
wheel: setup
	$(BIN)/python scripts/build_wheel.py --fresh dist

clean:
	rm -rf $(VENV) runs dist
