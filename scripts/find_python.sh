#!/usr/bin/env bash
# Print a Python 3.12 interpreter: $PYTHON if set, else python3.12 on PATH, else pyenv's versions folder.
# (LeRobot 0.7.1 needs Python >= 3.12; the set-up uses 3.12. A pyenv shim on PATH may exist but refuse to run.)
set -u
works() { "$1" -c 'import sys; sys.exit(sys.version_info[:2] != (3, 12))' >/dev/null 2>&1; }
if [ -n "${PYTHON:-}" ]; then
  works "$PYTHON" && { echo "$PYTHON"; exit 0; }
  echo "PYTHON=$PYTHON is not a working Python 3.12 interpreter" >&2; exit 1
fi
candidates=(python3.12 python3)
root=$(pyenv root 2>/dev/null || echo "$HOME/.pyenv")
candidates+=("$root"/versions/3.12*/bin/python3.12 /usr/local/bin/python3.12 /usr/bin/python3.12)
for c in "${candidates[@]}"; do
  if works "$c"; then command -v "$c" 2>/dev/null || echo "$c"; exit 0; fi
done
echo "no Python 3.12 found on PATH or in $root/versions; install one or set PYTHON=/path/to/python3.12" >&2
exit 1
