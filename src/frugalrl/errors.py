"""The exceptions frugalrl raises on bad input (SPEC §10).

Every error is a :class:`FrugalError`; subclasses say what kind of problem it is, and also derive
from the built-in exception a caller would naturally catch (``ValueError``, ``OSError``), so
``except ValueError`` keeps working. Messages name the problem and, where there is one, the fix.
"""

from __future__ import annotations

__all__ = [
    "ConfigError",
    "DataFormatError",
    "EmptyDataError",
    "FrugalError",
    "IllConditionedError",
    "InfeasibleError",
    "NonFiniteError",
    "NotStabilizableError",
    "OutputError",
    "ParameterError",
    "ShapeError",
]


class FrugalError(Exception):
    """Base class of every error raised by frugalrl on bad input or an unsolvable problem."""


class ShapeError(FrugalError, ValueError):
    """An array has the wrong number of dimensions or the wrong size along one of them."""


class NonFiniteError(FrugalError, ValueError):
    """An array holds NaN or infinite values where finite numbers are required."""


class EmptyDataError(FrugalError, ValueError):
    """A dataset, batch or set of states is empty where at least one row is required."""


class ParameterError(FrugalError, ValueError):
    """A scalar or hyperparameter is outside its valid range (e.g. a discount outside [0, 1))."""


class NotStabilizableError(FrugalError, ValueError):
    """A linear system (A, B) cannot be stabilized, so the LQG problem has no finite solution."""


class IllConditionedError(FrugalError, ValueError):
    """A linear system to be solved is rank deficient or too ill-conditioned to trust."""


class InfeasibleError(FrugalError, ValueError):
    """An optimization problem has no feasible point, or is unbounded."""


class DataFormatError(FrugalError, OSError):
    """A file is corrupt, truncated, of an unknown format version, or does not match what it is
    loaded for."""


class OutputError(FrugalError, OSError):
    """An output file or folder cannot be written: no space left, no permission, a file in the
    way of a folder, or an output folder already used by another run."""


class ConfigError(FrugalError, ValueError):
    """A configuration has an unknown field, a value of the wrong type, or conflicting values."""
