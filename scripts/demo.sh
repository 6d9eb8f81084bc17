#!/usr/bin/env bash
# `make demo`: the stairs demo (the paper's stairs at 1.0 m/s; at 1.6 m/s see README Results) when its pieces exist; until then an honest account of what exists.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
SCENARIO=src/biped_bringup/scenarios/stairs_1p0.yaml
CLI=src/biped_bringup/biped_bringup/cli.py

if [ -f "$SCENARIO" ] && [ -f "$CLI" ] && [ -x .venv/bin/biped ]; then
    exec .venv/bin/biped run "$SCENARIO" --out out/demo --video
fi

echo "demo: not runnable yet, nothing was run. What exists now:"
for f in "$SCENARIO" "$CLI"; do
    if [ -f "$f" ]; then echo "  present: $f"; else echo "  missing: $f"; fi
done
echo "  node executables (install space):"
for exe in ros2_ws/install/*/lib/*/*_node; do
    [ -e "$exe" ] || continue
    pkg="$(basename "$(dirname "$exe")")"
    mod="$(ls ros2_ws/install/"$pkg"/lib/python*/site-packages/"$pkg"/"$(basename "$exe")".py 2>/dev/null | head -1)"
    if [ -n "$mod" ] && grep -q "^\"\"\"Placeholder for the" "$mod"; then state="placeholder (not written yet)"; else state="written"; fi
    echo "    $exe: $state"
done
echo "  scenarios: $(ls src/biped_bringup/scenarios/*.yaml 2>/dev/null | tr '\n' ' ' || true)"
echo "  parameter files: $(ls src/biped_bringup/config/*.yaml 2>/dev/null | tr '\n' ' ' || true)"
exit 0
