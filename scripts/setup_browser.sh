#!/usr/bin/env bash
# Installs Debian's headless chromium + chromedriver for the browser test (Playwright drives it with
# executable_path=/usr/bin/chromium; Playwright's own browser download cannot work on these machines).
set -u
if command -v chromium >/dev/null 2>&1; then exit 0; fi
if [ "$(id -u)" -ne 0 ]; then
  echo "chromium missing and not root: the browser test will be skipped" >&2
  exit 0
fi
(apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium chromium-driver >/dev/null) \
  || echo "could not install chromium: the browser test will be skipped" >&2
exit 0
