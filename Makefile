# The two commands of the README: `make demo` (the main job) and `make test` (the test suite).
# Both set the environment up on first use (tools/setup_env.sh) and reuse it afterwards.
VENV ?= .venv
PY := $(VENV)/bin/python
# DDS discovery stays on this host unless the caller set it explicitly.
export ROS_AUTOMATIC_DISCOVERY_RANGE ?= LOCALHOST
# One BLAS thread unless the caller chose otherwise: our matrices are small (tens to hundreds of
# rows) and on a busy 2-core machine OpenBLAS's second thread spins against the other processes
# (a 400x400 Cholesky: 13 ms with one thread, 58 ms with two, at load 4).
export OPENBLAS_NUM_THREADS ?= 1

.PHONY: setup demo test lint bench clean

setup:
	@tools/setup_env.sh

demo: setup
	$(PY) -m lingp_mpc_ros.cli demo

test: setup
	$(PY) -m pytest -q $(PYTEST_ARGS)

lint: setup
	$(VENV)/bin/ruff check .

bench: setup
	@for b in bench/bench_*.py; do echo "== $$b"; $(PY) $$b || exit 1; done

clean:
	rm -rf build *.egg-info
