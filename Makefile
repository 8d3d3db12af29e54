# iMold. `make demo` and `make test` each run the (idempotent) installer first.
SHELL := /bin/bash
PY := .venv/bin/python
TIMEOUT ?= timeout

.PHONY: install demo test test-solver test-gui test-fc1 ci clean

install:
	bash tools/install.sh

demo: install
	$(PY) demo/run_demo.py

test: install
	$(TIMEOUT) 80m $(PY) -m pytest -ra tests

test-gui: install
	$(PY) -m pytest -ra tests/gui/test_gui_workbench.py

# The FreeCAD 1.0 tier: a cached Debian 13 chroot on Debian 12 (as root), natively on Debian 13
test-fc1: install
	bash tools/fc1_tests.sh

# What CI runs: both tiers
ci:
	bash .ci/run

clean:
	rm -rf demo/out tests/out .pytest_cache
