"""Campaign documents (the report's JSON, the diagnosis scores) kept per API process while nothing they read has
changed, so that a 10,000-run campaign's report is built once, not on every poll (docs/deploy.md "Scale").

A document is kept under its campaign's state: the campaign row's own fields and, per run status and outcome, the
count of runs with the latest queued, started and finished times and the sum of attempts. Every change to a run
that a document reads (claimed, retried, resent, cancelled, finished, failed, assessed) moves one of them: each
sets a status and stamps one of those times, or counts an attempt. The state is read before the document is built,
so a change committed meanwhile leaves a key older than the document: the next request rebuilds, never serves a
stale one. Several API processes each keep their own.
"""

from collections.abc import Callable, Hashable
from typing import Any

from sqlalchemy import func, select
from sqlalchemy.orm import Session

from backend.campaigns.models import Campaign
from backend.core.config import get_settings
from backend.core.lru import Lru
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


# JSON bodies, weighed by their size in bytes
DocumentCache = Lru[bytes]


_cache: DocumentCache | None = None


def document_cache() -> DocumentCache:
    """This process's cache, sized by UAVSIM_DOCUMENT_CACHE_MB."""
    global _cache
    if _cache is None:
        _cache = DocumentCache(budget=get_settings().DOCUMENT_CACHE_MB << 20, weigh=len)
    return _cache


def cached_json(
    *, session: Session, campaign: Campaign, kind: str, key: Hashable = None, build: Callable[[], Any]
) -> bytes:
    """The JSON of the document `build` makes (a pydantic model), from the cache while the campaign's state and
    `key` (the request's own parameters) are those it was built under."""
    # the database in the slot too: tests (and a re-pointed process) reuse campaign ids on another database
    cache, slot = document_cache(), (str(session.get_bind().engine.url), kind, campaign.id, key)
    state = campaign_state(session=session, campaign=campaign)
    body = cache.get(key=slot, state=state)
    if body is None:
        body = build().model_dump_json().encode()
        cache.put(key=slot, state=state, value=body)
    return body
