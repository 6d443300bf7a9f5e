# The two commands of the README: `make run` (main demo) and `make test` (whole test suite).
# Both create/update the virtualenv .venv/ first (scripts/setup_env.sh; fast when nothing changed).
PY := .venv/bin/python
export ROS_AUTOMATIC_DISCOVERY_RANGE ?= LOCALHOST
export RMW_IMPLEMENTATION ?= rmw_fastrtps_cpp
# 6x6 LAPACK calls are slower and erratic with threaded OpenBLAS on a loaded 2-core machine.
export OPENBLAS_NUM_THREADS ?= 1
# The demo and the reproduction run on the DDS domain DEMO_DOMAIN: an exported ROS_DOMAIN_ID if
# there is one (your own graph's domain), else 230, outside the range the tests use (10-209), so
# that they never cross-talk with tests or other ROS graphs on this machine. Override with
# `make run DEMO_DOMAIN=<id>`.
DEMO_DOMAIN ?= $(or $(ROS_DOMAIN_ID),230)

.PHONY: venv run test test-long bench reproduce smoke clean

venv:
	@scripts/setup_env.sh

# The main demo: the paper's setpoint 4 (step at T/2), 40 s through the three nodes over DDS,
# recorded and analysed (out/demo/: bag, metrics.json, report.md, plots, animation.gif and .mp4).
# Timings: README.md, "The two commands".
run: venv
	rm -rf out/demo
	ROS_DOMAIN_ID=$(DEMO_DOMAIN) .venv/bin/brachiation-run setpoint_4 --out out/demo

# All paper experiments (Tables 1-3, figures): out/reproduce/report.md (timing: README.md, Results).
reproduce: venv
	ROS_DOMAIN_ID=$(DEMO_DOMAIN) .venv/bin/brachiation-reproduce --out out/reproduce --executor events

smoke: venv
	$(PY) -m brachiation_common.smoke

# The suite over both cores (pytest-xdist): two worker processes, each test on a DDS domain of its
# own (conftest.py locks them). The tests marked slow are collected first and handed out one at a
# time to whichever worker is free (--maxschedchunk 1), so the long DDS/build tests overlap each
# other and the short ones fill in at the end. The few tests marked realtime (nodes in real time:
# they need wall-clock progress) run after that, alone. REALTIME_BESIDE=1 runs them beside the
# parallel part in a third pytest process instead (62 s saved on the idle machine), but then
# they share the CPU with the workers: with two outside busy loops too, test_viz_cli's in-process
# real-time loop stayed degraded and failed; niced workers (nice 10) beside outside load ran the
# suite about 5x slower. So the default stays the serial phase.
# TEST_WORKERS=0: all of it serially, in one process.
TEST_WORKERS ?= 2
REALTIME_BESIDE ?= 0
# PYTEST_ARGS: extra pytest options for both parts, e.g. PYTEST_ARGS=--durations=30.
PYTEST_ARGS ?=
REALTIME_LOG := .pytest-realtime.log
test: venv
	@rc=0; rt=; \
	if [ "$(REALTIME_BESIDE)" = 1 ]; then \
	  $(PY) -m pytest test -m 'realtime and not long' $(PYTEST_ARGS) > $(REALTIME_LOG) 2>&1 & rt=$$!; \
	fi; \
	$(PY) -m pytest test -n $(TEST_WORKERS) --dist load --maxschedchunk 1 \
	  -m 'not realtime and not long' $(PYTEST_ARGS) || rc=$$?; \
	if [ -n "$$rt" ]; then \
	  wait $$rt || rc=$$?; echo "== the realtime tests (run beside the others)"; \
	  cat $(REALTIME_LOG); rm -f $(REALTIME_LOG); \
	else \
	  $(PY) -m pytest test -m 'realtime and not long' $(PYTEST_ARGS) || rc=$$?; \
	fi; \
	exit $$rc

# The tests marked long (minutes of optimisation each: a planned RicMonk swing), not in `make test`.
test-long: venv
	$(PY) -m pytest test -m long $(PYTEST_ARGS)

bench: venv
	@for b in bench/bench_*.py; do echo "== $$b"; $(PY) $$b || exit 1; done

clean:
	rm -rf .venv build install log out
