"""Compiled models shared by the points of a study on one worker."""

from __future__ import annotations

from collections.abc import Callable, Hashable
from typing import Any

from ..model import Model


class CompiledModels:
    """The models of `factory`, compiled once per distinct set of options and kept.

    Return one from a study's ``setup`` so that each worker compiles each variant once::

        def setup():
            return CompiledModels(lambda motor: swing_circuit(SwingCase(motor=motor)))

        def evaluate(models, point):
            model = models.get(motor=point["motor"])

    `factory(**options)` returns a `System` (compiled here) or a compiled `Model`.
    `compile_seconds` holds the time spent compiling per option set [s].
    """

    def __init__(self, factory: Callable[..., Any]) -> None:
        self.factory = factory
        self._models: dict[Hashable, Model] = {}
        self.compile_seconds: dict[Hashable, float] = {}

    def get(self, **options: Hashable) -> Model:
        import time

        key = tuple(sorted(options.items()))
        if key not in self._models:
            start = time.perf_counter()
            built = self.factory(**options)
            self._models[key] = built if isinstance(built, Model) else built.compile()
            self.compile_seconds[key] = time.perf_counter() - start
        return self._models[key]

    def __len__(self) -> int:
        return len(self._models)


__all__ = ["CompiledModels"]
