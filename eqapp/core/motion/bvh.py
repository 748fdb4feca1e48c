"""Read and write BVH files.

The HIERARCHY block is small and parsed token by token with line numbers; the MOTION block is
parsed in bulk: one C-level float conversion for all values, and the per-line value counts
checked with vectorised byte arithmetic, so a malformed line is still reported by its number.
"""

from __future__ import annotations

import io
import itertools
import math
import operator
import os
import re
import warnings
from functools import cached_property
from itertools import repeat
from pathlib import Path
from typing import NamedTuple

import numpy as np

from ..memory import release_free_memory
from .atomic import (
    NotARegularFile,
    atomic_write_bytes,
    atomic_write_text,
    open_regular_file,
    read_regular_file,
)
from .motion import Motion
from .skeleton import CHANNEL_NAMES, EndSite, Skeleton

#: Refuse motion blocks whose values would exceed this many bytes as float64 (guards against
#: absurd headers before anything of that size is allocated).
MAX_MOTION_BYTES = 4 * 1024**3
#: Refuse files larger than this before reading them (the largest real captures are ~200 MB).
MAX_FILE_BYTES = 1024**3
#: Refuse hierarchies nested deeper than this; real rigs stay under 40 levels.
MAX_DEPTH = 256
#: Refuse offsets and channel values beyond this magnitude: no unit makes them a body, and
#: products of them would overflow later.
MAX_MAGNITUDE = 1e9
#: The frame times accepted, in seconds (10 000 fps .. 0.1 fps).
FRAME_TIME_RANGE = (1e-4, 10.0)
# A number as BVH writes it: ASCII only (float() also takes full-width digits and "1_0").
_NUMBER_RE = re.compile(
    r"[+-]?(?:(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?|nan|inf|infinity)", re.IGNORECASE
)
_NUMBER_BYTES_RE = re.compile(_NUMBER_RE.pattern.encode(), re.IGNORECASE)
_INTEGER_RE = re.compile(r"[+-]?[0-9]+")
# Any byte that cannot appear in a finite number or between numbers.
_NOT_NUMERIC_BYTES_RE = re.compile(rb"[^0-9eE+\-. \t\r\n\x0b\x0c]")


class BVHError(ValueError):
    """A BVH file that cannot be read; the message names the file, the line and what was
    expected. ``path``, ``line`` (1-based, or None) and ``reason`` hold the parts."""

    def __init__(
        self, message: str, path: str | os.PathLike | None = None, line: int | None = None
    ):
        self.path = None if path is None else str(path)
        self.line = line
        self.reason = message
        where = ""
        if self.path is not None:
            where = self.path + (f":{line}" if line is not None else "") + ": "
        elif line is not None:
            where = f"line {line}: "
        super().__init__(where + message)


class _Token(NamedTuple):
    text: str
    line: int


_MOTION_RE = re.compile(rb"^[ \t]*MOTION[ \t]*\r?$", re.MULTILINE)
_FRAMES_RE = re.compile(r"^Frames\s*:\s*(\S+)\s*$")
_FRAME_TIME_RE = re.compile(r"^Frame\s+Time\s*:\s*(\S+)\s*$")


def load_bvh(path: str | os.PathLike) -> Motion:
    """Read a BVH file into a :class:`Motion` (channels in file units and file order).

    Raises :class:`BVHError` (a ``ValueError``) naming the line and what was expected.
    Harmless exporter quirks are read and listed in ``motion.warnings``.
    """
    path = Path(path)
    try:
        with open_regular_file(path, MAX_FILE_BYTES) as fh:
            motion = _load_streamed(fh, path)
        # anything the streamed reader does not take whole: read as bytes and parsed by
        # parse_bvh, which reads every file it could and reports the line of any fault
        if motion is not None:
            return motion
        data = read_regular_file(path, MAX_FILE_BYTES)
    except NotARegularFile as exc:
        raise BVHError(str(exc), path) from None
    except (OSError, ValueError) as exc:  # ValueError: a NUL in the name
        reason = getattr(exc, "strerror", None) or exc
        raise BVHError(f"cannot read the file: {reason}", path) from None
    return parse_bvh(data, path)


#: The streamed reader's first read of a file: the hierarchy and the MOTION header (a 165-joint
#: rig's is ~30 KB); doubled until they are whole.
_HEAD_BYTES = 1 << 16


def _load_streamed(fh, path: Path) -> Motion | None:
    """The Motion of a well-formed BVH file read from ``fh`` without its bytes held whole
    (they were 0.9x the channel matrix beside it at the load's peak): the header from its
    first kilobytes, the frames by numpy's reader straight from the file. None for anything
    else — a fault, a byte-order mark, CR-only line ends, an odd motion block — which
    :func:`parse_bvh` then reads (and reports) from the whole bytes, as it always has; what it
    returns is what parse_bvh returns for the same bytes."""
    try:
        return _StreamedFile(fh, path).read()
    except (ValueError, OSError):  # BVHError included: parse_bvh reports it by its line
        return None


class _StreamedFile:
    def __init__(self, fh, path: Path):
        self.fh, self.path = fh, path
        self.size = os.fstat(fh.fileno()).st_size

    def read(self) -> Motion | None:
        header = self._header()
        if header is None:
            return None
        parser, skeleton, head = header
        parser._guard_size(head, skeleton.n_channels, self.size - head.start)
        first = self._bytes_at(head.start, 1 << 16)
        tail = self._bytes_at(max(head.start, self.size - _TAIL_BYTES), _TAIL_BYTES)
        lines = self._lines_from(head.start)
        read = _read_fast(lines, first, tail, head.n_frames, skeleton.n_channels)
        if read is None:
            return None
        values, blank = read
        parser._warn_blank_lines(blank)
        return parser._motion(skeleton, head, values)

    def _header(self) -> tuple[_Parser, Skeleton, _MotionHeader] | None:
        """(parser, skeleton, motion header) from the file's first whole lines, or None where
        parse_bvh's own reading is needed (its warnings' cases, a fault, no MOTION line)."""
        self.fh.seek(0)
        head = self.fh.read(_HEAD_BYTES)
        if head.startswith(b"\xef\xbb\xbf") or b"\x00" in head[:65536] or head.isspace():
            return None
        if b"\n" not in head and b"\r" in head:
            return None
        while True:
            lines = head[: head.rfind(b"\n") + 1]  # whole lines only: no number cut short
            match = _MOTION_RE.search(lines)
            if match is not None:
                parser = _Parser(lines, self.path)
                try:
                    skeleton, motion_head = parser._parse_header(lines, match)
                except BVHError:
                    # the hierarchy before MOTION is whole: only its Frames and Frame Time
                    # lines can be cut short; past them the fault is parse_bvh's to report
                    # (a bad OFFSET on line 4 read the file whole here, doubling 11 times)
                    if lines.count(b"\n", match.end()) >= 3:
                        return None
                    motion_head = None
                if motion_head is not None:
                    if not self._bytes_at(self.size - 1, 1).endswith(b"\n"):
                        parser.warnings.append("the file does not end with a newline")
                    return parser, skeleton, motion_head
            more = self.fh.read(len(head))
            if not more:
                return None
            head += more

    def _bytes_at(self, offset: int, n: int) -> bytes:
        self.fh.seek(max(offset, 0))
        return self.fh.read(n)

    def _lines_from(self, offset: int):
        def lines():
            self.fh.seek(offset)
            return self.fh

        return lines


def _strict_float(text: str) -> float:
    """float() of an ASCII number as BVH writes it; ValueError for anything else."""
    if _NUMBER_RE.fullmatch(text) is None:
        raise ValueError(text)
    return float(text)


def _strict_int(text: str) -> int:
    """int() of ASCII digits; ValueError for anything else (int() takes "1_0" and "１２")."""
    if _INTEGER_RE.fullmatch(text) is None:
        raise ValueError(text)
    return int(text)


def parse_bvh(data: bytes | str, path: str | os.PathLike | None = None) -> Motion:
    if isinstance(data, str):
        data = data.encode("utf-8")
    return _Parser(data, path).parse()


class _Parser:
    def __init__(self, data: bytes, path):
        self.data = data
        self.path = path
        self.warnings: list[str] = []

    def error(self, message: str, line: int | None = None) -> BVHError:
        return BVHError(message, self.path, line)

    def parse(self) -> Motion:
        data = self.data
        if not data or data.isspace():
            raise self.error("the file is empty; expected a BVH file starting with HIERARCHY", 1)
        nul = data.find(b"\x00", 0, 65536)
        if nul >= 0:
            raise self.error(
                "this is a binary file, not a text BVH file (NUL bytes found)",
                data.count(b"\n", 0, nul) + 1,
            )
        if data.startswith(b"\xef\xbb\xbf"):
            data = data[3:]
            self.warnings.append("the file starts with a UTF-8 byte-order mark; ignored")
        if b"\n" not in data and b"\r" in data:
            data = data.replace(b"\r", b"\n")
            self.warnings.append("the file has old Mac (CR-only) line ends; read as lines")
        if not data.endswith(b"\n"):
            self.warnings.append("the file does not end with a newline")
        match = _MOTION_RE.search(data)
        if match is None:
            # A broken hierarchy is the likelier fault: report it first, by its line.
            self._parse_hierarchy(data.decode("utf-8", errors="replace"))
            line = data.count(b"\n") + 1
            raise self.error(
                "missing MOTION section; expected a line 'MOTION' after the hierarchy", line
            )
        skeleton, head = self._parse_header(data, match)
        self._guard_size(head, skeleton.n_channels, len(data) - head.start)
        block = _MotionBlock(data, head.start, head.first_line, skeleton.n_channels, self)
        values = block.read(head.n_frames)
        return self._motion(skeleton, head, values)

    def _motion(self, skeleton: Skeleton, head: _MotionHeader, values: np.ndarray) -> Motion:
        """The clip read: the one construction of both readers (the streamed one returns
        what this parser returns for the same bytes)."""
        return Motion.from_arrays(
            skeleton,
            head.frame_time,
            values,
            copy=False,
            warnings=tuple(self.warnings),
            source=self.path,
        )

    def _parse_header(self, data: bytes, match: re.Match) -> tuple[Skeleton, _MotionHeader]:
        header = data[: match.start()].decode("utf-8", errors="replace")
        skeleton = self._parse_hierarchy(header)
        motion_line = data.count(b"\n", 0, match.start()) + 1
        return skeleton, self._parse_motion_header(data, match.end(), motion_line)

    def _warn_blank_lines(self, count: int) -> None:
        if count:
            self.warnings.append(f"{count} blank line(s) in the motion block ignored")

    # -- hierarchy ----------------------------------------------------------------------------

    def _tokens(self, text: str) -> list[_Token]:
        tokens: list[_Token] = []
        # tuple.__new__ makes each _Token in C, without namedtuple's Python-level __new__.
        make = tuple.__new__
        # Braces may touch names or each other ("Hips{"), so split them off.
        spaced = text.replace("{", " { ").replace("}", " } ")
        for number, line in enumerate(spaced.split("\n"), start=1):
            parts = line.split()
            if parts:
                tokens.extend(map(make, repeat(_Token), zip(parts, repeat(number))))
        return tokens

    def _parse_hierarchy(self, text: str) -> Skeleton:
        self.toks = self._tokens(text)
        self.pos = 0
        self.last_line = max(text.count("\n"), 1)
        first = self._next("HIERARCHY")
        if first.text.upper() != "HIERARCHY":
            raise self.error(f"expected 'HIERARCHY' at the start, found {first.text!r}", first.line)
        self.names: list[str] = []
        self.parents: list[int] = []
        self.offsets: list[tuple[float, float, float]] = []
        self.channels: list[tuple[str, ...]] = []
        self.end_sites: list[EndSite] = []
        self.name_lines: dict[str, int] = {}
        while self.pos < len(self.toks):
            tok = self._next("ROOT")
            if tok.text != "ROOT":
                raise self.error(f"expected 'ROOT' or 'MOTION', found {tok.text[:40]!r}", tok.line)
            self._parse_tree(tok)
        if not self.names:
            raise self.error("the hierarchy has no ROOT joint", self.last_line)
        return Skeleton(
            tuple(self.names),
            np.array(self.parents),
            np.array(self.offsets, dtype=np.float64).reshape(-1, 3),
            tuple(self.channels),
            tuple(self.end_sites),
        )

    def _next(self, expected: str) -> _Token:
        if self.pos >= len(self.toks):
            raise self.error(
                f"the hierarchy ends early; expected {expected} (unbalanced braces?)",
                self.last_line,
            )
        tok = self.toks[self.pos]
        self.pos += 1
        return tok

    def _expect(self, text: str) -> _Token:
        tok = self._next(repr(text))
        if tok.text != text:
            raise self.error(f"expected {text!r}, found {tok.text!r}", tok.line)
        return tok

    def _joint_name(self, keyword: _Token) -> str:
        # A name is every token on the keyword's line up to the brace: exporters write names
        # with ':', '.', '-' and, rarely, spaces.
        parts = []
        while self.pos < len(self.toks) and self.toks[self.pos].line == keyword.line:
            if self.toks[self.pos].text == "{":
                break
            parts.append(self._next("a joint name").text)
        if not parts:
            raise self.error(f"{keyword.text} without a joint name", keyword.line)
        name = " ".join(parts)
        if name in self.name_lines:
            raise self.error(
                f"duplicate joint name {name!r} (first defined on line {self.name_lines[name]})",
                keyword.line,
            )
        self.name_lines[name] = keyword.line
        return name

    def _parse_tree(self, root: _Token) -> None:
        """The ROOT joint and everything under it, with an explicit stack of open joints (no
        recursion, so depth costs no Python stack)."""
        stack = [self._parse_joint(root, parent=-1)]
        while stack:
            tok = self._next("'JOINT', 'End Site' or '}'")
            if tok.text == "}":
                stack.pop()
            elif tok.text == "JOINT":
                if len(stack) >= MAX_DEPTH:
                    raise self.error(f"joints nested deeper than {MAX_DEPTH} levels", tok.line)
                stack.append(self._parse_joint(tok, parent=stack[-1]))
            elif tok.text == "End":
                self._parse_end_site(tok, stack[-1])
            else:
                raise self.error(
                    f"expected 'JOINT', 'End Site' or '}}', found {tok.text!r}", tok.line
                )

    def _parse_joint(self, keyword: _Token, parent: int) -> int:
        """A joint's name, OFFSET and CHANNELS; returns its index (its children follow)."""
        name = self._joint_name(keyword)
        index = len(self.names)
        self.names.append(name)
        self.parents.append(parent)
        self._expect("{")
        self.offsets.append(self._parse_offset())
        self.channels.append(self._parse_channels(name))
        return index

    def _parse_offset(self) -> tuple[float, float, float]:
        tok = self._expect("OFFSET")
        values = []
        for _ in range(3):
            t = self._next("three OFFSET numbers")
            try:
                values.append(_strict_float(t.text))
            except ValueError:
                raise self.error(f"expected a number in OFFSET, found {t.text!r}", t.line) from None
        if not all(map(math.isfinite, values)):
            raise self.error("OFFSET holds NaN or infinity", tok.line)
        if max(map(abs, values)) > MAX_MAGNITUDE:
            raise self.error(
                f"OFFSET value beyond ±{MAX_MAGNITUDE:g} (corrupt file?): {t.text}", tok.line
            )
        return (values[0], values[1], values[2])

    def _parse_channels(self, joint: str) -> tuple[str, ...]:
        tok = self._next("'CHANNELS'")
        if tok.text != "CHANNELS":
            raise self.error(
                f"expected 'CHANNELS' for joint {joint!r}, found {tok.text!r}", tok.line
            )
        count_tok = self._next("a channel count")
        try:
            count = _strict_int(count_tok.text)
        except ValueError:
            raise self.error(
                f"expected a channel count, found {count_tok.text!r}", tok.line
            ) from None
        if not 0 <= count <= 6:
            raise self.error(f"a joint has 0 to 6 channels, found {count}", tok.line)
        names = []
        for _ in range(count):
            t = self._next("a channel name")
            if t.text not in CHANNEL_NAMES:
                known = ", ".join(CHANNEL_NAMES)
                raise self.error(
                    f"unknown channel name {t.text!r}; expected one of {known}", t.line
                )
            if t.text in names:
                raise self.error(f"channel {t.text!r} listed twice for joint {joint!r}", t.line)
            names.append(t.text)
        return tuple(names)

    def _parse_end_site(self, keyword: _Token, parent: int) -> None:
        site = self._next("'Site'")
        if site.text != "Site":
            raise self.error(f"expected 'End Site', found 'End {site.text}'", site.line)
        self._expect("{")
        offset = self._parse_offset()
        self._expect("}")
        self.end_sites.append(EndSite(parent, offset))

    # -- motion -------------------------------------------------------------------------------

    def _parse_motion_header(self, data: bytes, start: int, motion_line: int) -> _MotionHeader:
        lines_iter = _LineReader(data, start, motion_line)
        n_frames, frames_line = self._header_value(lines_iter, _FRAMES_RE, "Frames: N")
        frame_time, ft_line = self._header_value(lines_iter, _FRAME_TIME_RE, "Frame Time: T")
        try:
            n_frames = _strict_int(n_frames)
        except ValueError:
            raise self.error(
                f"expected a whole number after 'Frames:', found {n_frames!r}", frames_line
            ) from None
        try:
            frame_time = _strict_float(frame_time)
        except ValueError:
            raise self.error(
                f"expected a number after 'Frame Time:', found {frame_time!r}", ft_line
            ) from None
        if n_frames <= 0:
            raise self.error(f"'Frames:' must be at least 1, found {n_frames}", frames_line)
        if not np.isfinite(frame_time) or frame_time <= 0:
            raise self.error(
                f"'Frame Time:' must be a positive number, found {frame_time}", ft_line
            )
        lo, hi = FRAME_TIME_RANGE
        if not lo <= frame_time <= hi:
            raise self.error(
                f"'Frame Time: {frame_time:g}' gives {1 / frame_time:.3g} fps; expected a frame "
                f"time of {lo:g} to {hi:g} s ({1 / hi:g} to {1 / lo:g} fps)",
                ft_line,
            )
        return _MotionHeader(n_frames, frames_line, frame_time, lines_iter.offset, lines_iter.line)

    def _header_value(self, lines: _LineReader, pattern: re.Pattern, expected: str):
        for number, text in lines:
            if not text.strip():
                continue
            match = pattern.match(text.strip())
            if match is None:
                raise self.error(f"expected '{expected}', found {text.strip()[:60]!r}", number)
            return match.group(1), number
        raise self.error(f"the file ends before '{expected}'", lines.line)

    def _guard_size(self, head: _MotionHeader, n_channels: int, body_bytes: int) -> None:
        n_frames, line, body_bytes = head.n_frames, head.frames_line, max(body_bytes, 0)
        if n_channels == 0:
            # Frames without values are empty lines: each needs at least its newline.
            if n_frames > body_bytes + 1:
                raise self.error(
                    f"'Frames: {n_frames}' but the motion block holds only {body_bytes:,} bytes",
                    line,
                )
            return
        # Every value needs at least one digit and one separator.
        if (
            n_frames * n_channels * 8 > MAX_MOTION_BYTES
            or n_frames > body_bytes // (2 * n_channels) + 1
        ):
            raise self.error(
                f"'Frames: {n_frames}' promises {n_frames * n_channels:,} values but the motion "
                f"block holds only {body_bytes:,} bytes (truncated file or corrupt header)",
                line,
            )


class _MotionHeader(NamedTuple):
    n_frames: int
    frames_line: int
    frame_time: float
    start: int  # byte offset of the first frame line
    first_line: int  # its line number


class _LineReader:
    """Iterates header lines after MOTION, tracking the byte offset where the data begins."""

    def __init__(self, data: bytes, start: int, line: int):
        self.data = data
        self.offset = start
        self.line = line
        if data[start : start + 1] == b"\r":
            self.offset += 1
        if data[self.offset : self.offset + 1] == b"\n":
            self.offset += 1
            self.line += 1

    def __iter__(self):
        return self

    def __next__(self) -> tuple[int, str]:
        if self.offset >= len(self.data):
            raise StopIteration
        end = self.data.find(b"\n", self.offset)
        end = len(self.data) if end < 0 else end
        text = self.data[self.offset : end].decode("utf-8", errors="replace")
        number = self.line
        self.offset = end + 1
        self.line += 1
        return number, text


_first = operator.itemgetter(0)
_TAIL_BYTES = 1 << 12


def _trailing_lines(data: bytes, block_start: int) -> int | None:
    """How many of the lines a line iterator yields after the last frame line hold nothing but
    whitespace; None if the file's last 4 KB are all whitespace (the checked path then counts)."""
    tail = data[max(block_start, len(data) - _TAIL_BYTES) :]
    content = tail.rstrip(_WHITESPACE_BYTES)
    if not content:
        return None
    # The last frame line's own newline ends a line; every further newline, and any
    # whitespace after the final newline, is one more line.
    return tail.count(b"\n", len(content)) - tail.endswith(b"\n")


def _single_spaced(data: bytes, start: int) -> bool:
    """Whether the first frame line has its values one space apart and nothing around them:
    most exporters write every line so, and numpy's reader splits on one character about
    6 % quicker than on runs of whitespace."""
    end = data.find(b"\n", start, start + (1 << 16))
    line = data[start:end].rstrip(b"\r") if end >= 0 else b""
    return (
        line[:1] not in (b"", b" ")
        and line[-1:] != b" "
        and b"  " not in line
        and b"\t" not in line
    )


def _read_lines(
    lines, n_frames: int, n_channels: int, delimiter: str | None = None
) -> tuple[np.ndarray, int] | None:
    """numpy's C reader over an iterable of frame lines: (values, lines consumed, blank ones
    included), or None unless it gives exactly ``n_frames`` rows of finite numbers. With
    ``delimiter=" "`` a line with any other spacing fails, so it can only fall back, never
    misread."""
    if n_channels == 0:
        return None
    counter = itertools.count()
    # zip and itemgetter count the lines at C speed, with no Python call per line.
    counted = map(_first, zip(lines, counter, strict=False))
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # loadtxt warns on an empty block
            values = np.loadtxt(
                counted,
                dtype=np.float64,
                comments=None,
                delimiter=delimiter,
                ndmin=2,
                encoding="latin-1",
            )
    except ValueError:
        return None
    if values.shape != (n_frames, n_channels):
        return None
    # min and max propagate NaN, so two reductions check finiteness and magnitude at once,
    # much cheaper than a mask; a block out of range goes to the exact check for its line.
    if not (values.min() >= -MAX_MAGNITUDE and values.max() <= MAX_MAGNITUDE):
        return None
    return values, next(counter)


def _read_fast(lines, first: bytes, tail: bytes, n_frames: int, n_channels: int):
    """(values, blank lines inside the block) by numpy's C reader over the frame lines that
    ``lines()`` iterates (from the first, each call anew), or None unless the block is well
    formed. ``first``: the block's first 64 KB, ``tail``: its last 4 KB."""
    read = None
    if _single_spaced(first, 0):
        read = _read_lines(lines(), n_frames, n_channels, delimiter=" ")
    if read is None:
        read = _read_lines(lines(), n_frames, n_channels)
    if read is None:
        return None
    values, n_lines = read
    trailing = _trailing_lines(tail, 0)
    if trailing is None or n_lines - trailing < n_frames:
        return None
    return values, n_lines - trailing - n_frames


_WHITESPACE_BYTES = b" \t\r\n\x0b\x0c"
_WHITESPACE = np.zeros(256, dtype=bool)
_WHITESPACE[[9, 10, 11, 12, 13, 32]] = True


class _MotionBlock:
    """The frame lines, counted and converted without a Python loop over values."""

    def __init__(self, data: bytes, start: int, first_line: int, n_channels: int, parser: _Parser):
        self.data = data
        self.start = start
        self.first_line = first_line
        self.n_channels = n_channels
        self.parser = parser

    def read(self, n_frames: int) -> np.ndarray:
        values = self._read_fast(n_frames)
        if values is not None:
            return values
        return self._read_checked(n_frames)

    def _read_fast(self, n_frames: int) -> np.ndarray | None:
        """numpy's C reader for a well-formed block; None sends the block to the checked path,
        which finds the faulty line and reports it."""
        first = self.data[self.start : self.start + (1 << 16)]
        tail = self.data[max(self.start, len(self.data) - _TAIL_BYTES) :]
        read = _read_fast(self._lines, first, tail, n_frames, self.n_channels)
        if read is None:
            return None
        values, blank = read
        self.parser._warn_blank_lines(blank)
        return values

    def _lines(self) -> io.BytesIO:
        stream = io.BytesIO(self.data)  # shares the bytes, no copy
        stream.seek(self.start)
        return stream

    @cached_property
    def body(self) -> bytes:
        """The block's bytes (a copy), for the checked path only."""
        return self.data[self.start :]

    def _read_checked(self, n_frames: int) -> np.ndarray:
        counts = self._values_per_line()
        nonblank = np.flatnonzero(counts)
        blank_inside = int(np.count_nonzero(counts[: nonblank[-1]] == 0)) if nonblank.size else 0
        self.parser._warn_blank_lines(blank_inside)
        bad = np.flatnonzero(counts[nonblank] != self.n_channels)
        if bad.size:
            line = int(nonblank[bad[0]])
            found = int(counts[line])
            raise self.parser.error(
                f"expected {self.n_channels} values on this frame line, found {found}",
                self.first_line + line,
            )
        if self.n_channels == 0:
            return np.zeros((n_frames, 0))
        if nonblank.size != n_frames:
            self._frame_count_error(n_frames, nonblank)
        values = self._convert(nonblank)
        return values.reshape(n_frames, self.n_channels)

    def _values_per_line(self) -> np.ndarray:
        b = np.frombuffer(self.body, dtype=np.uint8)
        if b.size == 0:
            return np.zeros(1, dtype=np.intp)
        ws = _WHITESPACE[b]
        starts = np.flatnonzero(~ws & np.concatenate(([True], ws[:-1])))
        newlines = np.flatnonzero(b == 10)
        line_of_token = np.searchsorted(newlines, starts)
        return np.bincount(line_of_token, minlength=newlines.size + 1)

    def _frame_count_error(self, n_frames: int, nonblank: np.ndarray) -> None:
        found = nonblank.size
        if found < n_frames:
            last = self.first_line + (int(nonblank[-1]) if found else 0)
            raise self.parser.error(
                f"truncated motion: 'Frames:' says {n_frames} but the data has only {found} "
                f"frame line(s)",
                last,
            )
        raise self.parser.error(
            f"'Frames:' says {n_frames} but the data has {found} frame lines; the first extra "
            f"frame is here",
            self.first_line + int(nonblank[n_frames]),
        )

    def _convert(self, nonblank: np.ndarray) -> np.ndarray:
        if _NOT_NUMERIC_BYTES_RE.search(self.body):
            self._find_non_numeric(nonblank)  # raises unless every token is a number (nan too)
        try:
            values = np.array([float(tok) for tok in self.body.split()], dtype=np.float64)
        except ValueError:
            self._find_non_numeric(nonblank)
            raise self.parser.error(
                "the motion block could not be read as numbers", self.first_line
            ) from None
        if values.size != nonblank.size * self.n_channels:
            raise self.parser.error(
                "the motion block could not be read as numbers", self.first_line
            )
        finite = np.isfinite(values)
        if not finite.all():
            first = int(np.flatnonzero(~finite)[0])
            line = self.first_line + int(nonblank[first // self.n_channels])
            raise self.parser.error(
                f"NaN or infinite value {float(values[first])!r} in channel "
                f"{first % self.n_channels + 1}",
                line,
            )
        big = np.abs(values) > MAX_MAGNITUDE
        if big.any():
            first = int(np.flatnonzero(big)[0])
            raise self.parser.error(
                f"value {float(values[first]):g} in channel {first % self.n_channels + 1} is "
                f"beyond ±{MAX_MAGNITUDE:g} (corrupt file?)",
                self.first_line + int(nonblank[first // self.n_channels]),
            )
        return values

    def _find_non_numeric(self, nonblank: np.ndarray) -> None:
        # Slow path, only for a suspect block: report the first token that is not a number.
        lines = self.body.split(b"\n")
        for index in nonblank:
            for column, tok in enumerate(lines[index].split(), start=1):
                if _NUMBER_BYTES_RE.fullmatch(tok) is None:
                    found = tok.decode(errors="replace")
                    raise self.parser.error(
                        f"expected a number in channel {column}, found {found!r}",
                        self.first_line + int(index),
                    )


# -- writing ----------------------------------------------------------------------------------


def _num(x: float) -> str:
    text = f"{x:.9g}"
    return "0" if text == "-0" else text


def format_hierarchy(skeleton: Skeleton) -> list[str]:
    lines = ["HIERARCHY"]
    sites: dict[int, list[EndSite]] = {}
    for site in skeleton.end_sites:
        sites.setdefault(site.parent, []).append(site)
    # An explicit stack, no recursion: (joint, depth) to open, or (~joint, depth) to close.
    stack = [(int(root), 0) for root in np.flatnonzero(skeleton.parents < 0)[::-1]]
    while stack:
        j, depth = stack.pop()
        pad = "\t" * depth
        if j < 0:
            _close_joint(lines, pad, sites.get(~j, []))
            continue
        keyword = "ROOT" if skeleton.parents[j] < 0 else "JOINT"
        lines.append(f"{pad}{keyword} {skeleton.names[j]}")
        lines.append(pad + "{")
        lines.append(pad + "\tOFFSET " + " ".join(_num(v) for v in skeleton.offsets[j]))
        chans = skeleton.channels[j]
        lines.append(pad + f"\tCHANNELS {len(chans)}" + "".join(" " + c for c in chans))
        stack.append((~j, depth))
        stack.extend((int(c), depth + 1) for c in reversed(skeleton.children(j)))
    return lines


def _close_joint(lines: list[str], pad: str, sites: list[EndSite]) -> None:
    for site in sites:
        lines.append(pad + "\tEnd Site")
        lines.append(pad + "\t{")
        lines.append(pad + "\t\tOFFSET " + " ".join(_num(v) for v in site.offset))
        lines.append(pad + "\t}")
    lines.append(pad + "}")


#: Frames formatted per chunk of the streamed writer: a few MB of text at a time.
_BLOCK_FRAMES = 2048
#: Channel matrices from this many bytes up are made from mmap by glibc (its largest mmap
#: threshold): the writer returns the heap's free pages before reading them.
_TRIM_BYTES = 32 * 2**20


def format_bvh(motion: Motion) -> str:
    """The BVH text of ``motion`` (the bytes :func:`save_bvh` writes)."""
    return "".join(iter_bvh(motion))


def iter_bvh(motion: Motion, block: int = _BLOCK_FRAMES):
    """The BVH text of ``motion`` in chunks: the header, then ``block`` frames at a time, so a
    long clip is never held as one string. Each block is one %-format of its values (no
    per-frame Python work); the text is the same whatever the block size. A result that
    defers its channels gives them a block of frames at a time where it can, else makes them
    for the writer without keeping them (:meth:`Motion.channel_blocks`)."""
    lines = format_hierarchy(motion.skeleton)
    lines += ["MOTION", f"Frames: {motion.n_frames}", f"Frame Time: {_num(motion.frame_time)}"]
    yield "\n".join(lines) + "\n"
    row = " ".join(["%.9g"] * motion.skeleton.n_channels) + "\n"
    if 8 * motion.n_frames * motion.skeleton.n_channels >= _TRIM_BYTES:
        # channels this large come from mmap, not from the heap pages the work before the
        # save freed (a long rectify's: 2.3x the channels at 100,000 frames), which glibc
        # keeps: given back first, those pages and the channels are not resident at once
        release_free_memory()
    full = row * block
    for values in motion.channel_blocks(block):
        text = full if len(values) == block else row * len(values)
        yield text % tuple(values.ravel().tolist())


def save_bvh(motion: Motion, path: str | os.PathLike) -> None:
    """Write ``motion`` as BVH: same hierarchy, names, offsets, channel lists and orders.

    The write is atomic and keeps the file's mode (:mod:`eqapp.core.motion.atomic`): a crash
    or a full disk never leaves a half-written file where a good one was. The text is
    streamed to the file a block of frames at a time (:func:`iter_bvh`).
    """
    atomic_write_bytes(path, (chunk.encode("utf-8") for chunk in iter_bvh(motion)))


__all__ = [
    "BVHError",
    "atomic_write_text",
    "format_bvh",
    "iter_bvh",
    "load_bvh",
    "parse_bvh",
    "save_bvh",
]
