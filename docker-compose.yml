# Production-like stack: docker compose up -d --scale sim-worker=4   (copy .env.example to .env first)
services:
  postgres:
    image: postgres:16
    environment:
      POSTGRES_USER: ${POSTGRES_USER:-uavsim}
      POSTGRES_PASSWORD: ${POSTGRES_PASSWORD:?set POSTGRES_PASSWORD in .env}
      POSTGRES_DB: ${POSTGRES_DB:-uavsim}
    volumes:
      - pgdata:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD-SHELL", "pg_isready -U $${POSTGRES_USER} -d $${POSTGRES_DB}"]
      interval: 5s
      timeout: 3s
      retries: 20
    restart: unless-stopped

  redis:
    image: redis:7
    command: ["redis-server", "--appendonly", "yes"]
    volumes:
      - redisdata:/data
    healthcheck:
      test: ["CMD", "redis-cli", "ping"]
      interval: 5s
      timeout: 3s
      retries: 20
    restart: unless-stopped

  backend:
    build: .
    env_file: .env
    command: ["sh", "-c", "alembic upgrade head && uavsim serve --host 0.0.0.0 --port 8000 --workers 0 --api-workers 2 --no-migrate"]
    ports:
      - "8000:8000"   # the viser 3D view listens on the container's loopback; the API relays it (signed in)
    volumes:
      - data:/app/data
    depends_on:
      postgres:
        condition: service_healthy
      redis:
        condition: service_healthy
    healthcheck:
      test: ["CMD", "python", "-c", "import urllib.request; urllib.request.urlopen('http://127.0.0.1:8000/healthz')"]
      interval: 10s
      timeout: 5s
      retries: 10
    restart: unless-stopped

  sim-worker:
    build: .
    env_file: .env
    command: ["uavsim", "worker", "--queue", "sitl", "--concurrency", "1"]
    depends_on:
      backend:
        condition: service_healthy
    healthcheck:
      test: ["CMD-SHELL", "celery -A backend.taskqueue.celery_app:celery_app inspect ping -d $$(hostname) >/dev/null 2>&1 || celery -A backend.taskqueue.celery_app:celery_app inspect ping >/dev/null"]
      interval: 30s
      timeout: 15s
      retries: 5
    restart: unless-stopped

  ui:
    build: ./frontend
    ports:
      - "8080:80"
    depends_on:
      backend:
        condition: service_healthy
    healthcheck:
      test: ["CMD-SHELL", "bash -c '</dev/tcp/127.0.0.1/80' || exit 1"]
      interval: 10s
      timeout: 3s
      retries: 10
    restart: unless-stopped

volumes:
  pgdata:
  redisdata:
  data:
