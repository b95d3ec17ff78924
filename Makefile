# The two commands of the README: `make demo` (the main job) and `make test` (the tests).
# Both create or update .venv/ themselves; re-running is cheap when nothing changed.
SHELL := /bin/bash
PY := .venv/bin/python
STAMP := .venv/.sango-installed
SRC_ROOTS := sango_sim sango_grouping sango_policy sango_msgs_py

.PHONY: setup demo test lint ros-build clean

$(STAMP): pyproject.toml
	test -x $(PY) || python3 -m venv .venv
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[dev]'
	# The four source roots on sys.path: a regular package beats the same-named top-level
	# folder, which Python would otherwise import as a namespace package from the repo root.
	printf '%s\n' $(addprefix $(CURDIR)/,$(SRC_ROOTS)) > "$$($(PY) -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')/sango-src.pth"
	touch $(STAMP)

setup: $(STAMP)

demo: $(STAMP)
	.venv/bin/sango demo --episodes 3

lint: $(STAMP)
	.venv/bin/ruff check .
	.venv/bin/ruff format --check .
	.venv/bin/mypy sango_sim/sango_sim sango_grouping/sango_grouping sango_policy/sango_policy \
		--exclude 'nodes|ros_|cli|node_observation'

ros-build: $(STAMP)
	bash ros_ws/build.sh

test: $(STAMP) lint ros-build
	.venv/bin/python -m pytest -q

clean:
	rm -rf ros_ws/build ros_ws/install ros_ws/log
