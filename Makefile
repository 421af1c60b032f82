# strandrisk: `make reproduce` regenerates every figure/table, `make test` runs the tests.
PYTHON ?= python3.11
VENV   := .venv
BIN    := $(VENV)/bin
PRESET ?= default
STAMP  := $(VENV)/.installed

.PHONY: setup reproduce test test-slow lab lock data bench peers

setup: $(STAMP)

# Rebuilt only when the lock or the package metadata changes.
$(STAMP): environment.lock pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade --require-hashes --no-deps -r environment.lock
	$(BIN)/python -m pip install --quiet --no-deps --no-build-isolation -e .
	$(BIN)/python -m ipykernel install --sys-prefix --name strandrisk --display-name "strandrisk (.venv)" >/dev/null
	touch $(STAMP)

reproduce: setup
	$(BIN)/strandrisk reproduce --preset $(PRESET)

test: setup
	$(BIN)/python -m pytest -m "not slow" -q -n auto --dist loadgroup

test-slow: setup
	$(BIN)/python -m pytest -m slow -q

# JupyterLab on 127.0.0.1 with a token (printed in the URL), the project's kernel by
# default. --allow-root only when run as root (a container): Jupyter refuses root
# without it. LAB_IP/LAB_PORT override the address (docs/cluster-and-jupyterlab.md: opening it from a host).
LAB_IP   ?= 127.0.0.1
LAB_PORT ?= 8888
lab: setup
	$(BIN)/jupyter lab --no-browser --ip=$(LAB_IP) --port=$(LAB_PORT) \
	  --notebook-dir=notebooks --MappingKernelManager.default_kernel_name=strandrisk \
	  --KernelManager.transport=ipc $$(test "$$(id -u)" -eq 0 && echo --allow-root)

# Maintainer targets.
lock:
	uv pip compile --python-version 3.11 --generate-hashes requirements.in -o environment.lock

data: setup
	$(BIN)/python data/build.py

# Benchmarks against named peers, on demand (never part of `make test`). Each peer
# lives in its own venv, pinned with hashes: OceanParcels needs xarray<2025, zarr<3.
peers: .venv-parcels/.installed .venv-hj/.installed

.venv-%/.installed: benchmarks/requirements-%.txt
	test -x .venv-$*/bin/python || $(PYTHON) -m venv .venv-$*
	.venv-$*/bin/python -m pip install --quiet --require-hashes --no-deps -r $<
	touch $@

BENCHES := bench_ocean bench_distance bench_drift bench_hj bench_hazard bench_benchmark
bench: setup peers
	for b in $(BENCHES); do echo "== $$b"; $(BIN)/python benchmarks/$$b.py || exit 1; done
