# lmict: every target creates the virtual environment it needs, so that on a fresh machine
# (Python 3.11, pip, gcc, make) `make demo` and `make test` are the only commands to type.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed
OUT    ?= out
# The editable install maps lmict.symbolic and lmict.codegen onto symbolic/ and codegen/ with an import
# hook; setuptools announces that with an informational "Editable installation." notice, which is
# silenced by its text (nothing else is filtered). constraints.txt pins every dependency to the versions
# CI tested, so that a fresh machine computes with the same solver, CasADi and numpy.
EDITABLE_NOTICE := ignore:Editable installation

.PHONY: demo test bench embedded generate redesign lint clean

$(STAMP): pyproject.toml constraints.txt
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	PYTHONWARNINGS='$(EDITABLE_NOTICE)' $(PY) -m pip install --quiet -c constraints.txt -e '.[dev]'
	touch $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/lmict demo --out $(OUT) --force

test: $(STAMP)
	$(PY) -m pytest -q -n 2 tests

bench: $(STAMP)
	$(PY) bench/run_all.py --out bench/results

# with the ARM tools (gcc-arm-none-eabi, libnewlib-arm-none-eabi, qemu-system-arm) the header also quotes
# the worst case measured on QEMU's Cortex-M boards (generated/cartpole/embedded.json)
EMBEDDED_FLAG = $(if $(and $(shell command -v arm-none-eabi-gcc),$(shell command -v qemu-system-arm)),--embedded,)

# generate renders generated/cartpole from its committed design.json (the file's numbers: the same bytes on
# any machine); redesign solves the LMIs afresh and replaces that design (then commit it with the C).
GEN_DESIGN = $(if $(wildcard generated/cartpole/design.json),--design generated/cartpole/design.json,)

generate: $(STAMP)
	$(VENV)/bin/lmict generate cartpole $(GEN_DESIGN) --out generated/cartpole --force $(EMBEDDED_FLAG)
	$(VENV)/bin/lmict track cartpole -n 40 --refs 0 --plot generated/figures --force > /dev/null

redesign: $(STAMP)
	$(VENV)/bin/lmict generate cartpole --out generated/cartpole --force $(EMBEDDED_FLAG)

embedded: $(STAMP)
	$(PY) bench/bench_embedded.py --out bench/results

lint: $(STAMP)
	$(VENV)/bin/ruff check src symbolic codegen tests bench

clean:
	rm -rf build $(OUT) bench/results .pytest_cache
