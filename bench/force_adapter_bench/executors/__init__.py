"""Where a graph's stages run: `LocalExecutor` (threads on this machine) or `RayExecutor` (a Ray cluster)."""

from .base import Executor
from .local import LocalExecutor

__all__ = ["Executor", "LocalExecutor"]
