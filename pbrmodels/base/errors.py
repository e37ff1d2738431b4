"""Errors a user can act on, reported by the CLI as one line.

:class:`UserError` is the one exception type for mistakes a user can fix:
bad input, an unusable output path, a plan too large for the machine.
:func:`pbrmodels.shell.cli.main` prints it as ``pbrmodels COMMAND: error: MESSAGE``
on standard error, exits with status 2, writes nothing on standard output
and leaves no output files behind (see :mod:`pbrmodels.base.atomic`).

A few errors raised by the libraries underneath are user errors too (an
LLVM that would abort, a plugin parameter out of range, a size Dr.Jit
cannot allocate); :func:`user_message` recognises them so that the CLI
reports them the same way instead of with a traceback.
"""

from __future__ import annotations

import re


class UserError(Exception):
    """Bad input or an unusable output path: the message says what to fix."""


#: Messages of Dr.Jit / Mitsuba / JAX / NumPy errors that mean "too large
#: for this machine", not a bug: (pattern, what to tell the user).
_RESOURCE_ERRORS = [
    (re.compile(r"invalid size specified|Maximum allowed size exceeded|exceeds the maximum (array )?size"),
     "the requested size is larger than Dr.Jit or NumPy can allocate; use a smaller resolution or spp"),
    (re.compile(r"out of memory|std::bad_alloc|jit_malloc\(\)|RESOURCE_EXHAUSTED", re.I),
     "out of memory; use a smaller resolution, spp or sample set"),
]


def one_line(text: str) -> str:
    """``text`` with its lines stripped and joined by ``'; '`` (no empty parts)."""
    lines = [line.strip() for line in str(text).splitlines() if line.strip()]
    return "; ".join(lines)


def user_message(error: BaseException) -> str | None:
    """The one-line message for ``error`` if it is a user's mistake or a
    resource limit, ``None`` if it is a bug (which deserves a traceback).

    Recognised: :class:`UserError`; :class:`pbrmodels.variant.LLVMVersionError`;
    a plugin :class:`~pbrmodels.plugins.params.ParameterError`;
    :class:`MemoryError`; Dr.Jit / JAX runtime errors whose message says an
    allocation failed or a size is invalid.
    """
    if isinstance(error, UserError):
        return one_line(str(error))
    from pbrmodels.variant import LLVMVersionError

    if isinstance(error, LLVMVersionError):
        return one_line(str(error))
    try:
        from pbrmodels.plugins.params import ParameterError
    except ImportError:  # pragma: no cover - plugins are part of the package
        ParameterError = ()  # noqa: N806
    if ParameterError and isinstance(error, ParameterError):
        return one_line(str(error))
    if isinstance(error, MemoryError):
        return "out of memory; use a smaller resolution, spp or sample set"
    if isinstance(error, (RuntimeError, ValueError)) or type(error).__name__ in ("XlaRuntimeError",
                                                                                  "JaxRuntimeError"):
        text = str(error)
        for pattern, advice in _RESOURCE_ERRORS:
            if pattern.search(text):
                first = one_line(text).split(";")[0]
                return f"{advice} ({first[:200]})"
    return None
