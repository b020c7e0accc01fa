"""``compile_model``: LeRobot's flow-matching models compile their ``sample_actions`` and ``forward`` in
their constructor, as instance attributes, which would shadow the methods of a class swapped in later."""

from __future__ import annotations

import contextlib
from collections.abc import Iterator

import torch
from torch import nn

COMPILED_METHODS = ("sample_actions", "forward")


def compile_methods(model: nn.Module, config) -> None:
    """With ``config.compile_model``, ``model``'s methods compiled with ``config.compile_mode``, as
    LeRobot's model constructors do."""
    if getattr(config, "compile_model", False):
        for name in COMPILED_METHODS:
            method = getattr(type(model), name).__get__(model)
            setattr(model, name, torch.compile(method, mode=config.compile_mode))


@contextlib.contextmanager
def compiled_again(model: nn.Module, config) -> Iterator[None]:
    """Around a change of ``model``'s class: the compiled methods of the old class are dropped before it,
    and those of the new class compiled after it (with ``config.compile_model``)."""
    for name in COMPILED_METHODS:
        model.__dict__.pop(name, None)
    yield
    compile_methods(model, config)
