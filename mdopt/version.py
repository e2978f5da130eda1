"""mdopt's version, apart from ``__init__.py`` so that the modules it re-exports read it without importing it back."""

__version__ = "0.1.0"
