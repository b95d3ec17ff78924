"""Core modules must import without ROS: rclpy and every *_msgs package made unimportable."""

import subprocess
import sys
import textwrap

CHECK = textwrap.dedent(
    """
    import importlib, pkgutil, sys

    class NoRos:
        def find_spec(self, name, path=None, target=None):
            root = name.split(".")[0]
            if root == "rclpy" or root.endswith("_msgs") or root.endswith("_srvs"):
                raise ImportError(f"{name} is blocked in this test")
            return None

    sys.meta_path.insert(0, NoRos())
    n = 0
    for pkg in ("sango_sim", "sango_grouping", "sango_policy"):
        mod = importlib.import_module(pkg)
        for info in pkgutil.walk_packages(mod.__path__, pkg + "."):
            importlib.import_module(info.name)
            n += 1
    assert "rclpy" not in sys.modules
    print(n)
    """
)


def test_core_imports_without_rclpy() -> None:
    r = subprocess.run([sys.executable, "-c", CHECK], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert int(r.stdout.strip()) >= 25
