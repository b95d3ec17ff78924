"""ament_python needs a setup.py; the metadata is in setup.cfg."""

from setuptools import setup

setup()
