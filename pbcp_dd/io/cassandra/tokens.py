"""The tokens of a `.pomdp` text, and where each starts (for error messages)."""

from __future__ import annotations

import bisect
import re

from ...errors import FormatError, SourceLocation
from .writer import MARK

_NUMBER = r"[-+]?(?:\d+\.\d*|\.\d+|\d+)(?:[eE][-+]?\d+)?(?![A-Za-z_.\d])"
_SIGN = r"[-+](?=\s)"  # a sign apart from its number (`- 5`), which the grammar allows
_NAME = r"[A-Za-z][A-Za-z0-9_-]*"
# One token, a comment, or (last) the rest of the text from a character that starts no token.
_TOKEN = re.compile(rf"#[^\n]*|{_NUMBER}|{_SIGN}|{_NAME}|:|\*|\S[\s\S]*")
_SINGLE = re.compile(rf"{_NUMBER}|[-+]|{_NAME}|:|\*")
_COMMENT = re.compile(r"#[^\n]*")
NUMBER_START = frozenset("0123456789+-.")


class Tokens:
    """The tokens of a `.pomdp` text as strings; locations are computed when an error needs one.

    Splitting the text at whitespace (with `:` and `*` spaced out and comments removed) gives
    the tokens of the grammar whenever every piece is a single token, which is checked on the
    distinct pieces only; otherwise the text is scanned with the token expression.
    """

    def __init__(self, text: str, path: str) -> None:
        self.text = text
        self.path = path
        self._starts: list[int] | None = None
        self._line_starts: list[int] | None = None
        self.marks = [c[len(MARK):].strip() for c in _COMMENT.findall(text) if c.startswith(MARK)]
        body = _COMMENT.sub("", text) if "#" in text else text
        tokens = body.replace(":", " : ").replace("*", " * ").split()
        if not all(_SINGLE.fullmatch(token) for token in set(tokens)):
            tokens = self._scan()
        self.tokens = tokens

    def _scan(self) -> list[str]:
        found = _TOKEN.findall(self.text)
        if found and found[-1][0] != "#" and not _SINGLE.fullmatch(found[-1]):
            offset = len(self.text) - len(found[-1])
            start = offset
            while start > 0 and not self.text[start - 1].isspace() and self.text[start - 1] not in ":*":
                start -= 1
            word = re.match(r"[^\s:*]+", self.text[start:])
            shown = word.group() if word else found[-1][0]
            raise FormatError(f"unexpected {shown!r}: not a number, a name, `:` or `*`", self._at(start))
        return [token for token in found if token[0] != "#"]

    def _at(self, offset: int) -> SourceLocation:
        if self._line_starts is None:
            self._line_starts = [0] + [m.end() for m in re.finditer("\n", self.text)]
        line = bisect.bisect_right(self._line_starts, offset) - 1
        return SourceLocation(self.path, line + 1, offset - self._line_starts[line] + 1)

    def location(self, index: int) -> SourceLocation:
        """Where token `index` starts (the end of the file for an index past the last token)."""
        if index >= len(self.tokens):
            return self.end()
        if self._starts is None:
            self._starts = [m.start() for m in _TOKEN.finditer(self.text) if m.group()[0] != "#"]
        return self._at(self._starts[index])

    def end(self) -> SourceLocation:
        line = self.location(len(self.tokens) - 1).line if self.tokens else 1
        return SourceLocation(self.path, line, 1)
