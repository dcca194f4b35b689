"""Cheap reads for pollers: ETags and 304s, long-polls, and everything rendered once.

A job's public record (JSON) and its figures are rendered once per *version* and kept in a
bounded in-process cache (:class:`Renderings`). The version is what the store says changes
whenever the rendering would (:class:`service.records.JobVersion`, one small query): while a
job is unchanged a read costs that query and no serialisation, and a figure is drawn once per
(job, figure, format) for as long as its inputs stay the same. Queries and renderings run in
the thread pool; on SQLite the version of a record is read on the event loop (a local read that
no writer blocks, in WAL mode, costs less than the hop), so an unchanged record is served there.
Elsewhere (PostgreSQL) concurrent polls of one job share its version queries
(:class:`SharedReads`): many pollers of a job cost about one query per round trip, not one each.

Every such read carries an ``ETag`` (a hash of the rendered bytes) and ``Cache-Control:
no-cache``; a request whose ``If-None-Match`` names it gets 304 without a body. With
``?wait=S`` (and ``If-None-Match``) the answer is held up to S seconds, the version checked
every :data:`WAIT_CHECK_SECONDS`: 200 as soon as the job changed, 304 when it did not in time —
a client follows a job with one request per change (a long-poll).
"""

from __future__ import annotations

import asyncio
import hashlib
import threading
import time
from collections import OrderedDict
from collections.abc import Awaitable, Callable, Hashable
from dataclasses import dataclass
from typing import Annotated

from fastapi import Header, Query, Request, Response, status
from pydantic import BaseModel
from starlette.concurrency import run_in_threadpool

from service.choices import MAX_WAIT_SECONDS
from service.records import Job
from service.schemas.common import Responses
from service.store import Store

#: How often a held read looks at the job again, seconds.
WAIT_CHECK_SECONDS = 0.2

WaitQuery = Annotated[
    float,
    Query(
        ge=0,
        le=MAX_WAIT_SECONDS,
        description="with If-None-Match: hold the answer up to this many seconds until the "
        "resource changes (200), else 304",
    ),
]
IfNoneMatchHeader = Annotated[
    str | None,
    Header(max_length=1000, description="the ETag of the version the client has: 304 if current"),
]

#: OpenAPI: the headers of a cached read and its 304.
ETAG_HEADERS = {
    "ETag": {"description": "the version of this answer", "schema": {"type": "string"}},
    "Cache-Control": {"description": "no-cache: revalidate", "schema": {"type": "string"}},
}
NOT_MODIFIED: Responses = {
    304: {"description": "Not modified since If-None-Match", "headers": ETAG_HEADERS}
}


@dataclass(frozen=True)
class Rendered:
    """One rendering: the version it was made from, its bytes and their ETag."""

    version: Hashable
    content: bytes
    etag: str


def etag_of(content: bytes) -> str:
    """The ETag of a rendering: a hash of its bytes (a strong tag, quoted)."""
    return '"' + hashlib.blake2b(content, digest_size=12).hexdigest() + '"'


class Renderings:
    """Renderings by key (e.g. ``("job", id)``), the most recently used first; at most
    ``max_items`` of them and ``max_bytes`` in all. A key is rendered by one thread at a time,
    so concurrent requests for a new figure draw it once."""

    def __init__(self, max_items: int = 4096, max_bytes: int = 128 * 2**20) -> None:
        self.max_items, self.max_bytes = max_items, max_bytes
        self._items: OrderedDict[Hashable, Rendered] = OrderedDict()
        self._bytes = 0
        self._lock = threading.Lock()
        self._key_locks: dict[Hashable, threading.Lock] = {}

    def get(self, key: Hashable, version: Hashable, render: Callable[[], bytes]) -> Rendered:
        """The rendering of ``key`` at ``version``, rendered now if it is not cached."""
        found = self.cached(key, version)
        if found is not None:
            return found
        with self._lock:
            key_lock = self._key_locks.setdefault(key, threading.Lock())
        try:
            with key_lock:
                found = self.cached(key, version)
                if found is None:
                    content = render()
                    found = Rendered(version, content, etag_of(content))
                    self._store(key, found)
        finally:  # a render that raises (e.g. a 422 of its input) leaves no lock behind
            with self._lock:
                self._key_locks.pop(key, None)
        return found

    def cached(self, key: Hashable, version: Hashable) -> Rendered | None:
        """The rendering of ``key`` at ``version`` if it is cached."""
        with self._lock:
            found = self._items.get(key)
            if found is None or found.version != version:
                return None
            self._items.move_to_end(key, last=False)
            return found

    def _store(self, key: Hashable, rendered: Rendered) -> None:
        with self._lock:
            old = self._items.pop(key, None)
            self._bytes -= 0 if old is None else len(old.content)
            self._items[key] = rendered
            self._items.move_to_end(key, last=False)
            self._bytes += len(rendered.content)
            while self._items and (
                len(self._items) > self.max_items or self._bytes > self.max_bytes
            ):
                _, dropped = self._items.popitem(last=True)
                self._bytes -= len(dropped.content)


class SharedReads:
    """Reads by key (e.g. a job's version) that concurrent requests share: a request joins the
    read of its key that has not started yet, or schedules one. A read that has started is
    never joined, so every answer comes from a read that began after its request arrived (as
    fresh as a read of its own)."""

    def __init__(self) -> None:
        self._next: dict[Hashable, asyncio.Future[object]] = {}
        self._running: set[asyncio.Task[None]] = set()  # referenced until done (asyncio's rule)

    async def read(self, key: Hashable, query: Callable[[], object]) -> object:
        """The result of ``query()`` run in the thread pool by a read that starts after now
        (its exception, if it raised)."""
        loop = asyncio.get_running_loop()
        future = self._next.get(key)
        if future is None or future.get_loop() is not loop:  # (a test's app outlives its loop)
            future = loop.create_future()
            self._next[key] = future
            task = asyncio.ensure_future(self._run(key, future, query))
            self._running.add(task)
            task.add_done_callback(self._running.discard)
        return await asyncio.shield(future)

    async def _run(
        self, key: Hashable, future: asyncio.Future[object], query: Callable[[], object]
    ) -> None:
        del self._next[key]  # from here on, newcomers schedule the next read
        try:
            future.set_result(await run_in_threadpool(query))
        except Exception as error:  # handed to every request that shares the read
            future.set_exception(error)


def matches(if_none_match: str | None, etag: str) -> bool:
    """Whether ``If-None-Match`` names ``etag`` (or is ``*``); weak tags compare equal."""
    if not if_none_match:
        return False
    tags = {tag.strip().removeprefix("W/") for tag in if_none_match.split(",")}
    return "*" in tags or etag in tags


async def conditional(
    current: Callable[[], Awaitable[Rendered]],
    *,
    media_type: str,
    if_none_match: str | None = None,
    wait: float = 0.0,
    headers: Callable[[], dict[str, str]] | None = None,
    check_every: float = WAIT_CHECK_SECONDS,
) -> Response:
    """200 with the current rendering, or 304 while it still matches ``If-None-Match``
    (held up to ``wait`` seconds for a change, ``current`` called again every ``check_every``
    seconds); ``headers`` (called after ``current``) adds headers to a 200."""
    deadline = time.monotonic() + (wait if if_none_match else 0.0)
    while True:
        rendered = await current()
        cache = {"ETag": rendered.etag, "Cache-Control": "no-cache"}
        if not matches(if_none_match, rendered.etag):
            extra = {} if headers is None else headers()
            return Response(rendered.content, media_type=media_type, headers={**cache, **extra})
        left = deadline - time.monotonic()
        if left <= 0:
            return Response(status_code=status.HTTP_304_NOT_MODIFIED, headers=cache)
        await asyncio.sleep(min(check_every, left))


def in_threadpool(current: Callable[[], Rendered]) -> Callable[[], Awaitable[Rendered]]:
    """``current`` (which may query and render) as :func:`conditional` takes it, run in the
    thread pool."""

    async def run() -> Rendered:
        return await run_in_threadpool(current)

    return run


def json_of(model: BaseModel) -> bytes:
    """A pydantic model as the API's JSON bytes."""
    return model.model_dump_json().encode()


#: How often a held list read (``GET /v1/jobs?wait=``, ``GET /v1/studies?wait=``) reads its
#: page again, seconds: a page costs a query and its rendering (no version to compare), so once
#: a second, what a poller used to cost.
LIST_CHECK_SECONDS = 1.0


async def page_response(
    page: Callable[[], BaseModel], *, if_none_match: str | None, wait: float
) -> Response:
    """A list page (``page`` queries and builds it, in the thread pool) as JSON with the ETag of
    its content: 304 while it matches ``If-None-Match``, held up to ``wait`` seconds for a
    change (the page read again every :data:`LIST_CHECK_SECONDS`)."""

    def current() -> Rendered:
        content = json_of(page())
        return Rendered(None, content, etag_of(content))

    return await conditional(
        in_threadpool(current),
        media_type="application/json",
        if_none_match=if_none_match,
        wait=wait,
        check_every=LIST_CHECK_SECONDS,
    )


async def record_response(
    request: Request,
    store: Store,
    job_id: str,
    public: Callable[[Job], BaseModel],
    *,
    if_none_match: str | None,
    wait: float,
) -> Response:
    """The public record ``public(job)`` of a job or analysis: rendered once per version of the
    job, with its ETag, a 304 and a long-poll (see the module)."""
    return await versioned_response(
        request,
        (public.__qualname__, job_id),
        store,
        lambda: store.job_version(job_id),
        lambda: public(store.get_job(job_id)),
        if_none_match=if_none_match,
        wait=wait,
    )


async def versioned_response(
    request: Request,
    key: Hashable,
    store: Store,
    version_of: Callable[[], Hashable],
    public: Callable[[], BaseModel],
    *,
    if_none_match: str | None,
    wait: float,
) -> Response:
    """The public record ``public()`` of the resource ``key`` whose version ``version_of()``
    reads (a job's, a study's): rendered once per version, with its ETag, a 304 and a
    long-poll (see the module)."""
    renderings: Renderings = request.app.state.renderings
    shared: SharedReads = request.app.state.shared_reads

    def render(version: Hashable) -> Rendered:
        return renderings.get(key, version, lambda: json_of(public()))

    async def current() -> Rendered:
        if store.reads_are_local:  # an unchanged record costs no thread-pool hop
            version: Hashable = version_of()
        else:
            version = await shared.read(("version", key), version_of)
        found = renderings.cached(key, version)
        return found if found is not None else await run_in_threadpool(render, version)

    return await conditional(
        current, media_type="application/json", if_none_match=if_none_match, wait=wait
    )
