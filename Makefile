# camsmooth: set-up, demo and tests on a fresh Debian/Ubuntu machine.
#   make demo   install the package with the preview extra and run the whole chain on the embedded samples
#   make test   install everything (every extra, dev tools, torch) and run the test suite
# Override the interpreter or the torch build with e.g.  make test PYTHON=python3.12 TORCH_SPEC='torch==2.5.1'

PYTHON     ?= python3
VENV       ?= .venv
TORCH_SPEC ?= torch==2.13.0
DEMO_DIR   ?= demo-out
BIN        := $(VENV)/bin
# setuptools prints an "!! Editable installation !!" banner (a warning) for every `pip install -e`;
# it says nothing about camsmooth, so it is filtered by its message.
PIP        := PYTHONWARNINGS="ignore:Editable installation" $(BIN)/python -m pip
# What open3d's offscreen renderer needs (measured: its import fails without libusb).
APT_PACKAGES := libusb-1.0-0 libgl1 libegl1 libegl-mesa0 libgl1-mesa-dri
# What the tests need besides: a browser for the page tests (they skip without /usr/bin/chromium).
TEST_APT_PACKAGES := $(APT_PACKAGES) chromium

.PHONY: all demo test lint bench system-deps venv clean

all: test

system-deps:
	@missing=""; \
	for p in $(APT_PACKAGES); do \
	  dpkg-query -W -f='$${Status}' $$p 2>/dev/null | grep -q "install ok installed" || missing="$$missing $$p"; \
	done; \
	$(PYTHON) -c "import ensurepip, venv" 2>/dev/null || missing="$$missing python3-venv"; \
	if [ -z "$$missing" ]; then echo "system packages: all present"; \
	elif ! command -v apt-get >/dev/null 2>&1; then \
	  echo "camsmooth: not a Debian/Ubuntu system; install the equivalents of:$$missing"; \
	elif [ "$$(id -u)" = 0 ]; then \
	  echo "installing:$$missing"; \
	  (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends $$missing) \
	    || echo "camsmooth: apt-get failed; run: apt-get install -y$$missing"; \
	elif command -v sudo >/dev/null 2>&1 && sudo -n true 2>/dev/null; then \
	  echo "installing with sudo:$$missing"; \
	  (sudo apt-get update -qq && sudo DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends $$missing) \
	    || echo "camsmooth: apt-get failed; run: sudo apt-get install -y$$missing"; \
	else \
	  echo "camsmooth: system packages are missing; run this, then make again:"; \
	  echo "  sudo apt-get install -y$$missing"; \
	fi

$(BIN)/python:
	@echo "camsmooth: creating the virtualenv $(VENV) with $(PYTHON)"
	$(PYTHON) -m venv $(VENV)
	@echo "camsmooth: upgrading pip in $(VENV)"
	$(PIP) install --quiet --upgrade pip

# What `camsmooth demo` needs: the package and its preview extra (open3d, OpenCV, imageio,
# matplotlib: about 1 GB installed, see the README), and the system packages open3d loads.
$(VENV)/.base: pyproject.toml | $(BIN)/python
	@$(MAKE) --no-print-directory system-deps
	@echo "camsmooth: installing camsmooth[preview] into $(VENV) (open3d, OpenCV, imageio, matplotlib; a few minutes the first time)"
	$(PIP) install -e ".[preview]"
	@touch $@

# Everything: every extra, dev tools, peers for cross-checks, torch (CPU build first) and
# kornia, and the system packages the tests use.
$(VENV)/.full: pyproject.toml $(VENV)/.base
	@$(MAKE) --no-print-directory system-deps APT_PACKAGES="$(TEST_APT_PACKAGES)"
	@echo "camsmooth: installing $(TORCH_SPEC) (CPU build) into $(VENV)"
	$(PIP) install "$(TORCH_SPEC)" \
	  || echo "camsmooth: could not install $(TORCH_SPEC); torch tests will be skipped"
	@echo "camsmooth: installing camsmooth[dev,torch] (every extra and the test tools) into $(VENV)"
	$(PIP) install -e ".[dev,torch]" \
	  || $(PIP) install -e ".[dev]"
	@touch $@

venv: $(VENV)/.full

demo: $(VENV)/.base
	$(BIN)/camsmooth demo -o $(DEMO_DIR)

test: $(VENV)/.full
	$(BIN)/python -m pytest -q

lint: $(VENV)/.full
	$(BIN)/ruff check .

# The quick benchmarks; each script in benchmarks/ says how to run it (see benchmarks/README.md).
bench: $(VENV)/.full
	$(BIN)/python benchmarks/bench_curves.py
	$(BIN)/python benchmarks/bench_smoothing.py --quick

clean:
	rm -rf $(VENV) $(DEMO_DIR) .pytest_cache .hypothesis build *.egg-info
