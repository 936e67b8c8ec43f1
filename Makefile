# Convenience targets; the README's Quickstart commands do the same without make.
VENV ?= .venv
PY := $(VENV)/bin/python

$(PY):
	python3 -m venv $(VENV)
	$(VENV)/bin/pip install -q -e ".[test]"

.PHONY: install demo test test-all bench
install: $(PY)
demo: $(PY)
	$(VENV)/bin/wrist-bioz demo
test: $(PY)
	$(PY) -m pytest -m "not slow"
test-all: $(PY)
	$(PY) -m pytest
bench: $(PY)
	$(PY) benchmarks/analytic_speed.py
	$(PY) benchmarks/analytic_accuracy.py
