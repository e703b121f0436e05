"""Campaign documents (the report's JSON, the diagnosis scores) kept per API process while nothing they read has
changed, so that a 10,000-run campaign's report is built once, not on every poll (docs/deploy.md "Scale").

A document is kept under its campaign's state: the campaign row's own fields and, per run status and outcome, the
count of runs with the latest queued, started and finished times and the sum of attempts. Every change to a run
that a document reads (claimed, retried, resent, cancelled, finished, failed, assessed) moves one of them: each
sets a status and stamps one of those times, or counts an attempt. The state is read before the document is built,
so a change committed meanwhile leaves a key older than the document: the next request rebuilds, never serves a
stale one. Several API processes each keep their own.
"""

import threading
from collections import OrderedDict
from collections.abc import Callable, Hashable
from typing import Any

from sqlalchemy import func, select
from sqlalchemy.orm import Session

from backend.campaigns.models import Campaign
from backend.core.config import get_settings
from backend.runs.models import Run

StateKey = tuple[Hashable, ...]


def campaign_state(*, session: Session, campaign: Campaign) -> StateKey:
    """What a campaign document depends on, in one aggregate query over the campaign's runs."""
    rows = session.execute(
        select(
            Run.status,
            Run.outcome,
            func.count(),
            func.max(Run.queued_at),
            func.max(Run.started_at),
            func.max(Run.finished_at),
            func.sum(Run.attempt),
        )
        .where(Run.campaign_id == campaign.id)
        .group_by(Run.status, Run.outcome)
    ).all()
    runs = frozenset(tuple(r) for r in rows)
    return (campaign.name, campaign.status, campaign.created_at, campaign.finished_at, campaign.n_runs, runs)


class DocumentCache:
    """Serialised documents by slot (kind, campaign id, parameters), the least recently used dropped past
    `max_bytes`."""

    def __init__(self, *, max_bytes: int) -> None:
        self.max_bytes = max_bytes
        self._docs: OrderedDict[Hashable, tuple[StateKey, bytes]] = OrderedDict()
        self._bytes = 0
        self._lock = threading.Lock()  # sync routes run on a thread pool
        self.hits = self.misses = 0

    def get(self, *, slot: Hashable, state: StateKey) -> bytes | None:
        """The document kept in `slot` for this state, else None."""
        with self._lock:
            kept = self._docs.get(slot)
            if kept is None or kept[0] != state:
                self.misses += 1
                return None
            self._docs.move_to_end(slot)
            self.hits += 1
            return kept[1]

    def put(self, *, slot: Hashable, state: StateKey, body: bytes) -> None:
        """Keep `body` in `slot` under `state`, replacing what it held (one bigger than the budget is not kept)."""
        with self._lock:
            old = self._docs.pop(slot, None)
            if old is not None:
                self._bytes -= len(old[1])
            if len(body) > self.max_bytes:
                return
            self._docs[slot] = (state, body)
            self._bytes += len(body)
            while self._bytes > self.max_bytes:
                _, (_, dropped) = self._docs.popitem(last=False)
                self._bytes -= len(dropped)

    def clear(self) -> None:
        """Forget every document."""
        with self._lock:
            self._docs.clear()
            self._bytes = 0


_cache: DocumentCache | None = None


def document_cache() -> DocumentCache:
    """This process's cache, sized by UAVSIM_DOCUMENT_CACHE_MB."""
    global _cache
    if _cache is None:
        _cache = DocumentCache(max_bytes=get_settings().DOCUMENT_CACHE_MB << 20)
    return _cache


def reset_document_cache() -> None:
    """Drop the cache (settings changed, tests)."""
    global _cache
    _cache = None


def cached_json(
    *, session: Session, campaign: Campaign, kind: str, key: Hashable = None, build: Callable[[], Any]
) -> bytes:
    """The JSON of the document `build` makes (a pydantic model), from the cache while the campaign's state and
    `key` (the request's own parameters) are those it was built under."""
    # the database in the slot too: tests (and a re-pointed process) reuse campaign ids on another database
    cache, slot = document_cache(), (str(session.get_bind().engine.url), kind, campaign.id, key)
    state = campaign_state(session=session, campaign=campaign)
    body = cache.get(slot=slot, state=state)
    if body is None:
        body = build().model_dump_json().encode()
        cache.put(slot=slot, state=state, body=body)
    return body
