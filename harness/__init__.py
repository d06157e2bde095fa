"""alvap harness: ctypes binding, closed-loop runner, metrics, plots, CLI."""

__all__ = ["__version__"]
__version__ = "1.0.0"
