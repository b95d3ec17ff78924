"""ROS tests start real processes on a 2-core machine; a timing miss there is retried once
(pytest-rerunfailures) and the retry is reported in the summary, never hidden."""

import pytest


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    for item in items:
        if "tests/ros/" in str(item.fspath).replace("\\", "/"):
            item.add_marker(pytest.mark.flaky(reruns=1, reruns_delay=1))
