"""Read PDDL text into s-expressions that know their lines, within bounds on size and depth.

The reader is one loop over the tokens with an explicit stack, so no input can exhaust
Python's recursion: a file whose parentheses nest deeper than :data:`MAX_DEPTH` levels is
refused at the line where it does, and a file larger than :data:`MAX_FILE_BYTES` is refused
before it is read. Everything that reads the trees afterwards (validation, grounding, the
closed loop's goal tests) recurses at most that deep.

Tokens follow Fast Downward's reader: ``;`` starts a comment up to the end of its line, the
text is lowercased (PDDL is case-insensitive), ``(`` and ``)`` stand alone, and ``?``
starts a new token, so ``(at?t ?from)`` reads as ``(at ?t ?from)``.
"""

from __future__ import annotations

import os
import re
from typing import NamedTuple

from atr_tamp.limits import UNLIMITED, Limits

__all__ = ["MAX_DEPTH", "MAX_FILE_BYTES", "PDDLError", "Parsed", "SList", "parse", "read_file"]

#: The largest PDDL file read, in bytes; a larger one is refused before it is read.
MAX_FILE_BYTES = 8 * 1024 * 1024
#: The deepest nesting of parentheses read; real domains nest 10-15 levels deep.
MAX_DEPTH = 100

_StrPath = str | os.PathLike
# A newline, a comment, a parenthesis, a variable (``?`` and what follows it) or a word.
_TOKEN = re.compile(r"\n|;[^\n]*|[()]|\?[^\s()?;]*|[^\s()?;]+")


class PDDLError(ValueError):
    """A PDDL input error, located by file and line.

    ``str(error)`` is ``"path:line: message"``; parts that are not known are left out.

    Attributes:
        path: The file that holds the error, or None for a problem built in memory.
        line: The 1-based line of the offending text, or None when it is not known.
        message: What is wrong, naming the offending predicate, object, type or action.
    """

    def __init__(self, path: _StrPath | None, line: int | None, message: str) -> None:
        path = None if path is None else os.fspath(path)
        super().__init__(path, line, message)
        self.path: str | None = path
        self.line: int | None = line
        self.message: str = message

    def __str__(self) -> str:
        if self.path is not None and self.line is not None:
            return f"{self.path}:{self.line}: {self.message}"
        if self.path is not None:
            return f"{self.path}: {self.message}"
        if self.line is not None:
            return f"line {self.line}: {self.message}"
        return self.message


class SList(list):
    """A parenthesised list of words (``str``) and lists.

    Attributes:
        line: The line of its opening parenthesis.
        lines: The line of each item, in order.
        end: The line of its closing parenthesis (the last line when it is never closed).
    """

    __slots__ = ("end", "line", "lines")

    def __init__(self, line: int) -> None:
        super().__init__()
        self.line = line
        self.end = line
        self.lines: list[int] = []


def read_file(path: _StrPath) -> str:
    """Return the text of a PDDL file.

    Raises:
        PDDLError: if the file cannot be read, is not UTF-8 or is larger than
            :data:`MAX_FILE_BYTES`.
    """
    shown = os.fspath(path)
    try:
        with open(shown, "rb") as stream:
            data = stream.read(MAX_FILE_BYTES + 1)
    except OSError as exc:
        raise PDDLError(shown, None, f"cannot read PDDL file: {exc.strerror or exc}") from exc
    if len(data) > MAX_FILE_BYTES:
        raise PDDLError(shown, None, f"the file is larger than {MAX_FILE_BYTES} bytes "
                        f"({MAX_FILE_BYTES / 2**20:g} MiB), the most atr-tamp reads "
                        "(atr_tamp.pddl_text.MAX_FILE_BYTES)")
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise PDDLError(shown, None, f"cannot read PDDL file: it is not UTF-8 ({exc})") from exc


class Parsed(NamedTuple):
    """The s-expressions of a text, and where its parentheses do not match."""

    root: SList
    """The top-level s-expressions, as one list whose ``line`` is 1."""
    unclosed: SList | None
    """The outermost list left open at the end of the text (closed there, its ``end`` the
    line of the last word), or None."""
    stray: int | None
    """The line of the first ``)`` that closes nothing (it is skipped), or None."""


def parse(text: str, path: str | None, limits: Limits = UNLIMITED) -> Parsed:
    """Return the s-expressions of ``text``.

    Unmatched parentheses are reported in the result rather than raised, so that the
    caller can first look for a better-placed error (an unclosed list holds everything after
    its ``(``).

    Raises:
        PDDLError: for parentheses nested deeper than :data:`MAX_DEPTH`.
        LimitReached: if ``limits`` are reached while reading.
    """
    root = SList(1)
    stack = [root]
    current = root
    line = last = 1
    stray = None
    opened = 0
    for match in _TOKEN.finditer(text.lower()):
        token = match.group()
        first = token[0]
        if first == "\n":
            line += 1
            continue
        if first == ";":
            continue
        last = line
        if first == "(":
            opened += 1
            if not opened & 4095:
                limits.check(f"reading {path}")
            if len(stack) > MAX_DEPTH:
                raise PDDLError(path, line, f"the parentheses nest more than {MAX_DEPTH} levels "
                                "deep here, deeper than atr-tamp reads (atr_tamp.pddl_text."
                                "MAX_DEPTH); is a ')' missing?")
            node = SList(line)
            current.append(node)
            current.lines.append(line)
            stack.append(node)
            current = node
        elif first == ")":
            if len(stack) == 1:
                stray = line if stray is None else stray
                continue
            current.end = line
            stack.pop()
            current = stack[-1]
        else:
            current.append(token)
            current.lines.append(line)
    for node in stack:
        node.end = last
    return Parsed(root, stack[1] if len(stack) > 1 else None, stray)
