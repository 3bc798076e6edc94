#!/usr/bin/env bash
# POV-Ray 3.7 (the Debian package) for the export and cross-check tests.
set -euo pipefail
if command -v povray >/dev/null 2>&1; then
  exit 0
fi
if [ "$(id -u)" -eq 0 ] && command -v apt-get >/dev/null 2>&1; then
  echo "installing POV-Ray: apt-get install -y povray"
  DEBIAN_FRONTEND=noninteractive apt-get install -y povray || {
    apt-get update && DEBIAN_FRONTEND=noninteractive apt-get install -y povray
  }
else
  echo "POV-Ray is missing and this script cannot install it (needs root and apt-get)." >&2
  echo "Install it with: sudo apt-get install -y povray" >&2
  exit 1
fi
