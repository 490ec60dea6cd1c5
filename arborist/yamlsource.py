"""YAML loading that remembers where every value came from.

Robot descriptions, worlds and missions are written by hand, so their errors must point at a line
and column. `load_yaml` returns plain Python data together with a `Locations` map from each value's
path (a tuple of keys and list indices) to its position in the file. `FieldReader` reads typed
fields out of that data and raises the caller's own error class naming file:line:col and the field.

Parsing runs on libyaml's C parser where PyYAML has it (`FAST_LOADER`, several times faster than
the pure-Python scanner); the nodes are composed and constructed by PyYAML's own Python code on
both paths, so values and marks are the same. Bad text is re-read by the pure-Python loader, so
every syntax error has exactly its message and file:line:col whichever parser found it.
"""

from __future__ import annotations

import errno
import math
import os
import re
import stat
from pathlib import Path
from typing import Any, Generic, TypeVar

import msgspec
import yaml

Path_ = tuple[str | int, ...]
E = TypeVar("E", bound=Exception)


class Mark(msgspec.Struct, frozen=True):
    """A position in a source file; line and column are 1-based, as editors show them."""

    file: str
    line: int
    column: int

    def __str__(self) -> str:
        return f"{self.file}:{self.line}:{self.column}"


class Locations(msgspec.Struct):
    """Where each value of a loaded document stands in its file."""

    file: str
    marks: dict[Path_, Mark] = msgspec.field(default_factory=dict)

    def of(self, path: Path_) -> Mark:
        """The mark of `path`, or of its nearest ancestor that has one."""
        path = tuple(path)
        while path:
            if path in self.marks:
                return self.marks[path]
            path = path[:-1]
        return self.marks.get((), Mark(self.file, 1, 1))


class YamlSyntaxError(ValueError):
    """The file is not valid YAML; the message carries file:line:col."""

    def __init__(self, mark: Mark, problem: str):
        super().__init__(f"{mark}: {problem}")
        self.mark = mark
        self.problem = problem


def format_path(path: Path_) -> str:
    """Render a value path as users write it: joints[1].limits_deg."""
    text = ""
    for part in path:
        if isinstance(part, int):
            text += f"[{part}]"
        else:
            text += f".{part}" if text else str(part)
    return text or "(top level)"


def _mark(file: str, node: yaml.Node) -> Mark:
    return Mark(file, node.start_mark.line + 1, node.start_mark.column + 1)


def _construct(loader: Any, node: yaml.Node, file: str) -> Any:
    """A scalar's value; a value YAML's resolver claims but cannot build (a date like
    2001-13-45) is a YamlSyntaxError at the scalar, not a bare ValueError."""
    try:
        return loader.construct_object(node, deep=True)
    except (ValueError, OverflowError) as error:
        text = str(node.value)
        shown = text if len(text) <= 40 else text[:37] + "..."
        raise YamlSyntaxError(_mark(file, node), f"cannot read {shown!r}: {error}") from None


_MAP_TAG = "tag:yaml.org,2002:map"
_SEQ_TAG = "tag:yaml.org,2002:seq"


def _build(
    node: yaml.Node,
    path: Path_,
    locations: Locations,
    loader: yaml.SafeLoader,
    open_nodes: frozenset[int] = frozenset(),
) -> Any:
    locations.marks[path] = _mark(locations.file, node)
    if isinstance(node, yaml.MappingNode | yaml.SequenceNode):
        if id(node) in open_nodes:
            raise YamlSyntaxError(
                _mark(locations.file, node), f"{format_path(path)}: an alias refers to itself"
            )
        open_nodes = open_nodes | {id(node)}
        expected = _MAP_TAG if isinstance(node, yaml.MappingNode) else _SEQ_TAG
        if node.tag != expected:
            raise YamlSyntaxError(_mark(locations.file, node), f"unsupported tag '{node.tag}'")
    if isinstance(node, yaml.MappingNode):
        result: dict[Any, Any] = {}
        for key_node, value_node in node.value:
            key = _construct(loader, key_node, locations.file)
            if not isinstance(key, str | int | float | bool) or key is None:
                raise YamlSyntaxError(_mark(locations.file, key_node), "mapping keys must be text")
            key = str(key)
            if key in result:
                raise YamlSyntaxError(
                    _mark(locations.file, key_node),
                    f"duplicate key '{key}' in {format_path(path)}",
                )
            result[key] = _build(value_node, (*path, key), locations, loader, open_nodes)
        return result
    if isinstance(node, yaml.SequenceNode):
        return [
            _build(item, (*path, index), locations, loader, open_nodes)
            for index, item in enumerate(node.value)
        ]
    return _construct(loader, node, locations.file)


class _PurePythonNeeded(yaml.YAMLError):
    """The C parser's marks would differ from the pure-Python loader's here: read it in Python."""


def fast_loader_class() -> type | None:
    """yaml.SafeLoader on libyaml's C parser, or None when PyYAML was built without libyaml.

    Not yaml.CSafeLoader: its C composer recurses on the C stack and crashes the interpreter on
    deeply nested text (about 100 000 levels), where the Python composer raises RecursionError;
    composing in Python costs about the same as the C composer's building of Python nodes.
    libyaml marks some empty values (`{a: }`, `? key`) at the next token where PyYAML marks
    them just after the key, and resolves the non-specific tag `!` differently: a document with
    either is handed to the pure-Python loader. libyaml also accepts a few oddities PyYAML's
    scanner refuses (a `?` inside a plain scalar in a flow collection, a `#` right after a block
    scalar indicator, some tag characters); such text loads here and is refused without libyaml.
    """
    if not getattr(yaml, "__with_libyaml__", False):
        return None
    try:
        from yaml._yaml import CParser
    except ImportError:
        return None
    composer = yaml.composer.Composer

    class CParserSafeLoader(
        composer, CParser, yaml.constructor.SafeConstructor, yaml.resolver.Resolver
    ):
        """libyaml scanning and parsing; PyYAML's composer, safe constructor and resolver."""

        def __init__(self, stream: str) -> None:
            CParser.__init__(self, stream)
            composer.__init__(self)
            yaml.constructor.SafeConstructor.__init__(self)
            yaml.resolver.Resolver.__init__(self)

        def compose_node(self, parent: Any, index: Any) -> Any:
            event = self.peek_event()
            empty = isinstance(event, yaml.ScalarEvent) and not event.style and not event.value
            if empty or getattr(event, "tag", None) == "!":
                raise _PurePythonNeeded("an empty value or the non-specific tag")
            return composer.compose_node(self, parent, index)

    return CParserSafeLoader


FAST_LOADER: type | None = fast_loader_class()
"""The loader `parse_yaml` tries first; None means yaml.SafeLoader alone (set it so to compare)."""


def _single_node(loader: Any) -> tuple[Any, Any]:
    """The loader's one document node (None if empty) and the loader; disposed if it fails."""
    try:
        return loader.get_single_node(), loader
    except BaseException:
        loader.dispose()
        raise


def _compose(text: str) -> tuple[Any, Any]:
    """The document's root node (None if empty) and the loader to construct its values with.

    Tries FAST_LOADER; on any complaint about the text, yaml.SafeLoader reads it again, so that
    its error (message and mark) is the one raised, or its result is taken if it accepts it.
    Text with a tab goes to yaml.SafeLoader alone: libyaml accepts tabs as white space in places
    where PyYAML refuses them, and the two must accept the same files.
    """
    if FAST_LOADER is not None and "\t" not in text:
        try:
            return _single_node(FAST_LOADER(text))
        except (yaml.YAMLError, UnicodeError, ValueError, OverflowError):
            pass
    loader = yaml.SafeLoader(text)
    try:
        return _single_node(loader)
    except (ValueError, OverflowError) as error:  # e.g. "\U00110000": the scanner's chr() fails
        if isinstance(error, YamlSyntaxError):
            raise
        mark = loader.get_mark()
        raise yaml.MarkedYAMLError(problem=str(error), problem_mark=mark) from None


def parse_yaml(text: str, file: str = "<string>") -> tuple[Any, Locations]:
    """Parse one YAML document from text; raise YamlSyntaxError with its position on bad syntax."""
    check_limits(text, file)
    locations = Locations(file)
    loader = None
    try:
        node, loader = _compose(text)
        if node is None:
            return None, locations
        return _build(node, (), locations, loader), locations
    except yaml.MarkedYAMLError as error:
        mark = error.problem_mark or error.context_mark
        where = Mark(file, mark.line + 1, mark.column + 1) if mark is not None else Mark(file, 1, 1)
        raise YamlSyntaxError(where, str(error.problem or error.context or error)) from None
    except yaml.YAMLError as error:
        raise YamlSyntaxError(Mark(file, 1, 1), str(error)) from None
    except RecursionError:
        raise YamlSyntaxError(Mark(file, 1, 1), "the document nests too deeply") from None
    finally:
        if loader is not None:
            loader.dispose()


def load_yaml(path: str | Path) -> tuple[Any, Locations]:
    """Read and parse a YAML file; errors name the file.

    A file read again unchanged (same size, inode and modification time) in the same process
    is not parsed again by the same parser if it is small (at most 256 KiB; 64 files are
    kept): the robot description, say, is read by the mission loader, the world check and the
    kinematics. Each call gets its own copy of the values and marks, so a caller may change
    what it got.
    """
    path = Path(path)
    try:
        info = os.stat(path)
    except (OSError, ValueError):
        info = None  # read_source names the problem
    key = (str(path), info.st_ino, info.st_size, info.st_mtime_ns, FAST_LOADER) if info else None
    cached = _PARSED.get(key) if key else None
    if cached is None:
        cached = parse_yaml(read_source(path), str(path))
        if key is not None and stat.S_ISREG(info.st_mode) and info.st_size <= _CACHED_BYTES:
            if len(_PARSED) >= _PARSED_FILES:
                del _PARSED[next(iter(_PARSED))]
            _PARSED[key] = cached
    data, locations = cached
    return _copied(data), Locations(locations.file, dict(locations.marks))


#: How many parsed files load_yaml keeps (the oldest goes first): a mission, its includes, the
#: robot, world and camera files are a dozen.
_PARSED_FILES = 64
#: The largest file kept parsed (bytes): hand-written ones are a few kB; a big file is re-read.
_CACHED_BYTES = 256 * 1024
_PARSED: dict[tuple[Any, ...], tuple[Any, Locations]] = {}
"""(path as given, inode, size, mtime in ns, the parser) -> (data, locations)."""


def _copied(value: Any) -> Any:
    """A copy of parsed YAML data: its mappings and lists new, its scalars (immutable) shared."""
    if isinstance(value, dict):
        return {key: _copied(item) for key, item in value.items()}
    if isinstance(value, list):
        return [_copied(item) for item in value]
    return value


#: The largest YAML file read (bytes): hand-written files are a few kB; this refuses endless ones.
MAX_FILE_BYTES = 4 * 1024 * 1024
#: The deepest nesting of mappings and lists, counting what aliases bring in.
MAX_DEPTH = 64
#: The most values (scalars, mappings, lists) a document may hold once its aliases are expanded.
MAX_VALUES = 200_000


def read_source(path: str | Path, max_bytes: int = MAX_FILE_BYTES) -> str:
    """The UTF-8 text of a regular file of at most `max_bytes`; refuses FIFOs, devices, folders.

    The file is opened without blocking (a FIFO with no writer must not hang) and checked with
    fstat before a byte is read, so /dev/zero or a pipe is refused instead of read for ever.
    Raises FileNotFoundError (an OSError) naming the path for anything unreadable, and
    YamlSyntaxError for text that is not UTF-8.
    """
    path = Path(path)
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_NOCTTY", 0))
    except ValueError:  # a NUL byte in the path
        raise FileNotFoundError(f"{str(path)!r}: cannot read: the path holds a NUL byte") from None
    except OSError as error:
        reason = "the path is too long" if error.errno == errno.ENAMETOOLONG else None
        raise FileNotFoundError(
            f"{path}: cannot read: {reason or error.strerror or error}"
        ) from None
    try:
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode):
            kind = _file_kind(info.st_mode)
            raise FileNotFoundError(f"{path}: cannot read: {kind}, not a regular file")
        if info.st_size > max_bytes:
            raise FileNotFoundError(
                f"{path}: cannot read: {info.st_size} bytes, more than the {max_bytes} allowed"
            )
        os.set_blocking(fd, True)
        chunks, size = [], 0
        while size <= max_bytes:
            chunk = os.read(fd, min(1 << 20, max_bytes + 1 - size))
            if not chunk:
                break
            chunks.append(chunk)
            size += len(chunk)
        if size > max_bytes:  # it grew while being read
            raise FileNotFoundError(f"{path}: cannot read: more than {max_bytes} bytes")
    except OSError as error:
        if isinstance(error, FileNotFoundError):
            raise
        raise FileNotFoundError(f"{path}: cannot read: {error.strerror or error}") from None
    finally:
        os.close(fd)
    try:
        return b"".join(chunks).decode("utf-8")
    except UnicodeDecodeError as error:
        raise YamlSyntaxError(Mark(str(path), 1, 1), f"not UTF-8 text ({error.reason})") from None


def _file_kind(mode: int) -> str:
    kinds = (
        (stat.S_ISDIR, "a folder"),
        (stat.S_ISFIFO, "a FIFO"),
        (stat.S_ISCHR, "a character device"),
        (stat.S_ISBLK, "a block device"),
        (stat.S_ISSOCK, "a socket"),
    )
    return next((name for test, name in kinds if test(mode)), "a special file")


def _text_mark(text: str, file: str, position: int) -> Mark:
    """The line:col of a character index into text."""
    before = text[:position]
    line = before.count("\n") + 1
    return Mark(file, line, position - (before.rfind("\n") + 1) + 1)


def check_limits(
    text: str, file: str = "<string>", *, max_depth: int = MAX_DEPTH, max_values: int = MAX_VALUES
) -> None:
    """Refuse a document that nests deeper than max_depth or, once its aliases are expanded,
    holds more than max_values values; checked on the parser's event stream, before anything
    is built or expanded (so an alias bomb costs its own size, not its expansion's).

    Also reports characters YAML does not allow (control characters) at their own line:col.
    Raises YamlSyntaxError; a document with other syntax errors is left to the parser.
    """
    # libyaml's parser when there is one (an order of magnitude faster); it counts in bytes
    try:
        encoded = text.encode("utf-8")
        loader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
    except UnicodeEncodeError:  # lone surrogates: only the pure-Python reader takes them
        encoded, loader = b"", yaml.SafeLoader
    try:
        _count_events(yaml.parse(text, Loader=loader), file, max_depth, max_values)
    except yaml.reader.ReaderError as error:
        position = error.position
        if loader is not yaml.SafeLoader:  # a byte offset into the UTF-8 text
            position = len(encoded[:position].decode("utf-8", "ignore"))
        problem = f"character #x{error.character:04x} is not allowed in YAML ({error.reason})"
        raise YamlSyntaxError(_text_mark(text, file, position), problem) from None
    except yaml.YAMLError:
        if loader is yaml.SafeLoader:
            return  # other syntax errors: parse_yaml reports them with their marks
        # libyaml scans ahead of its events (and since PyYAML 6.0.5 stops at 1000 levels of
        # its own): the pure-Python parser, event by event, finds a limit before the error.
        try:
            _count_events(yaml.parse(text, Loader=yaml.SafeLoader), file, max_depth, max_values)
        except (yaml.YAMLError, ValueError, OverflowError) as error:
            if isinstance(error, YamlSyntaxError):
                raise
            return  # parse_yaml reports it with its mark


def _count_events(events: Any, file: str, max_depth: int, max_values: int) -> None:
    """check_limits on one parser's event stream: YamlSyntaxError at the first limit passed."""
    # Per open collection: [anchor, values inside, depth below]; per anchor: (values, depth).
    stack: list[list[Any]] = []
    anchors: dict[str, tuple[int, int]] = {}
    total = 0

    def add(values: int, depth: int, mark: Any) -> None:
        nonlocal total
        total += values
        where = len(stack) + depth
        if total > max_values:
            raise YamlSyntaxError(
                Mark(file, mark.line + 1, mark.column + 1),
                f"the document holds more than {max_values} values once its aliases are "
                "expanded (an alias bomb?)",
            )
        if where > max_depth:
            raise YamlSyntaxError(
                Mark(file, mark.line + 1, mark.column + 1),
                f"the document nests more than {max_depth} levels deep",
            )
        if stack:
            stack[-1][1] += values
            stack[-1][2] = max(stack[-1][2], depth + 1)

    for event in events:
        if isinstance(event, yaml.CollectionStartEvent):
            add(1, 0, event.start_mark)
            stack.append([event.anchor, 1, 0])
        elif isinstance(event, yaml.CollectionEndEvent):
            anchor, values, depth = stack.pop()
            if anchor is not None:
                anchors[anchor] = (values, depth)
        elif isinstance(event, yaml.ScalarEvent):
            add(1, 0, event.start_mark)
            if event.anchor is not None:
                anchors[event.anchor] = (1, 0)
        elif isinstance(event, yaml.AliasEvent):
            if event.anchor in anchors:
                values, depth = anchors[event.anchor]
                add(values, depth, event.start_mark)
            # an alias to an open or unknown anchor: the composer reports it


_EXPONENT_TEXT = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)[eE][-+]?\d+")


def number_text_hint(value: Any) -> str:
    """' (YAML reads 1e-3 as text: write 1.0e-3)' for text that is a number in exponent form
    YAML 1.1 does not read as one (it needs a dot and a signed exponent), else ''."""
    if not isinstance(value, str) or not _EXPONENT_TEXT.fullmatch(value.strip()):
        return ""
    mantissa, _, exponent = value.strip().replace("E", "e").partition("e")
    mantissa = mantissa if "." in mantissa else f"{mantissa}.0"
    exponent = exponent if exponent[0] in "+-" else f"+{exponent}"
    return f" (YAML reads {value.strip()} as text: write {mantissa}e{exponent})"


class NumberMessages(msgspec.Struct, frozen=True):
    """How `FieldReader.number` words its complaints.

    The templates are formatted with `value` (as written in the file), `number` (as a float) and
    `minimum`; each file format keeps the wording its users and tests already know.
    """

    not_number: str = "expected a number, got {value!r}"
    not_finite: str = "must be finite, got {number}"
    not_positive: str = "must be > 0, got {number}"
    below_minimum: str = "must be >= {minimum}, got {number}"


NUMBER_MESSAGES = NumberMessages()
"""Separate complaints for 'not a number' and 'not finite'; bounds quote the value as a float."""

FINITE_NUMBER_MESSAGES = NumberMessages(
    not_number="expected a finite number, got {value!r}",
    not_finite="expected a finite number, got {value!r}",
    not_positive="must be > 0, got {value}",
)
"""One 'expected a finite number' complaint; bounds quote the value as written."""


class FieldReader(Generic[E]):
    """Typed field access on `load_yaml` data; errors name file:line:col and the field path.

    Every method takes the mapping `data`, its `path` in the document and the `key` to read, and
    raises `error` (the caller's own exception class) with the text
    "file:line:col: path.key: what is wrong". A missing field is reported at the mapping's
    position; a bad value at the value's own. A `default` is returned as given, unchecked, when
    the key is absent (so None can stand for "not given"); without one the field is required.
    """

    def __init__(
        self,
        locations: Locations,
        error: type[E],
        *,
        messages: NumberMessages = NUMBER_MESSAGES,
    ) -> None:
        self.locations = locations
        self.error = error
        self.messages = messages

    def fail(self, path: Path_, message: str) -> E:
        """The error to raise for `path`: "file:line:col: path: message"."""
        return self.error(f"{self.locations.of(path)}: {format_path(path)}: {message}")

    def mapping(self, data: Any, path: Path_, known: set[str] | None = None) -> dict:
        """`data` itself, checked to be a mapping whose keys (if `known` is given) are known."""
        if not isinstance(data, dict):
            raise self.fail(path, f"expected a mapping, got {type(data).__name__}")
        if known is not None:
            for key in data:
                if key not in known:
                    raise self.fail(
                        (*path, key), f"unknown field; expected one of {', '.join(sorted(known))}"
                    )
        return data

    def get(self, data: Any, path: Path_, key: str | int, default: Any = ...) -> Any:
        """The raw value of `key`, of any type."""
        if key not in self.mapping(data, path):
            if default is ...:
                raise self.fail(path, f"missing field '{key}'")
            return default
        return data[key]

    def number(
        self,
        data: Any,
        path: Path_,
        key: str | int,
        *,
        minimum: float | None = None,
        positive: bool = False,
        default: Any = ...,
    ) -> float:
        """A finite int or float (not a bool), as a float; optionally > 0 or >= `minimum`."""
        value = self.get(data, path, key, default)
        if key not in data:
            return value
        where = (*path, key)
        words = self.messages
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise self.fail(where, words.not_number.format(value=value) + number_text_hint(value))
        try:
            number = float(value)
        except OverflowError:  # an integer literal too large for a float
            number = math.inf if value > 0 else -math.inf
        if not math.isfinite(number):
            raise self.fail(where, words.not_finite.format(value=value, number=number))
        if positive and number <= 0:
            raise self.fail(where, words.not_positive.format(value=value, number=number))
        if minimum is not None and number < minimum:
            raise self.fail(
                where, words.below_minimum.format(value=value, number=number, minimum=minimum)
            )
        return number

    def integer(
        self,
        data: Any,
        path: Path_,
        key: str | int,
        *,
        minimum: int | None = None,
        default: Any = ...,
    ) -> int:
        """A value written as an integer (4, not 4.0 or true), optionally >= `minimum`."""
        value = self.get(data, path, key, default)
        if key not in data:
            return value
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.fail((*path, key), f"expected a whole number, got {value!r}")
        if minimum is not None and value < minimum:
            raise self.fail((*path, key), f"must be >= {minimum}, got {value}")
        return value

    def whole(self, data: Any, path: Path_, key: str | int) -> int:
        """A number with no fractional part (4 or 4.0), as an int."""
        value = self.number(data, path, key)
        if not value.is_integer():
            raise self.fail((*path, key), f"expected a whole number, got {value}")
        return int(value)

    def vector(
        self, data: Any, path: Path_, key: str | int, length: int, default: Any = ...
    ) -> tuple[float, ...]:
        """A list of exactly `length` numbers, as floats; a bad item is named by its index."""
        value = self.get(data, path, key, default)
        if key not in data:
            return value
        where = (*path, key)
        if not isinstance(value, list) or len(value) != length:
            raise self.fail(where, f"expected a list of {length} numbers, got {value!r}")
        items = dict(enumerate(value))
        return tuple(self.number(items, where, i) for i in range(length))

    def text(self, data: Any, path: Path_, key: str | int, default: Any = ...) -> str:
        """A string with something other than white space in it."""
        value = self.get(data, path, key, default)
        if key not in data:
            return value
        if not isinstance(value, str) or not value.strip():
            raise self.fail((*path, key), f"expected non-empty text, got {value!r}")
        return value
