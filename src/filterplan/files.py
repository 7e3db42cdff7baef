"""Files that travel between people and tools: checked reads, safe YAML, atomic writes.

- **Reads**: :func:`check_input_file` refuses directories, FIFOs and devices before opening;
  :func:`read_bytes` also caps the size. Every file read this way is remembered (per command,
  see :func:`tracking_inputs`) so that no output can overwrite an input.
- **Paths inside data files** (:func:`resolve_data_path`) are resolved against their file, ``..``
  allowed, and checked for the expected suffix and kind before anything is read. A path written
  ``data:<path>`` is in the external data folder instead (:func:`locate_data_path`:
  ``$FILTERPLAN_DATA``, else ``../shared/data``, see :mod:`filterplan.resources`), so a packaged
  scenario can name the DFKI track from an installed wheel as well as from a checkout. While such a
  file is read (:func:`referenced`), readers quote its content through :func:`shown`, which then
  withholds it: an error must not become a way to read arbitrary files.
- **YAML** (:func:`load_yaml`): size capped, nesting and alias expansion bounded before the
  document is built (a 700-byte "billion laughs" is refused), only plain YAML types.
- **Writes** (:class:`Outputs`, :func:`atomic_write`): a temporary file in the same folder,
  renamed over the target only once every output of the command is complete; an output that is
  also an input is refused.

Example::

    with Outputs() as outs:
        outs.claim("plan.json", "--out")
        outs.write("plan.json", text)      # nothing is renamed into place before the end
"""

from __future__ import annotations

import contextlib
import contextvars
import os
import stat
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from filterplan.errors import InputError
from filterplan.resources import DATA_ENV, data_dir

__all__ = [
    "MAX_YAML_BYTES",
    "MAX_TEXT_BYTES",
    "check_input_file",
    "read_bytes",
    "read_text",
    "resolve_data_path",
    "locate_data_path",
    "EXTERNAL_DATA_PREFIX",
    "referenced",
    "shown",
    "load_yaml",
    "tracking_inputs",
    "note_input",
    "Outputs",
    "atomic_write",
    "staged_folder",
    "mark_interrupted",
    "interrupted",
]

#: A path inside a data file that starts with this is in the external data folder.
EXTERNAL_DATA_PREFIX = "data:"

#: YAML documents (scenarios, ROS map metadata) are small; bigger files are refused unread.
MAX_YAML_BYTES = 1 << 20
#: Text data files (class tables, .scen lists); maps are bounded by their cell count instead.
MAX_TEXT_BYTES = 64 << 20
#: Nodes a YAML document may expand to (aliases counted at their full size) and its depth.
MAX_YAML_NODES = 100_000
MAX_YAML_DEPTH = 64

_KINDS = (
    (stat.S_ISDIR, "a directory"),
    (stat.S_ISFIFO, "a FIFO (named pipe)"),
    (stat.S_ISCHR, "a character device"),
    (stat.S_ISBLK, "a block device"),
    (stat.S_ISSOCK, "a socket"),
)


# -- interruption ------------------------------------------------------------------------------
_INTERRUPTED = False


def mark_interrupted(value: bool = True) -> None:
    """Record a Ctrl-C (the CLI's SIGINT handler calls this): from now on no output of this
    process is committed, even if the KeyboardInterrupt itself was swallowed somewhere (Python
    ignores exceptions raised inside finalizers and weakref callbacks). ``False`` clears it
    (the CLI does, as each command starts)."""
    global _INTERRUPTED
    _INTERRUPTED = value


def interrupted() -> bool:
    """Whether :func:`mark_interrupted` was called."""
    return _INTERRUPTED


def _refuse_if_interrupted() -> None:
    if _INTERRUPTED:
        raise KeyboardInterrupt


# -- inputs ------------------------------------------------------------------------------------
_inputs: contextvars.ContextVar[set[str] | None] = contextvars.ContextVar(
    "filterplan_inputs", default=None
)
_withheld: contextvars.ContextVar[str | None] = contextvars.ContextVar(
    "filterplan_withheld", default=None
)


@contextlib.contextmanager
def tracking_inputs() -> Iterator[set[str]]:
    """Remember every file read inside the block (the CLI wraps each command in one)."""
    seen: set[str] = set()
    token = _inputs.set(seen)
    try:
        yield seen
    finally:
        _inputs.reset(token)


def note_input(path: str | os.PathLike[str]) -> None:
    """Record ``path`` as an input of the current command (no-op outside tracking_inputs)."""
    seen = _inputs.get()
    if seen is not None:
        with contextlib.suppress(OSError, ValueError):
            seen.add(os.path.realpath(path))


def check_input_file(path: str | os.PathLike[str], what: str) -> Path:
    """``path`` if it is a readable regular file (symlinks followed); InputError otherwise."""
    p = Path(path)
    try:
        st = p.stat()
    except FileNotFoundError:
        raise InputError(f"{what} file not found: {p}") from None
    except OSError as e:  # ENAMETOOLONG, ELOOP, EACCES on a parent, ...
        raise InputError(f"cannot open {what} file {p}: {e.strerror or e}") from None
    except ValueError:  # an embedded NUL byte
        raise InputError(f"{what} path is not a valid file name: {p!r}") from None
    for test, kind in _KINDS:
        if test(st.st_mode):
            raise InputError(f"{what} path is {kind}, not a file: {p}")
    if not os.access(p, os.R_OK):
        raise InputError(f"{what} file is not readable: {p}")
    note_input(p)
    return p


def read_bytes(path: str | os.PathLike[str], what: str, max_bytes: int = MAX_TEXT_BYTES) -> bytes:
    """The bytes of a regular file of at most ``max_bytes``; InputError otherwise."""
    p = check_input_file(path, what)
    try:
        with p.open("rb") as f:
            data = f.read(max_bytes + 1)
    except OSError as e:
        raise InputError(f"cannot read {what} {p}: {e.strerror or e}") from None
    if len(data) > max_bytes:
        raise InputError(f"{p.name}: {what} is larger than the limit of {_size(max_bytes)}")
    return data


def read_text(path: str | os.PathLike[str], what: str, max_bytes: int = MAX_TEXT_BYTES) -> str:
    """:func:`read_bytes` decoded as UTF-8."""
    p = Path(path)
    try:
        return read_bytes(p, what, max_bytes).decode("utf-8")
    except UnicodeDecodeError:
        raise InputError(f"{p.name}: {what} is not a UTF-8 text file") from None


def _size(n: int) -> str:
    return f"{n >> 20} MiB" if n >= 1 << 20 else f"{n >> 10} KiB"


# -- paths inside data files ------------------------------------------------------------------
def resolve_data_path(
    value: Any,
    base: str | os.PathLike[str],
    field: str,
    suffixes: tuple[str, ...],
    what: str,
) -> Path:
    """The file a data file names in ``field``: relative to the folder of ``base`` (``..``
    allowed) or, written ``data:<path>``, in the external data folder; with one of ``suffixes``
    (lower case, e.g. ``(".map",)``; empty: any) and a regular, readable file. The named file's
    content is not read here.

    Examples
    --------
    >>> from filterplan.files import resolve_data_path
    >>> from filterplan.resources import domain_path
    >>> scenario = domain_path("scenarios", "outdoor.yaml")
    >>> resolve_data_path("../outdoor/outdoor.png", scenario, "map", (".png",), "map").name
    'outdoor.png'
    """
    source = Path(base).name
    p = locate_data_path(value, base, field)
    if suffixes and not any(p.name.lower().endswith(s) for s in suffixes):
        raise InputError(
            f"{source}: {field}: {value!r} is not a {what} file (its name must end in "
            f"{', '.join(suffixes)})"
        )
    if not os.path.exists(p):  # a dangling symlink too
        if value.startswith(EXTERNAL_DATA_PREFIX):
            raise InputError(
                f"{source}: {field}: {value!r} not found in the external data folder "
                f"({p}; {DATA_ENV} names that folder)"
            )
        raise InputError(f"{source}: {field}: file {p} not found")
    try:
        check_input_file(p, what)
    except InputError as e:
        raise InputError(f"{source}: {field}: {e}") from None
    return p


def locate_data_path(value: Any, base: str | os.PathLike[str], field: str = "path") -> Path:
    """Where a path written in the data file ``base`` points, before any check of the file.

    A relative path is taken from the folder of ``base``; ``data:<path>`` from the external
    data folder (:func:`filterplan.resources.data_dir`: ``$FILTERPLAN_DATA``, else
    ``../shared/data``), and when there is none the :class:`InputError` says to set
    ``FILTERPLAN_DATA``. :func:`resolve_data_path` also checks the file.

    Examples
    --------
    >>> from unittest import mock
    >>> from filterplan.files import locate_data_path
    >>> locate_data_path("maps/a.png", "/srv/scenarios/s.yaml").as_posix()
    '/srv/scenarios/maps/a.png'
    >>> with mock.patch.dict("os.environ", {"FILTERPLAN_DATA": "/"}):
    ...     locate_data_path("data:dfki_test_track/terrain.tif", "s.yaml").as_posix()
    '/dfki_test_track/terrain.tif'
    """
    source = Path(base).name
    if not isinstance(value, str) or not value.strip():
        raise InputError(f"{source}: {field}: must be a file name, got {value!r}")
    if "\x00" in value:
        raise InputError(f"{source}: {field}: file name contains a NUL byte")
    if value.startswith(EXTERNAL_DATA_PREFIX):
        rel = Path(value[len(EXTERNAL_DATA_PREFIX) :])
        if rel.is_absolute() or not rel.parts or ".." in rel.parts:
            raise InputError(
                f"{source}: {field}: {value!r}: write data:<path inside the external data folder>"
            )
        try:
            folder = data_dir()
        except InputError as e:  # FILTERPLAN_DATA set but wrong
            raise InputError(f"{source}: {field}: {value!r}: {e}") from None
        if folder is None:
            raise InputError(
                f"{source}: {field}: {value!r} is in the external data folder, which is not "
                f"here: set {DATA_ENV} to it (default ../shared/data)"
            )
        return folder / rel
    rel = Path(value)
    return rel if rel.is_absolute() else Path(base).parent / rel


@contextlib.contextmanager
def referenced(source: str) -> Iterator[None]:
    """Read a file named inside another one (``source``: "s.yaml: map"): errors stay one line
    but :func:`shown` withholds the named file's content from them."""
    token = _withheld.set(source)
    try:
        yield
    finally:
        _withheld.reset(token)


def shown(content: Any) -> str:
    """How a reader quotes file content in an error: ``repr`` normally, a placeholder while the
    file is one named by another file (:func:`referenced`)."""
    if _withheld.get() is not None:
        return "(content not shown)"
    text = repr(content)
    return text if len(text) <= 80 else f"{text[:77]}..."


# -- YAML --------------------------------------------------------------------------------------
def load_yaml(
    path: str | os.PathLike[str],
    what: str,
    *,
    max_bytes: int = MAX_YAML_BYTES,
    max_nodes: int = MAX_YAML_NODES,
    max_depth: int = MAX_YAML_DEPTH,
) -> Any:
    """Parse a YAML file safely: plain types only, size, depth and alias expansion bounded.

    The event stream is checked before any object is built, so a document whose aliases
    expand to more than ``max_nodes`` nodes costs nothing. InputError (one line) otherwise.
    """
    import yaml

    p = Path(path)
    text = read_text(p, what, max_bytes)
    loader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
    try:
        _check_events(yaml.parse(text, Loader=loader), max_nodes, max_depth)
        return yaml.load(text, Loader=loader)  # noqa: S506 - a SafeLoader
    except _YamlLimit as e:
        raise InputError(f"{p.name}{e.where}: {e}") from None
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = f" line {mark.line + 1}" if mark is not None else ""
        problem = getattr(e, "problem", None) or type(e).__name__
        raise InputError(f"{p.name}{where}: not valid YAML ({problem})") from None
    except ValueError as e:  # e.g. an integer over Python's 4300-digit limit
        reason = str(e).split(":")[0].splitlines()[0][:80] if str(e) else type(e).__name__
        raise InputError(f"{p.name}: not valid YAML ({reason})") from None
    except RecursionError:
        raise InputError(f"{p.name}: YAML nested too deeply") from None


class _YamlLimit(Exception):
    def __init__(self, message: str, mark: Any) -> None:
        super().__init__(message)
        self.where = f" line {mark.line + 1}" if mark is not None else ""


def _check_events(events: Any, max_nodes: int, max_depth: int) -> None:
    """Count the nodes of the expanded document from its events: an alias counts as the size
    of its anchor's node, which is complete when the alias comes (else it is recursive)."""
    import yaml

    size: dict[str, int] = {}
    open_anchors: set[str] = set()
    stack: list[list[Any]] = [[None, 0]]  # [anchor, nodes so far]
    total = 0
    for ev in events:
        if isinstance(ev, yaml.AliasEvent):
            n = size.get(ev.anchor)
            if n is None:
                kind = "recursive" if ev.anchor in open_anchors else "undefined"
                raise _YamlLimit(f"{kind} alias *{ev.anchor}", ev.start_mark)
            stack[-1][1] += n
        elif isinstance(ev, yaml.ScalarEvent):
            stack[-1][1] += 1
            if ev.anchor is not None:
                size[ev.anchor] = 1
        elif isinstance(ev, yaml.CollectionStartEvent):
            if len(stack) > max_depth:
                raise _YamlLimit(f"nested deeper than {max_depth} levels", ev.start_mark)
            if ev.anchor is not None:
                open_anchors.add(ev.anchor)
            stack.append([ev.anchor, 1])
        elif isinstance(ev, yaml.CollectionEndEvent):
            anchor, n = stack.pop()
            stack[-1][1] += n
            if anchor is not None:
                open_anchors.discard(anchor)
                size[anchor] = n
        else:
            continue
        total = stack[0][1] + sum(s[1] for s in stack[1:])
        if total > max_nodes:
            raise _YamlLimit(
                f"document expands to more than {max_nodes} nodes (aliases counted in full)",
                getattr(ev, "start_mark", None),
            )


# -- outputs -----------------------------------------------------------------------------------
def _same_file(a: Path, b: str) -> bool:
    try:
        return os.path.realpath(a) == b or (a.exists() and os.path.samefile(a, b))
    except OSError:
        return False


class Outputs:
    """The output files of one command, written all together at the end or not at all.

    :meth:`claim` checks a path early (not an input, not a folder, its folder exists);
    :meth:`write` / :meth:`temp` stage content in a temporary file beside the target; leaving
    the ``with`` block without an exception renames every staged file into place (SIGINT held
    back meanwhile), with one removes them and leaves the targets untouched.
    """

    def __init__(self) -> None:
        self._staged: list[tuple[Path, Path]] = []
        self._claimed: dict[str, str] = {}

    def claim(self, path: str | os.PathLike[str], option: str) -> Path:
        """Check an output path before the work starts; returns it as a Path."""
        p = Path(path)
        name = str(p)
        if not name or name.endswith(os.sep):
            raise InputError(f"{option}: {name!r} is not a file name")
        parent = p.parent if str(p.parent) else Path(".")
        try:
            if p.is_dir():
                raise InputError(f"{option}: {p} is a directory, not a file")
            if not parent.is_dir():
                raise InputError(f"{option}: cannot write {p}: folder {parent} does not exist")
            if len(p.name.encode()) > 240:  # the temporary name adds a few characters
                raise InputError(f"{option}: file name is too long ({len(p.name)} characters)")
        except OSError as e:
            raise InputError(f"{option}: cannot write {p}: {e.strerror or e}") from None
        real = os.path.realpath(p)
        if real in self._claimed:
            raise InputError(f"{option} and {self._claimed[real]} name the same file {p}")
        self._check_not_input(p, option)
        self._claimed[real] = option
        return p

    def claim_figure(self, path: str | os.PathLike[str], option: str) -> Path:
        """:meth:`claim` for a figure: its suffix must be a format matplotlib writes."""
        from matplotlib.backend_bases import FigureCanvasBase

        p = Path(path)
        kinds = FigureCanvasBase.get_supported_filetypes()
        if p.suffix.lower().lstrip(".") not in kinds:
            raise InputError(
                f"{option}: cannot write a figure as {p.suffix or 'a file without suffix'!r}; "
                f"use one of {', '.join('.' + k for k in sorted(kinds))}"
            )
        return self.claim(p, option)

    def _check_not_input(self, p: Path, option: str) -> None:
        for used in _inputs.get() or ():
            if _same_file(p, used):
                raise InputError(f"{option}: {p} is an input of this command; choose another name")

    def temp(self, path: str | os.PathLike[str]) -> Path:
        """A fresh temporary path beside ``path`` (same suffix) to write into; it replaces
        ``path`` when the block ends without an error."""
        import tempfile

        p = Path(path)
        if os.path.realpath(p) not in self._claimed:
            self.claim(p, str(p))
        parent = p.parent if str(p.parent) else Path(".")
        try:
            fd, tmp = tempfile.mkstemp(
                prefix=f".{p.stem[:40]}.", suffix=f".tmp{p.suffix}", dir=parent
            )
        except OSError as e:
            raise InputError(f"cannot write {p}: {e.strerror or e}") from None
        os.close(fd)
        self._staged.append((Path(tmp), p))
        return Path(tmp)

    def write(self, path: str | os.PathLike[str], data: str | bytes) -> Path:
        """Stage ``data`` (text is UTF-8) for ``path``."""
        tmp = self.temp(path)
        raw = data.encode("utf-8") if isinstance(data, str) else data
        try:
            with open(tmp, "wb") as f:
                f.write(raw)
                f.flush()
                os.fsync(f.fileno())
        except OSError as e:
            raise InputError(f"cannot write {path}: {e.strerror or e}") from None
        return Path(path)

    def commit(self) -> list[Path]:
        """Rename every staged file into place; returns the targets."""
        import signal
        import threading

        _refuse_if_interrupted()
        for tmp, target in self._staged:
            # inputs read after the claim (a scenario's map, a table found by lookup) count too
            self._check_not_input(target, str(target))
            if not tmp.is_file():
                raise InputError(f"cannot write {target}: its temporary file disappeared")
        main = threading.current_thread() is threading.main_thread()
        mask = hasattr(signal, "pthread_sigmask") and main
        if mask:
            old = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT, signal.SIGTERM})
        try:
            for tmp, target in self._staged:
                _set_mode(tmp, target)
                os.replace(tmp, target)
        except OSError as e:
            raise InputError(f"cannot write {target}: {e.strerror or e}") from None
        finally:
            if mask:
                signal.pthread_sigmask(signal.SIG_SETMASK, old)
        done = [t for _, t in self._staged]
        self._staged = []
        return done

    def abort(self) -> None:
        """Remove every staged temporary file (the targets are untouched)."""
        for tmp, _ in self._staged:
            with contextlib.suppress(OSError):
                tmp.unlink()
        self._staged = []

    def __enter__(self) -> Outputs:
        return self

    def __exit__(self, exc_type: Any, exc: Any, tb: Any) -> None:
        if exc_type is None:
            try:
                self.commit()
            finally:
                self.abort()
        else:
            self.abort()


@contextlib.contextmanager
def staged_folder(path: str | os.PathLike[str], option: str) -> Iterator[Path]:
    """A temporary folder beside ``path`` to write a command's output folder into; when the
    block ends without an error its files are moved into ``path`` (files of ``path`` that the
    command did not write stay as they were), else it is removed and ``path`` is untouched."""
    import shutil
    import tempfile

    target = Path(path)
    if target.exists() and not target.is_dir():
        raise InputError(f"{option}: {target} exists and is not a folder")
    parent = target.parent if str(target.parent) else Path(".")
    if not parent.is_dir():
        raise InputError(f"{option}: folder {parent} does not exist")
    for used in _inputs.get() or ():
        if used == os.path.realpath(target) or used.startswith(os.path.realpath(target) + os.sep):
            raise InputError(f"{option}: {target} holds an input of this command")
    try:
        tmp = Path(tempfile.mkdtemp(prefix=f".{target.name[:40]}.", suffix=".tmp", dir=parent))
    except OSError as e:
        raise InputError(f"{option}: cannot write into {parent}: {e.strerror or e}") from None
    try:
        yield tmp
        _merge_folder(tmp, target)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def _merge_folder(tmp: Path, target: Path) -> None:
    import signal
    import threading

    mask = hasattr(signal, "pthread_sigmask") and threading.current_thread() is (
        threading.main_thread()
    )
    if mask:
        old = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT, signal.SIGTERM})
    try:
        _refuse_if_interrupted()
        if not target.exists():
            os.replace(tmp, target)
            return
        for src in sorted(tmp.rglob("*")):
            dst = target / src.relative_to(tmp)
            if src.is_dir():
                dst.mkdir(exist_ok=True)
            else:
                os.replace(src, dst)
    except OSError as e:
        raise InputError(f"cannot write into {target}: {e.strerror or e}") from None
    finally:
        if mask:
            signal.pthread_sigmask(signal.SIG_SETMASK, old)


_UMASK: int | None = None


def _set_mode(tmp: Path, target: Path) -> None:
    """Give the new file the mode the old one had, else the usual 0666 & ~umask (mkstemp
    makes 0600 files)."""
    global _UMASK
    try:
        mode = stat.S_IMODE(target.stat().st_mode)
    except OSError:
        if _UMASK is None:
            _UMASK = os.umask(0)
            os.umask(_UMASK)
        mode = 0o666 & ~_UMASK
    with contextlib.suppress(OSError):
        os.chmod(tmp, mode)


def atomic_write(path: str | os.PathLike[str], data: str | bytes) -> Path:
    """Write one file atomically: readers see the old content or the new, never a part."""
    with Outputs() as outs:
        outs.write(path, data)
    return Path(path)
