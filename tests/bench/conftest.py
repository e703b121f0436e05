"""What several benchmarks share."""

from collections.abc import Iterator

import pytest
from support.services import create_pg_database, drop_pg_database, pg_available

from backend.core.db import reset_caches
from backend.core.migrate import upgrade


@pytest.fixture(scope="module")
def pg_url() -> Iterator[str]:
    """A migrated PostgreSQL database of the module's own, dropped after it."""
    if not pg_available():
        pytest.fail("PostgreSQL not running: the tests need the real service (scripts/services.sh starts it)")
    url = create_pg_database()
    upgrade(url)
    yield url
    reset_caches()
    drop_pg_database(url)
