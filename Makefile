# manip_dynamics on the pip path: a virtualenv with ROS 2 Jazzy wheels, Pinocchio and
# example-robot-data from PyPI. No ROS installation needed.
#   make run              the live demo: dynamics_node on the Panda config, a demo joint-state
#                         source and a live terminal view; Ctrl-C stops all (ROBOT=ur5: UR5)
#   make node             only dynamics_node on config/$(ROBOT).yaml
#   make plot             write dynamics_$(ROBOT).png: tau split into its terms, and the energies
#   make test             the whole test suite but the linters (make lint); TESTS=<paths or
#                         node ids> runs only those,
#                         e.g. make test TESTS=test/core/test_terms.py (doc/contributing.md)
#   make test-core        the tests that need no ROS (core, tools), with ROS unimportable
#   make lint             flake8, pep257, copyright and xmllint tests, then mypy (setup.cfg)
#   make terms            print the dynamic terms of $(ROBOT) at a sample state
#   make identify         identification with no robot: excite, record and identify a simulated
#                         arm whose dynamics differ from config/$(ROBOT).yaml (~2 min; identify_$(ROBOT)/)
#   make bench            benchmarks, ~6 min: writes BENCHMARKS.md (BENCH_ARGS=--quick: ~2 min)
#   make docs             regenerate the generated parts of the docs (parameters, interface)
#                         and config/reference.yaml

PYTHON ?= $(shell for p in python3.12 python3.11 python3; do \
            if $$p -c 'import sys; sys.exit(sys.version_info[:2] not in ((3, 11), (3, 12)))' >/dev/null 2>&1; then echo $$p; break; fi; done)
VENV ?= .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
ROBOT ?= panda
CONFIG ?= config/$(ROBOT).yaml
PYTEST_ARGS ?=
#: What `make test` runs: paths or pytest node ids (test/x.py::test_y), space-separated.
#: The linters' tests are `make lint`'s (CI runs both).
LINT_TESTS := test/test_flake8.py test/test_pep257.py test/test_copyright.py test/test_xmllint.py
TESTS ?= test $(foreach t,$(LINT_TESTS),--ignore=$(t))
#: Test processes in parallel (pytest-xdist; one file stays in one process): the 2 cores.
#: JOBS=1 runs them one after the other in this process.
JOBS ?= 2
#: What `make test-core` runs: the tests that need no rclpy and no DDS (the tools' tests
#: that start nodes or build messages left out).
CORE_TESTS ?= test/core test/identification test/tools test/node/test_resets.py \
    test/node/test_estimators.py --ignore=test/tools/test_arguments.py \
    --ignore=test/tools/test_dynamics_trajectory.py --ignore=test/tools/test_excitation_tool.py \
    --ignore=test/tools/test_identify.py --ignore=test/tools/test_plot_record.py \
    --deselect=test/identification/test_excitation.py::test_file_is_a_joint_trajectory_message
# Keep DDS discovery on this machine.
export ROS_AUTOMATIC_DISCOVERY_RANGE ?= LOCALHOST
export RCUTILS_COLORIZED_OUTPUT ?= 0

.PHONY: venv run node plot test test-core terms lint docs clean identify

venv: $(STAMP)

$(STAMP): requirements.txt setup.py setup.cfg package.xml
	@if [ -z "$(PYTHON)" ]; then echo 'make: need python3.11 or python3.12 (ROS 2 Jazzy wheels exist for those only)' >&2; exit 1; fi
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -r requirements.txt
	$(BIN)/python -m pip install --quiet --no-deps -e .
	touch $(STAMP)

run: $(STAMP)
	$(BIN)/dynamics_demo --robot $(ROBOT)

node: $(STAMP)
	$(BIN)/dynamics_node --ros-args --params-file $(CONFIG)

plot: $(STAMP)
	$(BIN)/dynamics_plot --robot $(ROBOT) --output dynamics_$(ROBOT).png

terms: $(STAMP)
	$(BIN)/dynamics_terms --robot $(ROBOT)

identify: $(STAMP)
	$(BIN)/python -m manip_dynamics.demo.identify_loop --config $(CONFIG) --output-dir identify_$(ROBOT)

test: $(STAMP)
	$(BIN)/python -m pytest $(TESTS) $(if $(filter-out 1,$(JOBS)),-n $(JOBS) --dist loadfile) $(PYTEST_ARGS)

test-core: $(STAMP)
	$(BIN)/python -m pytest --no-ros $(CORE_TESTS) $(PYTEST_ARGS)

# Not part of `make test`: timing needs a quiet machine and minutes.
BENCH_ARGS ?=
.PHONY: bench
bench: $(STAMP)
	BENCH_COMMAND='make bench$(if $(BENCH_ARGS), BENCH_ARGS="$(BENCH_ARGS)")' $(BIN)/python -m bench.run $(BENCH_ARGS)

docs: $(STAMP)
	$(BIN)/python -m manip_dynamics.node.parameter_docs --table doc/parameters.md \
	    --reference config/reference.yaml
	$(BIN)/python -m manip_dynamics.node.interface_docs --summary README.md \
	    --details doc/interface.md

lint: $(STAMP)
	$(BIN)/python -m pytest $(LINT_TESTS)
	$(BIN)/python -m mypy manip_dynamics

clean:
	rm -rf $(VENV) build install log .pytest_cache .mypy_cache dynamics_*.png identify_*
