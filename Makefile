# lmict: every target creates the virtual environment it needs, so that on a fresh machine
# (Python 3.11, pip, gcc, make) `make demo` and `make test` are the only commands to type.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed
OUT    ?= out
# The editable install maps lmict.symbolic and lmict.codegen onto symbolic/ and codegen/ with an import
# hook; setuptools announces that with an informational "Editable installation." notice, which is
# silenced by its text (nothing else is filtered).
EDITABLE_NOTICE := ignore:Editable installation

.PHONY: demo test bench generate lint clean

$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	PYTHONWARNINGS='$(EDITABLE_NOTICE)' $(PY) -m pip install --quiet -e '.[dev]'
	touch $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/lmict demo --out $(OUT) --force

test: $(STAMP)
	$(PY) -m pytest -q -n 2 tests

bench: $(STAMP)
	$(PY) bench/run_all.py --out bench/results

generate: $(STAMP)
	$(VENV)/bin/lmict generate cartpole --out generated/cartpole --force

lint: $(STAMP)
	$(VENV)/bin/ruff check src symbolic codegen tests bench

clean:
	rm -rf build $(OUT) bench/results .pytest_cache
