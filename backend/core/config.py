"""Settings of the platform service, read from the environment (prefix ``UAVSIM_``)."""

from functools import lru_cache
from typing import Annotated, Literal

from pydantic import Field, model_validator
from pydantic_settings import BaseSettings, SettingsConfigDict
from sqlalchemy.engine import make_url

from backend.core.secrets import GENERATED, MIN_SECRET_BYTES, is_placeholder, kept_secret


class Settings(BaseSettings):
    """One settings object for API, workers and CLI."""

    model_config = SettingsConfigDict(env_prefix="UAVSIM_", env_file=".env", extra="ignore")

    ENVIRONMENT: Literal["local", "test", "production"] = "local"
    DATABASE_URL: str = "sqlite:///./data/uavsim.db"
    # Empty: embedded mode, Celery on a kombu SQLAlchemy broker next to the database, no Redis.
    REDIS_URL: str = ""
    BROKER_URL: str = ""
    # How often an idle worker looks for a message on the embedded SQLite broker (kombu polls it, by default
    # every 1 s; Redis pushes). docs/deploy.md "Embedded" has what it measured.
    BROKER_POLL_INTERVAL_S: float = Field(default=0.05, gt=0, le=5)
    # Empty (or a placeholder) outside production: a random secret generated on first start and kept in
    # DATA_DIR/secrets.json (mode 0600), shared by the API and the local workers. Production: required,
    # at least 32 bytes, never a placeholder.
    SECRET_KEY: str = ""
    ADMIN_PASSWORD: str = ""
    WORKER_TOKEN: str = ""
    ACCESS_TOKEN_EXPIRE_MINUTES: int = 60 * 24
    # Where workers send live frames when there is no Redis (embedded mode): the backend's own address.
    API_URL: str = "http://127.0.0.1:8000"
    DATA_DIR: str = "./data"
    RUN_TIME_LIMIT_S: int = 1800
    HEARTBEAT_INTERVAL_S: float = 5.0
    WORKER_STALE_AFTER_S: float = 30.0
    REAPER_INTERVAL_S: float = 5.0
    MAX_RUN_ATTEMPTS: int = 2
    # Reconciliation (docs/deploy.md "Outages"): a queued run whose message is neither waiting in the broker
    # nor claimed this long is sent again, at most MAX_RUN_RESENDS times, then failed with the reason.
    RESEND_AFTER_S: float = 60.0
    MAX_RUN_RESENDS: int = 5
    # How long a worker waits for the database to come back (claiming, storing) before it hands the message
    # back to the broker; and how long clients are told to wait (Retry-After) when the API cannot reach it.
    DB_RETRY_S: float = 120.0
    RETRY_AFTER_S: int = 5
    LIVE_FRAME_RATE_HZ: float = 25.0
    LIVE_RECENT_FRAMES: int = 250
    CORS_ORIGINS: str = ""
    WORKER_KIND: Literal["sitl", "hil"] = "sitl"
    WORKER_BENCH: str = ""
    # A HIL worker wired to a bench: its BenchSpec file (`uavsim worker --bench`), and whether the worker
    # itself starts (and restarts before each run) the virtual flight computer `uavsim fcc` against it.
    WORKER_BENCH_FILE: str = ""
    WORKER_SPAWN_FCC: bool = False
    # The viser 3D view, started by the API process on the loopback interface only; the browser reaches
    # it through the API (`/api/v1/viewer/3d/`, signed in). 0 turns it off (tests, API-only replicas).
    VISER_PORT: int = 8081
    # This API process runs the once-per-platform duties (first admin, sweep, 3D viewer: backend/duties.py).
    # `uavsim serve --api-workers N` turns it off in its N worker processes and runs the duties itself.
    API_PRIMARY: bool = True
    # Inputs: runs per campaign (counted before expansion), request bodies (bytes) per kind of route.
    MAX_CAMPAIGN_RUNS: int = 10_000
    MAX_SPEC_BODY_BYTES: int = 1_048_576  # POST /campaigns, /campaigns/validate
    MAX_INGEST_BODY_BYTES: int = 1_048_576  # a worker's batch of live messages
    MAX_BODY_BYTES: int = 65_536  # every other route
    # Flight logs (docs/flights.md): the largest upload (log plus mapping file, bytes) and the most samples per
    # channel an imported flight keeps (the importer refuses a longer log with the figure).
    MAX_FLIGHT_UPLOAD_BYTES: int = 256 << 20
    MAX_FLIGHT_SAMPLES: int = 2_000_000
    # Reports and data sets (docs/reports.md, docs/datasets.md): the most runs one campaign report or one
    # data-set download covers (both are rendered or written per request), and how long a download link lives.
    MAX_REPORT_RUNS: int = 2_000
    # Campaign report and diagnosis JSON kept per API process while the campaign's runs are unchanged, and
    # finished runs' small decimated series, MB (backend/campaigns/cache.py; 0 keeps none).
    DOCUMENT_CACHE_MB: Annotated[int, Field(ge=0, le=4096)] = 64
    MAX_DATASET_RUNS: int = 500
    DOWNLOAD_TOKEN_MINUTES: int = 10
    # Sign-in throttling: after this many failures in LOGIN_WINDOW_S, each further attempt of that user (or
    # from that address) waits 2^(n - limit) s, up to LOGIN_MAX_DELAY_S, answered 429 with Retry-After.
    LOGIN_MAX_FAILURES_PER_USER: int = 5
    LOGIN_MAX_FAILURES_PER_ADDRESS: int = 20
    LOGIN_WINDOW_S: float = 900.0
    LOGIN_MAX_DELAY_S: float = 900.0
    # The run map's optional offline raster tiles (docs/deploy.md "Map tiles"): an XYZ URL template the browser
    # can reach, or an MBTiles file the API serves itself (wins over the URL); without either the map draws
    # its vector base only (graticule, scale, tracks).
    MAP_TILES_URL: str = ""
    MAP_MBTILES: str = ""
    MAP_TILES_ATTRIBUTION: str = ""
    MAP_TILES_MAX_ZOOM: int = 19
    # Strict-Transport-Security max-age (s) when the platform is served over TLS (by it or a proxy); 0: none.
    HSTS_MAX_AGE_S: int = 0

    @model_validator(mode="after")
    def _real_secrets(self) -> "Settings":
        if self.ENVIRONMENT == "production":
            for name in ("SECRET_KEY", "WORKER_TOKEN"):
                value = getattr(self, name)
                if is_placeholder(value):
                    raise ValueError(f"UAVSIM_{name} must be set to a real secret in production, not {value!r}")
                if len(value.encode()) < MIN_SECRET_BYTES:
                    raise ValueError(f"UAVSIM_{name} must be at least {MIN_SECRET_BYTES} bytes in production")
            if self.ADMIN_PASSWORD and is_placeholder(self.ADMIN_PASSWORD):
                raise ValueError("UAVSIM_ADMIN_PASSWORD must not be a placeholder in production")
            if is_placeholder(_url_password(self.DATABASE_URL)):
                raise ValueError("UAVSIM_DATABASE_URL carries a placeholder password")
            return self
        for name in GENERATED:
            if is_placeholder(getattr(self, name)):
                setattr(self, name, kept_secret(data_dir=self.DATA_DIR, name=name))
        return self

    @property
    def broker_url(self) -> str:
        """The Celery broker: explicit, else Redis, else a SQLite file broker (embedded mode)."""
        if self.BROKER_URL:
            return self.BROKER_URL
        if self.REDIS_URL:
            return self.REDIS_URL
        return f"sqla+sqlite:///{self.DATA_DIR.rstrip('/')}/broker.sqlite"

    @property
    def embedded(self) -> bool:
        """True when there is no Redis: live frames go to the backend over HTTP."""
        return not self.REDIS_URL


def _url_password(url: str) -> str:
    try:
        return make_url(url).password or "-"
    except Exception:
        return "-"


@lru_cache
def get_settings() -> Settings:
    """The process-wide settings (cached; tests clear the cache)."""
    return Settings()
