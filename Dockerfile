FROM python:3.11-slim
WORKDIR /app
ENV PYTHONUNBUFFERED=1 PIP_NO_CACHE_DIR=1
COPY pyproject.toml README.md* ./
COPY sim_worker ./sim_worker
COPY backend ./backend
COPY migrations ./migrations
COPY alembic.ini ./
COPY scripts/build_compiled.py ./scripts/
# the compiled run engine (docs/architecture.md "Compiled engine"): built here with gcc and mypyc, gcc removed after
RUN apt-get update && apt-get install -y --no-install-recommends gcc libc6-dev \
    && pip install -e . 'mypy>=1.10' && UAVSIM_PURE_PYTHON=1 python scripts/build_compiled.py \
    && apt-get purge -y gcc libc6-dev && apt-get autoremove -y && rm -rf /var/lib/apt/lists/* \
    && useradd -m uavsim && mkdir -p /app/data && chown uavsim /app/data
USER uavsim
EXPOSE 8000
CMD ["uavsim", "serve", "--host", "0.0.0.0", "--port", "8000", "--workers", "0"]
