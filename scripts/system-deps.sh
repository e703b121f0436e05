#!/usr/bin/env bash
# System packages the UI build (Node.js + npm) and the browser tests (Debian's chromium) need.
# Usage: system-deps.sh [node|all]   (node: only what `make run` needs)
set -euo pipefail
what="${1:-all}"

missing=()
[ "$what" = node ] || [ -x /usr/bin/chromium ] || missing+=(chromium)
command -v node >/dev/null 2>&1 || missing+=(nodejs)
command -v npm >/dev/null 2>&1 || missing+=(npm)
if [ ${#missing[@]} -gt 0 ]; then
  echo "system-deps: installing ${missing[*]} from Debian packages"
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${missing[@]}" >/dev/null
fi
[ "$what" = node ] || /usr/bin/chromium --version
node --version
