"""The package version: one source, read by setuptools (pyproject.toml) and by every file a run writes."""

__version__ = "0.2.0"
