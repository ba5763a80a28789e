# The two commands of the README: `make demo` and `make test`. Both create .venv on first use.
PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
DEV_STAMP := $(VENV)/.installed-dev
OUT    ?= out/demo
STRIP  ?= strip

.PHONY: demo test test-all lint bench clean browser video ros

# `make demo` installs what a user runs: the simulator, learning (JAX, scikit-learn, Optuna, ONNX), the web app,
# the Foxglove live view and Ray; no PyTorch and no CUDA (the [torch] extra adds them). `make test` adds the test
# tools and the render extra (moviepy, pygame). Sizes: docs/benchmarks.md, "Install size".
# --no-compile: pip does not write the bytecode of every module of every package (231 MiB, most of it never
# imported); Python writes the bytecode of what a process imports, on first use, as it does for any module. The
# Makefile's own commands write it even where PYTHONDONTWRITEBYTECODE is set, so that the tests' many processes do
# not all compile their imports again.
PIP_INSTALL := $(BIN)/python -m pip install --quiet --no-compile
unexport PYTHONDONTWRITEBYTECODE

# After each install, the symbol tables (.symtab, .strtab) of the venv's compiled libraries and programs are
# removed with GNU strip --strip-unneeded (tools/strip_symbols.py): about 270 MiB, 104 of them jaxlib's. A running
# program never reads them (the dynamic linker uses .dynsym, which stays); a debugger's or a crash handler's
# backtrace through those libraries then names exported functions only. A file that strip would leave unloadable
# (patchelf's edits in auditwheel's *.libs) keeps its symbols. `make STRIP=` strips nothing; without GNU strip
# (macOS) nothing is stripped.
define strip_symbols
@if [ -n "$(STRIP)" ]; then $(BIN)/python tools/strip_symbols.py $(VENV) --strip $(STRIP); fi
endef

$(BIN)/python:
	@$(PYTHON) -c 'import sys; assert sys.version_info >= (3, 10), "lad needs Python >= 3.10, found " + sys.version.split()[0]'
	$(PYTHON) -m venv $(VENV)
	$(PIP_INSTALL) --upgrade pip

$(STAMP): pyproject.toml | $(BIN)/python
	$(PIP_INSTALL) -e '.[ray,learn,live]'
	$(strip_symbols)
	@touch $(STAMP)

# moviepy's imageio-ffmpeg from its source distribution: the package without the 165 MiB ffmpeg its wheels bundle;
# it runs the system's ffmpeg (`make video` installs Debian's).
$(DEV_STAMP): $(STAMP)
	$(PIP_INSTALL) --no-binary imageio-ffmpeg -e '.[dev,ray,learn,render,live]'
	$(strip_symbols)
	@touch $(DEV_STAMP)

## demo: the thesis' experiments at the quick profile's size (a few minutes; report in $(OUT)/reproduce).
##       `lad demo` does the same and also draws the built-in courses; `make bench` runs the simulator benchmark.
demo: $(STAMP)
	$(BIN)/lad reproduce --profile quick --out $(OUT)/reproduce

## test: layer contracts, lint, and the fast test suite.
test: $(DEV_STAMP) lint browser video ros
	$(BIN)/python -m pytest -q

## test-all: also the slow end-to-end tests.
test-all: $(DEV_STAMP) lint browser video ros
	$(BIN)/python -m pytest -q -m ''

## browser: Debian's chromium for the browser tests (lad serve's pages), installed with apt-get when it is
## missing and this is root on a machine with apt-get; otherwise those tests skip and say why.
browser:
	@if [ ! -x /usr/bin/chromium ] && command -v apt-get >/dev/null 2>&1 && [ "$$(id -u)" = 0 ]; then \
		echo "installing chromium for the browser tests (apt-get)"; \
		(apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null) \
			|| echo "could not install chromium: the browser tests will be skipped"; \
	fi

## video: Debian's ffmpeg for the video test (Gymnasium's RecordVideo through moviepy), installed with apt-get
## when ffmpeg is missing and this is root on a machine with apt-get; otherwise that test skips and says why.
video:
	@if ! command -v ffmpeg >/dev/null 2>&1 && command -v apt-get >/dev/null 2>&1 && [ "$$(id -u)" = 0 ]; then \
		echo "installing ffmpeg for the video test (apt-get)"; \
		(apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
			ffmpeg >/dev/null) || echo "could not install ffmpeg: the video test will be skipped"; \
	fi

## ros: Debian's ROS 1 packages for the ROS nodes' integration tests (lad ros), installed with apt-get when
## roscore is missing and this is root on a machine with apt-get; otherwise those tests skip and say why.
## The nodes run in the venv and find rospy in /usr/lib/python3/dist-packages (lad.apps.ros.rosenv).
ROS_PACKAGES := ros-core python3-rospy python3-rosbag python3-sensor-msgs python3-geometry-msgs python3-nav-msgs \
	python3-tf2-msgs
ros:
	@if [ ! -x /usr/bin/roscore ] && command -v apt-get >/dev/null 2>&1 && [ "$$(id -u)" = 0 ]; then \
		echo "installing ROS 1 for the ROS tests (apt-get)"; \
		(apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
			$(ROS_PACKAGES) >/dev/null) || echo "could not install ROS 1: the ROS tests will be skipped"; \
	fi

lint: $(DEV_STAMP)
	$(BIN)/lint-imports
	$(BIN)/ruff check src tests tools

bench: $(STAMP)
	$(BIN)/lad bench sim

clean:
	rm -rf $(VENV) out .pytest_cache .ruff_cache
