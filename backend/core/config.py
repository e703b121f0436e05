"""Settings of the platform service, read from the environment (prefix ``UAVSIM_``)."""

from functools import lru_cache
from typing import Literal

from pydantic import model_validator
from pydantic_settings import BaseSettings, SettingsConfigDict

DEFAULT_SECRET = "change-me"


class Settings(BaseSettings):
    """One settings object for API, workers and CLI."""

    model_config = SettingsConfigDict(env_prefix="UAVSIM_", env_file=".env", extra="ignore")

    ENVIRONMENT: Literal["local", "test", "production"] = "local"
    DATABASE_URL: str = "sqlite:///./data/uavsim.db"
    # Empty: embedded mode, Celery on a kombu SQLAlchemy broker next to the database, no Redis.
    REDIS_URL: str = ""
    BROKER_URL: str = ""
    SECRET_KEY: str = DEFAULT_SECRET
    ADMIN_PASSWORD: str = ""
    WORKER_TOKEN: str = DEFAULT_SECRET
    ACCESS_TOKEN_EXPIRE_MINUTES: int = 60 * 24
    # Where workers send live frames when there is no Redis (embedded mode): the backend's own address.
    API_URL: str = "http://127.0.0.1:8000"
    DATA_DIR: str = "./data"
    RUN_TIME_LIMIT_S: int = 1800
    HEARTBEAT_INTERVAL_S: float = 5.0
    WORKER_STALE_AFTER_S: float = 30.0
    REAPER_INTERVAL_S: float = 5.0
    MAX_RUN_ATTEMPTS: int = 2
    LIVE_FRAME_RATE_HZ: float = 25.0
    LIVE_RECENT_FRAMES: int = 250
    CORS_ORIGINS: str = ""
    WORKER_KIND: Literal["sitl", "hil"] = "sitl"
    WORKER_BENCH: str = ""
    # A HIL worker wired to a bench: its BenchSpec file (`uavsim worker --bench`), and whether the worker
    # itself starts (and restarts before each run) the virtual flight computer `uavsim fcc` against it.
    WORKER_BENCH_FILE: str = ""
    WORKER_SPAWN_FCC: bool = False
    # The viser 3D view, started by the API process; 0 turns it off (tests, API-only replicas).
    VISER_PORT: int = 8081

    @model_validator(mode="after")
    def _no_default_secrets_in_production(self) -> "Settings":
        if self.ENVIRONMENT == "production":
            for name in ("SECRET_KEY", "WORKER_TOKEN"):
                if getattr(self, name) in (DEFAULT_SECRET, ""):
                    raise ValueError(f"UAVSIM_{name} must be set to a non-default value in production")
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


@lru_cache
def get_settings() -> Settings:
    """The process-wide settings (cached; tests clear the cache)."""
    return Settings()
