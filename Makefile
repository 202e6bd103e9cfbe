# One command each: `make run` (Case 1, adaptive law, embedded bus) and `make test` (everything CI runs).
PYTHON ?= python3
VENV   ?= .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.PHONY: setup run test test-host test-vcan test-docker test-mf4 lint paper bench figures model clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[dev,cluster]'
	touch $(STAMP)

setup: $(STAMP)

# MF4 logs need asammdf (the extra mf4), which python-can imports in every `import can` once installed
# (about 1.5 s): the MF4 tests run in .venv-mf4, which adds asammdf on top of .venv (site.addsitedir).
MF4_VENV := .venv-mf4
MF4_STAMP := $(MF4_VENV)/.installed
$(MF4_STAMP): $(STAMP)
	$(PY) -m venv --clear $(MF4_VENV)
	$(MF4_VENV)/bin/python -c 'import site, sys, sysconfig; \
	    open(sysconfig.get_path("purelib") + "/_hil_overlay.pth", "w").write( \
	    "import site; site.addsitedir(%r)\n" % sys.argv[1])' "$$($(PY) -c 'import sysconfig; print(sysconfig.get_path("purelib"))')"
	$(MF4_VENV)/bin/python -m pip install --quiet 'asammdf>=7'
	touch $(MF4_STAMP)

test-mf4: $(MF4_STAMP)
	HIL_REQUIRE_MF4=1 $(MF4_VENV)/bin/python -m pytest -q -p no:cacheprovider tests/transport/test_logfile.py \
	    tests/bench/test_mf4.py

run: $(STAMP)
	$(VENV)/bin/hil run scenarios/case1.yaml --law adaptive --out out/case1-adaptive

paper: $(STAMP)
	$(VENV)/bin/hil paper --out out/paper

bench: $(STAMP)
	$(VENV)/bin/hil bench --out out/bench.json

# The controller's default model, regenerated from a fresh sweep of the default engine (about 3 min).
model: $(STAMP)
	$(PY) -m bench.calibration.sweep --points 288 --seed 0 --out out/sweep-default
	$(PY) -m bench.calibration.fit out/sweep-default --out controller/models/default.yaml --holdout 0.2 --seed 0

# Every figure of the README's Figures section (about 25 min on 2 cores; hil bench on vcan0 is separate,
# see the README): the paper's cases and studies on the default engine, the paper's cases on each
# variant, their comparison, the plant's speed, and the hub timing figures.
figures: $(STAMP)
	$(VENV)/bin/hil sweep --points 288 --seed 0 --out out/sweep
	$(VENV)/bin/hil calibrate out/sweep --out out/model-refit.yaml
	$(VENV)/bin/hil paper --out out/paper --studies --sweep out/sweep
	$(VENV)/bin/hil paper --engine worn-injectors --out out/paper-worn-injectors
	$(VENV)/bin/hil paper --engine large-spread --out out/paper-large-spread
	$(VENV)/bin/hil compare out/paper out/paper-worn-injectors out/paper-large-spread \
	    --labels maxxforce13,worn-injectors,large-spread > out/compare.md
	for law in adaptive feedforward pid hybrid; do \
	    $(VENV)/bin/hil run scenarios/cycle-synthetic.yaml --law $$law --in-process --out out/cycle-$$law; done
	$(PY) -m bench.cycle_score out/cycle-adaptive out/cycle-feedforward out/cycle-pid out/cycle-hybrid \
	    > out/cycle-score.md
	$(VENV)/bin/hil campaign scenarios/campaigns/robustness-200.yaml --out out/robust-200 --workers 2
	$(VENV)/bin/hil campaign scenarios/campaigns/speed-24.yaml --out out/speed-w1 --workers 1 --no-report
	$(VENV)/bin/hil campaign scenarios/campaigns/speed-24.yaml --out out/speed-w2 --workers 2 --no-report
	$(PY) benchmarks/bench_plant.py --seconds 20 > out/bench-plant.txt
	$(VENV)/bin/hil bench --transport hub --out out/bench-1.json
	$(VENV)/bin/hil bench --transport hub --out out/bench-2.json
	$(PY) -m bench.perf.agree out/bench-1.json out/bench-2.json > out/bench-agree.md || true

lint: $(STAMP)
	$(VENV)/bin/ruff check .

test-host: $(STAMP)
	$(VENV)/bin/ruff check .
	$(PY) -m pytest -m "not vcan and not docker" -q

# The vcan suite runs on a real SocketCAN vcan0: natively when the kernel has vcan, else inside
# user-mode Linux (qemu as fallback) booted by .ci/vcan/with-vcan. With CI=true it must run.
# Then the interactive-tools check once more with HIL_VCAN_TTY=1 (the command on a pseudo-terminal).
test-vcan: $(STAMP)
	HIL_REQUIRE_VCAN=$${HIL_REQUIRE_VCAN:-$$([ "$$CI" = true ] && echo 1 || echo 0)} \
	    .ci/vcan/with-vcan $(PY) -m pytest -m vcan -q -p no:cacheprovider tests/vcan
	HIL_VCAN_TTY=1 HIL_REQUIRE_VCAN=$${HIL_REQUIRE_VCAN:-$$([ "$$CI" = true ] && echo 1 || echo 0)} \
	    .ci/vcan/with-vcan $(PY) -m pytest -m vcan -q -p no:cacheprovider tests/vcan/test_vcan_tty.py

# docker compose for real (tests/test_compose.py): .ci/docker/start-dockerd gets a Docker engine (apt-get
# install docker.io docker-compose mmdebstrap when missing; host network only), .ci/docker/build-image the
# image from a Debian base and wheels built here. With CI=true it must run.
test-docker: $(STAMP)
	HIL_REQUIRE_DOCKER=$${HIL_REQUIRE_DOCKER:-$$([ "$$CI" = true ] && echo 1 || echo 0)} \
	    $(PY) -m pytest -m docker -q -p no:cacheprovider tests/test_compose.py

test: test-host test-mf4 test-vcan test-docker

clean:
	rm -rf $(VENV) $(MF4_VENV) out build *.egg-info
