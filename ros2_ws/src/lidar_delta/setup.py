"""Metadata, entry points and data files are in setup.cfg."""

from setuptools import setup

setup()
