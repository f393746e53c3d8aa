# Two entry points (see README): `make run` and `make test`. Both create the venv if needed.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
ARGS ?=

.PHONY: run test test-pressure venv lint clean

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip
	# The CPU build of torch that these machines hold on disk: an unpinned torch pulls a multi-GB CUDA build.
	$(BIN)/pip install -q torch==2.13.0
	$(BIN)/pip install -q -e '.[test]'
	touch $(STAMP)

venv: $(STAMP)

run: $(STAMP)
	$(BIN)/offroad-nav serve $(ARGS)

test: $(STAMP)
	bash scripts/setup_browser.sh
	$(BIN)/python -m pytest -q $(ARGS)

# the live service with one busy process per core beside it (left out of `make test`: it measures the machine)
test-pressure: $(STAMP)
	$(BIN)/python -m pytest -q --pressure -m pressure $(ARGS)

lint: $(STAMP)
	$(BIN)/ruff check app stack tools tests scripts
	# no block of 8 or more lines repeated between modules, import lists aside (tests/test_lint.py: the same)
	$(BIN)/pylint --disable=all --enable=duplicate-code --min-similarity-lines=8 --ignore-imports=y --score=n app stack

clean:
	rm -rf $(VENV)
