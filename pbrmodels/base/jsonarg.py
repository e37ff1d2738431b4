"""Command-line arguments that hold a JSON object: inline, or ``@file.json``.

``pbrmodels fit --reference``, ``pbrmodels render --integrator`` and the
BSDF of ``pbrmodels validate`` take a Mitsuba ``load_dict`` dictionary
either written out on the command line (``'{"type": "diffuse"}'``) or as
``@path`` naming a file that holds it (``@/dev/stdin`` and a shell's
``@<(...)`` work too). :func:`parse_json_argument` reads both, so that every
option reports the same mistake the same way, in one line naming the
option: a missing file, a folder, an unreadable or non-UTF-8 file, malformed
JSON (with its line and column), or JSON that is not an object. What a
dictionary must contain (a ``"type"``, a valid roughness ...) is for the
caller to check.

This module is imported by the library (:func:`pbrmodels.fits.reference.parse_reference`)
as well as by the commands, so it imports nothing of either.
"""

from __future__ import annotations

import errno
import json
from pathlib import Path

from pbrmodels.base.errors import UserError

#: The largest ``@file`` read: a load_dict dictionary is a few hundred bytes;
#: this bound stops ``@/dev/zero`` or a wrongly named data file from filling the memory.
MAX_BYTES = 1 << 24

#: Why a file could not be opened, by ``errno``, in the words of the message.
_REASONS = {
    errno.ENOENT: "no such file",
    errno.EISDIR: "it is a folder, not a file",
    errno.ENOTDIR: "a part of the path is a file, not a folder",
    errno.EACCES: "permission denied",
    errno.EPERM: "permission denied",
    errno.ENAMETOOLONG: "the name is too long",
    errno.ELOOP: "too many levels of symbolic links",
}


def parse_json_argument(text: str, what: str, *, hint: str = "") -> dict:
    """The JSON object of a command-line argument: ``text`` itself, or the
    content of the file it names as ``@path``.

    Parameters
    ----------
    text : str
        Inline JSON, or ``@`` followed by the path of a UTF-8 JSON file (a
        byte-order mark is allowed).
    what : str
        The option or argument, as the user knows it (``"--reference"``,
        ``"--integrator"``, ``"BSDF"``): every message starts with it.
    hint : str, optional
        Appended to the message for malformed JSON, e.g. ``"give a load_dict
        dictionary, @file.json or a plugin name"`` where the argument may be
        something other than JSON.

    Returns
    -------
    dict
        The decoded object (its content unchecked).

    Raises
    ------
    UserError
        One line naming ``what``: the ``@`` file is missing, a folder,
        unreadable, larger than :data:`MAX_BYTES` or not UTF-8; the text is
        not valid JSON (the message gives the line and column); or the JSON
        is not an object.

    Examples
    --------
    >>> parse_json_argument('{"type": "diffuse"}', "--reference")
    {'type': 'diffuse'}
    >>> parse_json_argument('{"type": diffuse}', "--reference")
    Traceback (most recent call last):
    ...
    pbrmodels.base.errors.UserError: --reference is not valid JSON: Expecting value at line 1 column 10
    >>> parse_json_argument('["diffuse"]', "--reference")
    Traceback (most recent call last):
    ...
    pbrmodels.base.errors.UserError: --reference must be a JSON object (a load_dict dictionary), got a list
    """
    source = what
    if text.startswith("@"):
        path = text[1:]
        text = _read(path, what)
        source = f"{what} file {path!r}"
    try:
        value = json.loads(text)
    except json.JSONDecodeError as error:
        raise UserError(f"{source} is not valid JSON: {error.msg} at line {error.lineno} "
                        f"column {error.colno}{hint and '; ' + hint}") from None
    except RecursionError:
        raise UserError(f"{source} is not valid JSON: nested too deeply") from None
    if not isinstance(value, dict):
        raise UserError(f"{source} must be a JSON object (a load_dict dictionary), got {_kind(value)}")
    return value


def _read(path: str, what: str) -> str:
    """The text of the ``@`` file ``path`` (:class:`UserError` naming ``what`` otherwise)."""
    if not path:
        raise UserError(f"{what}: '@' must be followed by a file name (@FILE.json)")
    prefix = f"cannot read {what} file {path!r}"
    try:
        with Path(path).open("rb") as file:
            data = file.read(MAX_BYTES + 1)
    except OSError as error:
        reason = _REASONS.get(error.errno) or (error.strerror or str(error)).lower()
        raise UserError(f"{prefix}: {reason}") from None
    if len(data) > MAX_BYTES:
        raise UserError(f"{prefix}: it is larger than {MAX_BYTES >> 20} MiB, not a JSON dictionary")
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as error:
        raise UserError(f"{prefix}: it is not UTF-8 text (byte {error.start})") from None


def _kind(value) -> str:
    """The JSON type of ``value`` in words: "a list", "a string", "null" ..."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "a boolean"
    if isinstance(value, (int, float)):
        return "a number"
    return "a string" if isinstance(value, str) else "a list"
