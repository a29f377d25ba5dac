"""A compiled law's kernels kept out of its pickles and copies: C++ objects, dropped when the law is pickled or
deep-copied and built again on load as its ``__init__`` builds them (``native``'s builders), the learner's and the
detector's compiled pieces with them. A copy runs on the core its original ran on (Python's where the loading
process has no core, or chose Python), and so steps as the original does."""

from __future__ import annotations

from typing import Any

from piecewise_adaptive import native

#: the law's attributes that hold its kernels (None where Python runs it)
KERNELS = ("_native", "_native_learning", "_native_detecting")


class CompiledKernels:
    """The kernels of a law whose ``kernel_spec`` names the class and singular ratio ``native``'s builders take."""

    def kernel_spec(self) -> tuple[type, float]:  # pragma: no cover  (each law's own)
        raise NotImplementedError

    def build_kernels(self) -> None:
        """The law's compiled kernels (plain, with the learner, detecting), each None where Python runs it."""
        base, ratio = self.kernel_spec()
        law: Any = self
        self._native = native.law_kernel(law, base, ratio)
        self._native_learning = native.learning_kernel(law, base, ratio)
        self._native_detecting = native.detecting_kernel(law, base, ratio)

    def __getstate__(self) -> dict[str, object]:  # (each kernel as whether the law had it)
        return {**self.__dict__, **{name: self.__dict__.get(name) is not None for name in KERNELS}}

    def __setstate__(self, state: dict[str, object]) -> None:
        compiled = any(state.get(name) for name in KERNELS)
        self.__dict__.update(state, **dict.fromkeys(KERNELS))
        if compiled:
            self.build_kernels()
