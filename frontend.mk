# The operator UI (frontend/): included from the Makefile (`include frontend.mk`).
#   make frontend-deps     npm ci (only when package-lock.json changed)
#   make frontend-client   regenerate frontend/openapi.json and src/api/schema.ts from the backend (types, and the
#                          values of every enum: the UI's outcome order and final statuses come from the API)
#   make frontend-build    vite build into frontend/dist (only when sources changed); served by `uavsim serve`
#   make frontend-test     vitest run (component tests)
#   make e2e               browser tests (pytest + Playwright + /usr/bin/chromium) against a real `uavsim serve`
#   make docs-screenshots  the user guide's screenshots (docs/img/), from a real `uavsim serve`
FE := frontend
FE_STAMP := $(FE)/node_modules/.installed
FE_SRC := $(shell find $(FE)/src -type f 2>/dev/null) $(FE)/index.html $(FE)/vite.config.ts $(FE)/tsconfig.json $(FE)/package.json
FE_PY ?= $(if $(wildcard .venv/bin/python),.venv/bin/python,python3)

.PHONY: frontend-deps frontend-client frontend-build frontend-test e2e docs-screenshots

$(FE_STAMP): $(FE)/package.json $(FE)/package-lock.json
	cd $(FE) && npm ci --no-audit --no-fund --loglevel=error
	@touch $@

frontend-deps: $(FE_STAMP)

frontend-client: $(FE_STAMP)
	$(FE_PY) scripts/dump_openapi.py $(FE)/openapi.json
	cd $(FE) && npx openapi-typescript openapi.json -o src/api/schema.ts --enum-values --silent

$(FE)/dist/index.html: $(FE_STAMP) $(FE_SRC)
	cd $(FE) && npm run --silent build

frontend-build: $(FE)/dist/index.html

frontend-test: $(FE_STAMP)
	cd $(FE) && npx vitest run

e2e: frontend-build
	$(FE_PY) -m pytest -q -p no:cacheprovider tests/e2e

# the user guide's screenshots into docs/img/ (tests/e2e/guide_screenshots.py; not part of make e2e)
docs-screenshots: frontend-build
	$(FE_PY) -m pytest -q -p no:cacheprovider tests/e2e/guide_screenshots.py
