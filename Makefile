# One command each: `make run` (Case 1, adaptive law, embedded bus) and `make test` (everything CI runs).
PYTHON ?= python3
VENV   ?= .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.PHONY: run test test-host test-vcan lint paper bench clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[dev]'
	touch $(STAMP)

run: $(STAMP)
	$(VENV)/bin/hil run scenarios/case1.yaml --law adaptive --out out/case1-adaptive

paper: $(STAMP)
	$(VENV)/bin/hil paper --out out/paper

bench: $(STAMP)
	$(VENV)/bin/hil bench --out out/bench.json

lint: $(STAMP)
	$(VENV)/bin/ruff check .

test-host: $(STAMP)
	$(VENV)/bin/ruff check .
	$(PY) -m pytest -m "not vcan" -q

# The vcan suite runs on a real SocketCAN vcan0: natively when the kernel has vcan, else inside
# user-mode Linux (qemu as fallback) booted by .ci/vcan/with-vcan. With CI=true it must run.
test-vcan: $(STAMP)
	HIL_REQUIRE_VCAN=$${HIL_REQUIRE_VCAN:-$$([ "$$CI" = true ] && echo 1 || echo 0)} \
	    .ci/vcan/with-vcan $(PY) -m pytest -m vcan -q -p no:cacheprovider tests/vcan

test: test-host test-vcan

clean:
	rm -rf $(VENV) out build *.egg-info
