# The two commands of the README: `make demo` and `make test`. Each sets itself up.
VENV ?= .venv
export VENV

.PHONY: setup demo test clean

setup:
	@bash tools/setup.sh

demo: setup
	$(VENV)/bin/casnav demo

test: setup
	$(VENV)/bin/python -m pytest -q -n 2 --dist loadfile

clean:
	rm -rf out .pytest_cache
