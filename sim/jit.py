"""How sim compiles its kernel with Numba: the options, the on-disk cache and the threads.

- :func:`njit` is ``numba.njit`` with the kernel's options: no fastmath (no reassociation, no
  fused multiply-add, no flush-to-zero: every lane's arithmetic is IEEE double precision in
  source order, so results are deterministic and the same on every x86-64 machine) and NumPy's
  error model (a float division by zero gives inf or NaN instead of raising, which also lets
  LLVM vectorise the stance loop).
- Compiled code is cached on disk, so only the first process compiles (BENCHMARKS.md says how
  long) and later ones load it. The cache is in ``NUMBA_CACHE_DIR`` when that is set, else in
  ``__pycache__`` next to these sources, else — a package installed read-only and run as
  another user — in ``~/.cache/slipevo-numba`` or ``$TMPDIR/slipevo-numba-<uid>``
  (:data:`CACHE_DIR`). An entry is valid for one content hash of all the kernel's source files
  (:data:`SOURCES`): the functions are compiled into one another, so a change to any of them
  must invalidate all (Numba on its own watches only each function's own file).
- Threads: a kernel call runs on :func:`threads` threads, all cores by default
  (``NUMBA_NUM_THREADS``), or ``SLIPEVO_THREADS`` when set — in every thread of the process
  (Numba's own count is per thread, and a new thread would start at all cores);
  :func:`set_threads` changes it for the calling thread. Kernel calls are serialised by
  :data:`LAUNCH_LOCK`: one call already uses every thread, and Numba's fallback threading
  layer (workqueue, where OpenMP is missing) must not be entered by two threads at once. A
  kernel call releases the GIL while it runs, so the Python work of another thread (another
  job of a job worker, between its kernel calls) goes on beside it.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
import threading
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar, overload

import numba
import numpy as np
from numba.core import caching, types
from numba.extending import intrinsic

#: Serialises kernel calls (see the module docstring).
LAUNCH_LOCK = threading.Lock()

_HERE = Path(__file__).resolve().parent
#: The kernel's source files: a cache entry is valid for one content of all of them.
SOURCES = tuple(_HERE / name for name in ("jit.py", "stance.py", "lane.py", "kernel.py"))


def _writable(directory: Path) -> bool:
    try:
        directory.mkdir(parents=True, exist_ok=True)
        tempfile.TemporaryFile(dir=directory).close()
    except OSError:
        return False
    return True


def _cache_dir() -> Path | None:
    """The first writable of the places in the module docstring (None: none is)."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        candidates = [Path(os.environ["NUMBA_CACHE_DIR"]) / "slipevo"]
    else:
        candidates = [
            _HERE / "__pycache__",
            Path.home() / ".cache" / "slipevo-numba",
            Path(tempfile.gettempdir()) / f"slipevo-numba-{os.getuid()}",
        ]
    return next((path for path in candidates if _writable(path)), None)


#: Where compiled code is cached (None: nowhere writable, every process compiles).
CACHE_DIR = _cache_dir()
_STAMP = hashlib.sha256(
    b"".join(path.read_bytes() for path in SOURCES) + numba.__version__.encode()
).hexdigest()


class _Locator(caching._CacheLocator):
    """Numba's cache locator for the kernel: :data:`CACHE_DIR`, stamped by all :data:`SOURCES`."""

    def __init__(self, py_func: Callable[..., Any], py_file: str) -> None:
        self._lineno = py_func.__code__.co_firstlineno

    def get_cache_path(self) -> str:
        return str(CACHE_DIR)

    def get_source_stamp(self) -> str:
        return _STAMP

    def get_disambiguator(self) -> str:
        return str(self._lineno)

    @classmethod
    def from_function(cls, py_func: Callable[..., Any], py_file: str) -> _Locator:
        return cls(py_func, py_file)


class _CacheImpl(caching.CompileResultCacheImpl):
    _locator_classes = [_Locator]  # noqa: RUF012 (Numba's own attribute)


class _Cache(caching.FunctionCache):
    _impl_class = _CacheImpl


_OPTIONS: dict[str, Any] = {"error_model": "numpy", "fastmath": False}


Function = TypeVar("Function", bound=Callable[..., Any])


@overload
def njit(function: Function, /) -> Function: ...
@overload
def njit(**options: Any) -> Callable[[Function], Function]: ...
def njit(*args: Any, **options: Any) -> Any:
    """``numba.njit`` with the kernel's options and cache (see the module docstring); used as
    ``@njit`` or ``@njit(parallel=True)``. (Typed as returning the function it compiles.)"""

    def wrap(function: Callable[..., Any]) -> Any:
        dispatcher = numba.njit(**{**_OPTIONS, **options})(function)
        if CACHE_DIR is not None:
            dispatcher._cache = _Cache(function)  # type: ignore[no-untyped-call]
        return dispatcher

    return wrap(args[0]) if args and callable(args[0]) else wrap


@intrinsic
def _take_next(typingctx: Any, counter: Any) -> Any:
    """Typing and code of :data:`take_next`: an LLVM ``atomicrmw add`` (Numba has no function
    for it)."""
    if not (isinstance(counter, types.Array) and counter.dtype == types.int64):
        return None

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        array = context.make_array(signature.args[0])(context, builder, args[0])
        one = context.get_constant(types.int64, 1)
        return builder.atomic_rmw("add", array.data, one, "monotonic")

    return types.int64(counter), codegen


#: ``take_next(counter)``, compiled code only: atomically add 1 to ``counter[0]`` (an int64
#: array) and return its value before, so that threads sharing one counter take distinct lanes
#: 0, 1, 2, … between them.
take_next: Callable[[np.ndarray], int] = _take_next  # type: ignore[assignment]


if CACHE_DIR is None:
    warnings.warn(
        "sim: no writable cache directory; the kernel compiles in every process", stacklevel=1
    )


def max_threads() -> int:
    """The most threads a kernel call can use in this process (``NUMBA_NUM_THREADS``)."""
    return int(numba.config.NUMBA_NUM_THREADS)  # type: ignore[attr-defined]


#: The process's thread count for kernel calls (``SLIPEVO_THREADS``; None: all cores).
PROCESS_THREADS = int(os.environ["SLIPEVO_THREADS"]) if os.environ.get("SLIPEVO_THREADS") else None
#: Whether the calling thread has its own count yet (``chosen``), per thread.
_thread = threading.local()


def threads() -> int:
    """Threads a kernel call from this thread uses now: its own count (:func:`set_threads`),
    else the process's (:data:`PROCESS_THREADS`, all cores when unset)."""
    if not getattr(_thread, "chosen", False):
        set_threads(PROCESS_THREADS)
    return int(numba.get_num_threads())


def set_threads(count: int | None) -> int:
    """Use ``count`` threads (None: all, :func:`max_threads`), at most :func:`max_threads`, for
    kernel calls from the calling thread; returns the count now in force."""
    count = max_threads() if count is None else max(1, min(int(count), max_threads()))
    numba.set_num_threads(count)
    _thread.chosen = True
    return count


if PROCESS_THREADS is not None:
    set_threads(PROCESS_THREADS)
