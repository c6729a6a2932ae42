# manip_dynamics on the pip path: a virtualenv with ROS 2 Jazzy wheels, Pinocchio and
# example-robot-data from PyPI. No ROS installation needed.
#   make run              dynamics_node on the Panda config (ROBOT=ur5 for the UR5)
#   make test             the whole test suite
#   make terms            print the dynamic terms of $(ROBOT) at a sample state

PYTHON ?= $(shell for p in python3.12 python3.11 python3; do \
            if $$p -c 'import sys; sys.exit(sys.version_info[:2] not in ((3, 11), (3, 12)))' >/dev/null 2>&1; then echo $$p; break; fi; done)
VENV ?= .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
ROBOT ?= panda
CONFIG ?= config/$(ROBOT).yaml
PYTEST_ARGS ?=
# Keep DDS discovery on this machine.
export ROS_AUTOMATIC_DISCOVERY_RANGE ?= LOCALHOST
export RCUTILS_COLORIZED_OUTPUT ?= 0

.PHONY: venv run test terms lint clean

venv: $(STAMP)

$(STAMP): requirements.txt setup.py setup.cfg package.xml
	@if [ -z "$(PYTHON)" ]; then echo 'make: need python3.11 or python3.12 (ROS 2 Jazzy wheels exist for those only)' >&2; exit 1; fi
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -r requirements.txt
	$(BIN)/python -m pip install --quiet --no-deps -e .
	touch $(STAMP)

run: $(STAMP)
	$(BIN)/dynamics_node --ros-args --params-file $(CONFIG)

terms: $(STAMP)
	$(BIN)/dynamics_terms --robot $(ROBOT)

test: $(STAMP)
	$(BIN)/python -m pytest test $(PYTEST_ARGS)

lint: $(STAMP)
	$(BIN)/python -m pytest test/test_flake8.py test/test_pep257.py test/test_copyright.py test/test_xmllint.py

clean:
	rm -rf $(VENV) build install log .pytest_cache
