# The two commands of the README: `make demo` (the main job) and `make test` (the tests).
# Both create or update .venv/ themselves; re-running is cheap when nothing changed.
SHELL := /bin/bash
PY := .venv/bin/python
STAMP := .venv/.sango-installed
# Every Python package of the repository, bottom of the graph first (README, "Layout").
PACKAGES := sango_sim sango_grouping sango_policy sango_msgs_py \
	ros_ws/src/sango_sim ros_ws/src/sango_grouping ros_ws/src/sango_policy ros_ws/src/sango_tools
# Their import packages (what mypy checks: every module, nodes and CLI included).
MODULES := sango_sim/sango_sim sango_grouping/sango_grouping sango_policy/sango_policy \
	sango_msgs_py/sango_msgs_py ros_ws/src/sango_sim/sango_sim_ros \
	ros_ws/src/sango_grouping/sango_grouping_ros ros_ws/src/sango_policy/sango_policy_ros \
	ros_ws/src/sango_tools/sango_tools
METADATA := $(wildcard $(addsuffix /pyproject.toml,$(PACKAGES)) $(addsuffix /setup.cfg,$(PACKAGES)))
ROS_ENV := . ros_ws/install/setup.bash &&

.PHONY: setup demo test lint ros-build clean

$(STAMP): $(METADATA) requirements-dev.txt requirements-ros.txt constraints.txt
	test -x $(PY) || python3 -m venv .venv
	$(PY) -m pip install --quiet --upgrade pip
	# constraints.txt: the exact releases everything was checked with (its header says why).
	$(PY) -m pip install --quiet -c constraints.txt -r requirements-ros.txt -r requirements-dev.txt \
		$(addprefix -e ,$(PACKAGES))
	# Compile every numba kernel once now (~16 s on a cold cache), so the first node start,
	# eval or training run after an install does not (README, "First start").
	$(PY) -m sango_tools.warmup
	touch $(STAMP)

setup: $(STAMP)

ros-build: $(STAMP)
	bash ros_ws/build.sh

demo: ros-build
	$(ROS_ENV) .venv/bin/sango demo --episodes 3

lint: $(STAMP)
	.venv/bin/ruff check .
	.venv/bin/ruff format --check .
	.venv/bin/mypy $(MODULES)

test: $(STAMP) lint ros-build
	$(ROS_ENV) .venv/bin/python -m pytest -q

clean:
	rm -rf ros_ws/build ros_ws/install ros_ws/log
