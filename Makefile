# hydronav: the two set-up commands are `make demo` and `make test`.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
DEMO_OUT ?= demo-out

.PHONY: demo test lint typecheck unit clean

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev,3d]'
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/hydronav demo -o $(DEMO_OUT) --sample data/sample/lake-transect

lint: $(STAMP)
	$(BIN)/ruff check smoother factors scripts tests
	$(BIN)/ruff format --check smoother factors scripts tests
	$(BIN)/lint-imports --no-cache

typecheck: $(STAMP)
	$(BIN)/mypy

unit: $(STAMP)
	$(BIN)/pytest -q

test: lint typecheck unit

clean:
	rm -rf $(VENV) $(DEMO_OUT)
