FROM python:3.11-slim
WORKDIR /app
ENV PYTHONUNBUFFERED=1 PIP_NO_CACHE_DIR=1
COPY pyproject.toml README.md* ./
COPY sim_worker ./sim_worker
COPY backend ./backend
COPY migrations ./migrations
COPY alembic.ini ./
RUN pip install . && useradd -m uavsim && mkdir -p /app/data && chown uavsim /app/data
USER uavsim
EXPOSE 8000
CMD ["uavsim", "serve", "--host", "0.0.0.0", "--port", "8000", "--workers", "0"]
