"""ament_python build for colcon; the venv install uses the root pyproject.toml."""

from pathlib import Path

from setuptools import find_packages, setup

PACKAGE = "sango_msgs_py"
HERE = Path(__file__).parent


def _share(subdir: str) -> list[tuple[str, list[str]]]:
    """Install every file under HERE/subdir into share/PACKAGE/subdir, keeping the tree."""
    root = HERE / subdir
    if not root.is_dir():
        return []
    out: dict[str, list[str]] = {}
    for path in sorted(root.rglob("*")):
        if path.is_file():
            rel = path.relative_to(HERE)
            out.setdefault(f"share/{PACKAGE}/{rel.parent}", []).append(str(rel))
    return list(out.items())


setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(include=[PACKAGE, f"{PACKAGE}.*"]),
    package_data={"": ["*.png", "*.yaml", "*.zip", "*.json"]},
    include_package_data=True,
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        *_share("launch"),
        *_share("config"),
    ],
    install_requires=["setuptools"],
    zip_safe=False,
    maintainer="SANGO team",
    maintainer_email="sango@example.org",
    description="Topic names, QoS, frames and message <-> core conversions for SANGO",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [],
    },
)
