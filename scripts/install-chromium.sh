#!/usr/bin/env bash
# Installs Debian's chromium for the headless-browser test of the HTML report
# (tests/python/test_report_browser.py), only when it is missing. CI runs as root.
set -euo pipefail
if command -v chromium >/dev/null 2>&1; then exit 0; fi
SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
echo "install-chromium: installing chromium (headless browser for the report test)"
$SUDO apt-get update -qq
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends chromium fonts-dejavu-core >/dev/null
