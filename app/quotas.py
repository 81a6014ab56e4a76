"""Who submitted a request, and how many of one client's jobs may wait for a worker.

The client of a request is its peer address (``scope["client"]``), as the front door
(:class:`app.security.Guard`) records it in :data:`CLIENT` for the request's context; behind a proxy
every request has the proxy's address, so the limit is then the proxy's. Jobs submitted outside a
request (the CLI, a requeue at start-up) have no client and only the queue's cap applies.

:class:`ClientQueues` keeps, per client, the ids of the jobs it submitted that may still be waiting
(``accepted``); a submission beyond ``max_queued_per_client`` is a :class:`~app.errors.TooManyQueued`
(a 429 with ``Retry-After`` naming ``AXLELOAD_MAX_QUEUED_PER_CLIENT``). The ids are kept in this
process: services sharing a job store each count the submissions they received. At most
:data:`MAX_CLIENTS` clients are kept: past that, those with no job still waiting are forgotten, then
(when still too many wait) the least recently seen, so that a stream of new addresses cannot grow it.
"""
from __future__ import annotations

import asyncio
import threading
from collections import OrderedDict
from contextvars import ContextVar
from typing import TYPE_CHECKING

from .errors import TooManyQueued

if TYPE_CHECKING:
    from .store import JobStore

#: Most clients whose waiting jobs are counted at once (each keeps at most its limit of job ids).
MAX_CLIENTS = 4096

#: The client of the request being served (its address), or None outside a request.
CLIENT: ContextVar[str | None] = ContextVar("axleload_client", default=None)


def client_of(scope) -> str | None:
    """A request's client: its peer address (None when the server does not say)."""
    peer = scope.get("client")
    return str(peer[0]) if peer else None


class ClientQueues:
    """Per-client count of jobs waiting to run, against ``limit``."""

    def __init__(self, store: JobStore, limit: int, max_clients: int = MAX_CLIENTS):
        self.store, self.limit, self.max_clients = store, limit, max_clients
        self._jobs: OrderedDict[str, list[str]] = OrderedDict()  # least recently seen first
        self._lock = threading.Lock()

    def __len__(self) -> int:
        return len(self._jobs)

    def check(self, client: str | None) -> None:
        """Refuse (:class:`TooManyQueued`) a new job of ``client`` when it has ``limit`` jobs waiting."""
        if client is None:
            return
        with self._lock:
            ids = self._jobs.get(client, [])
            if len(ids) >= self.limit:  # only then ask the store which of them still wait
                waiting = self.store.unfinished_among(ids, ("accepted",))
                ids = [i for i in ids if i in waiting]
                if ids:
                    self._jobs[client] = ids
                else:
                    self._jobs.pop(client, None)
            if len(ids) >= self.limit:
                raise TooManyQueued(f"this client ({client}) has {len(ids)} jobs waiting to run, the limit per client "
                                    f"(AXLELOAD_MAX_QUEUED_PER_CLIENT) is {self.limit}; submit again later")

    def add(self, client: str | None, job_id: str) -> None:
        if client is None:
            return
        with self._lock:
            self._jobs.setdefault(client, []).append(job_id)
            self._jobs.move_to_end(client)
            if len(self._jobs) > self.max_clients:
                self._shrink()

    def _shrink(self) -> None:
        """Forget the clients none of whose jobs still wait, then the least recently seen, down to three
        quarters of :attr:`max_clients` (so that this runs once per many new clients, not at each)."""
        keep = self.max_clients * 3 // 4
        ids = [i for jobs in self._jobs.values() for i in jobs]
        waiting = self.store.unfinished_among(ids, ("accepted",))
        for client in list(self._jobs):
            still = [i for i in self._jobs[client] if i in waiting]
            if still:
                self._jobs[client] = still
            else:
                del self._jobs[client]
        while len(self._jobs) > keep:
            self._jobs.popitem(last=False)


class SubmissionGate:
    """ASGI middleware: at most ``slots`` JSON writes (submissions: ``POST``, ``PUT``, ``PATCH`` under ``/api/``)
    are validated and costed at once; the others wait, holding no thread, so that status reads are
    not starved of the interpreter by a burst of submissions. A body is read before its request takes
    a place (a slow client holds none); multipart uploads and ``/api/bridges/`` (which wait for the plot
    worker, not the web process) pass straight through."""

    def __init__(self, app, slots: int = 2):
        self.app, self.slots = app, slots
        self._places: asyncio.Semaphore | None = None

    @staticmethod
    def _gated(scope) -> bool:
        path = scope.get("path", "")
        if scope["type"] != "http" or scope["method"] not in ("POST", "PUT", "PATCH") or not path.startswith("/api/"):
            return False
        content_type = next((v for k, v in scope.get("headers", []) if k.lower() == b"content-type"), b"")
        return not path.startswith("/api/bridges/") and not content_type.lower().startswith(b"multipart/")

    async def __call__(self, scope, receive, send):
        if not self._gated(scope):
            return await self.app(scope, receive, send)
        messages = []
        while True:  # (the front door has bounded the body's size)
            message = await receive()
            messages.append(message)
            if message["type"] != "http.request" or not message.get("more_body", False):
                break

        async def replay():
            return messages.pop(0) if messages else await receive()

        if self._places is None:
            self._places = asyncio.Semaphore(self.slots)
        async with self._places:
            await self.app(scope, replay, send)
