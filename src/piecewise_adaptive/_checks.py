"""Input checks shared by the modules: each raises our own error naming the value and what is valid."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TypeVar

import numpy as np
from numpy.typing import ArrayLike

from piecewise_adaptive._typing import FloatArray
from piecewise_adaptive.errors import ConfigError, ShapeError, UnknownNameError

_S = TypeVar("_S", bound=str)


#: dtype kinds read as real numbers: floats, signed and unsigned integers, and objects (Fraction, Decimal), which are
#: converted one by one; not bools, complex numbers, dates, durations or text
_REAL_KINDS = frozenset("fiuO")


#: what a NumPy dtype kind that is not a real number holds, in words
_KIND_NAMES = {"b": "true/false values", "c": "complex numbers", "M": "dates", "m": "time spans", "U": "text",
               "S": "bytes", "V": "records"}


def real(value: ArrayLike, what: str, expected: str = "numbers") -> FloatArray:
    """``value`` as a new float array, or ConfigError for what is not real numbers: bools, complex numbers (NumPy
    would drop the imaginary part with a warning), dates, text, and masked entries (a masked array's mask would be
    dropped, its hidden values used)."""
    if isinstance(value, np.ma.MaskedArray) and np.ma.is_masked(value):
        data = np.asarray(value.data, dtype=object)
        data[np.ma.getmaskarray(value)] = None
        shown = data.tolist()
        raise ConfigError(what, shown, f"{expected} (masked entries hold no value: fill or drop them)")
    try:
        raw = np.asarray(value)
    except (TypeError, ValueError) as error:  # ragged lists
        raise ConfigError(what, value, expected) from error
    if raw.dtype.kind not in _REAL_KINDS:
        kind = _KIND_NAMES.get(raw.dtype.kind, "values")
        raise ConfigError(what, value, f"{expected} (real ones, not {kind}: NumPy dtype {raw.dtype})")
    if raw.dtype.kind == "O":
        entries = list(raw.flat)
        found = [name for name, hit in (("None", any(x is None for x in entries)),
                                        ("True or False", any(isinstance(x, (bool, np.bool_)) for x in entries)))
                 if hit]
        if found:
            raise ConfigError(what, value, f"{expected} (real ones, not {' or '.join(found)})")
    try:
        out: FloatArray = np.array(raw, dtype=float)
    except (TypeError, ValueError, OverflowError) as error:  # objects that are not numbers, or beyond a float's range
        raise ConfigError(what, value, expected) from error
    return out


def array(value: ArrayLike, what: str) -> FloatArray:
    """A finite float array, or ConfigError."""
    out = real(value, what)
    if not np.all(np.isfinite(out)):
        raise ConfigError(what, value, "finite numbers")
    return out


def vector(value: ArrayLike, n: int, what: str) -> FloatArray:
    """A finite float vector of length n."""
    out = array(value, what)
    if out.shape != (n,):
        raise ShapeError(what, out.shape, (n,))
    return out


def scalar(value: object, what: str) -> float:
    """A finite float."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise ConfigError(what, value, "a number")
    out = float(value)
    if not math.isfinite(out):
        raise ConfigError(what, value, "a finite number")
    return out


def positive(value: object, what: str) -> float:
    out = scalar(value, what)
    if out <= 0.0:
        raise ConfigError(what, value, "a number > 0")
    return out


def nonnegative(value: object, what: str) -> float:
    out = scalar(value, what)
    if out < 0.0:
        raise ConfigError(what, value, "a number >= 0")
    return out


def diagonal_gain(value: ArrayLike, n: int, what: str) -> FloatArray:
    """A positive gain given as a scalar or an n-vector, returned as an n-vector."""
    out = array(value, what)
    if out.ndim == 0:
        out = np.full(n, float(out))
    if out.shape != (n,):
        raise ShapeError(what, out.shape, f"a number or shape ({n},)")
    if np.any(out <= 0.0):
        raise ConfigError(what, value, "positive entries")
    return out


def spd_matrix(value: ArrayLike, n: int, what: str) -> FloatArray:
    """A symmetric positive-definite n×n matrix given as a scalar, an n-vector (diagonal) or a matrix."""
    out = array(value, what)
    if out.ndim == 0:
        out = float(out) * np.eye(n)
    elif out.ndim == 1:
        if out.shape != (n,):
            raise ShapeError(what, out.shape, f"a number, shape ({n},) or ({n}, {n})")
        out = np.diag(out)
    if out.shape != (n, n):
        raise ShapeError(what, out.shape, f"a number, shape ({n},) or ({n}, {n})")
    if not np.allclose(out, out.T, rtol=0.0, atol=1e-12 * max(1.0, float(np.abs(out).max()))):
        raise ConfigError(what, value, "a symmetric matrix")
    if np.linalg.eigvalsh(out).min() <= 0.0:
        raise ConfigError(what, value, "a positive-definite matrix")
    return out


def inertia_matrix(value: ArrayLike | None, what: str) -> FloatArray:
    """A rotational inertia [kg·m²] about the centre of mass: None (zero), 3 principal values or 3×3."""
    if value is None:
        return np.zeros((3, 3))
    out = array(value, what)
    if out.shape == (3,):
        out = np.diag(out)
    if out.shape != (3, 3):
        raise ShapeError(what, out.shape, "None, shape (3,) or (3, 3)")
    problem = inertia_problem(out)
    if problem:
        raise ConfigError(what, value, f"a physical inertia ({problem})")
    return out


def mode_index(mode: object, names: list[str]) -> int:
    """Index of a mode given by name or index, or UnknownNameError listing the valid ones."""
    if isinstance(mode, (int, np.integer)) and not isinstance(mode, bool):
        if 0 <= int(mode) < len(names):
            return int(mode)
        raise UnknownNameError("mode index", mode, [f"{i} ({name})" for i, name in enumerate(names)])
    if not isinstance(mode, str) or mode not in names:  # (an array is neither a name nor an index)
        raise UnknownNameError("mode", mode, names)
    return names.index(str(mode))


def choice(value: object, options: Sequence[_S], what: str) -> _S:
    """``value`` if it is one of ``options`` (a Literal's arguments), else UnknownNameError listing them."""
    for option in options:
        if value == option:
            return option
    raise UnknownNameError(what, value, options)


def inertia_problem(matrix: FloatArray) -> str | None:
    """Why a rotational inertia [kg·m²] about the centre of mass is not physical, or None if it is.

    The rules: symmetric, positive semidefinite, and principal moments obeying the triangle
    inequality (each at most the sum of the other two), the condition for a real mass distribution.
    """
    if not np.isfinite(matrix).all():  # eigvalsh would raise, or overflow and accept
        return f"inertia {matrix.tolist()} is not finite"
    scale = max(float(np.abs(matrix).max()), 1e-300)
    if not np.allclose(matrix, matrix.T, rtol=0.0, atol=1e-12 * scale):
        return f"inertia {matrix.tolist()} is not symmetric"
    moments = np.linalg.eigvalsh(0.5 * matrix + 0.5 * matrix.T)  # no overflow near the largest float
    tol = 1e-9 * scale
    if moments[0] < -tol:
        return f"inertia has a negative principal moment {moments[0]:.3g} kg·m² (it must be positive semidefinite)"
    a, b, c = moments
    if c - a > b + tol:  # c > a + b, without overflow
        return (f"principal moments {a:.4g}, {b:.4g}, {c:.4g} kg·m² violate the triangle inequality "
                f"({c:.4g} > {a:.4g} + {b:.4g}): no mass distribution has them")
    return None


def limits(value: ArrayLike | None, n: int, what: str) -> FloatArray:
    """n positive limits from one number or n (None or inf: none), or our error naming ``what``."""
    given = np.inf if value is None else real(value, what)
    if np.shape(given) not in ((), (n,)):
        raise ShapeError(what, np.shape(given), (n,))
    out: FloatArray = np.broadcast_to(given, (n,)).astype(float)
    if not (out > 0.0).all():
        raise ConfigError(what, out.tolist(), "positive numbers (inf: no limit)")
    return out


def count(value: object, what: str) -> int:
    """A whole number ≥ 1 (a number of joints, of samples...), or ConfigError naming ``what``."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise ConfigError(what, value, "a whole number >= 1")
    return int(value)
