#!/usr/bin/env bash
# Everything glpipe needs on a fresh Debian machine: the GL libraries and Chromium (for the report
# test), then a venv with the package and its test dependencies.
set -euo pipefail
cd "$(dirname "$0")/.."
PYTHON=${PYTHON:-python3}

need=()
for lib in libEGL.so.1:libegl1 libEGL_mesa.so.0:libegl-mesa0 libOSMesa.so:libosmesa6; do
  ldconfig -p | grep -q "${lib%%:*}" || need+=("${lib##*:}")
done
ls /usr/lib/*/dri/swrast_dri.so >/dev/null 2>&1 || ls /usr/lib/*/dri/*_dri.so >/dev/null 2>&1 || need+=(libgl1-mesa-dri)
# headless Chromium checks the HTML report in the tests
command -v chromium >/dev/null || need+=(chromium)
if [ "${#need[@]}" -gt 0 ]; then
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
    echo "setup: installing ${need[*]}"
    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${need[@]}" >/dev/null
  else
    echo "setup: missing Debian packages: ${need[*]} (run as root or install them)" >&2
  fi
fi

if [ ! -x .venv/bin/python ]; then
  "$PYTHON" -m venv .venv
fi
.venv/bin/pip install -q --disable-pip-version-check -e '.[test]'
# bytecode for the package itself (an editable install compiles none, and PYTHONDONTWRITEBYTECODE
# keeps Python from saving it): each `glpipe` command would otherwise compile ~60 ms of modules
.venv/bin/python -m compileall -q glpipe >/dev/null
touch .venv/.installed
