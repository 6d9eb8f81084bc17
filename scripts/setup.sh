#!/usr/bin/env bash
# Workspace setup, called by the Makefile (`make setup`); each step can also be run alone:
#   scripts/setup.sh check   prerequisites: Python 3.10-3.13 with venv, C and C++ compilers, cmake
#   scripts/setup.sh venv    create .venv/, pip-install requirements.txt (lock as constraints), repair CMake paths
#   scripts/setup.sh build   colcon-build ros2_ws/ against the venv, write .venv/bin/biped, smoke-check the result
#   scripts/setup.sh         all three
# Idempotence and "nothing changed -> do nothing" are the Makefile's job (stamp files under .stamps/).
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="$ROOT/.venv"
WS="$ROOT/ros2_ws"

die() { echo "setup: $*" >&2; exit 1; }

# The interpreter to build the venv from: $PYTHON if given, else the first of python3, python3.13 ... python3.10
# whose version is 3.10-3.13 (the CPython versions the ROS 2 Jazzy wheels exist for).
python_ok() { "$1" -c 'import sys; sys.exit(not ((3, 10) <= sys.version_info[:2] <= (3, 13)))' 2>/dev/null; }
find_python() {
    if [ -x "$VENV/bin/python" ] && python_ok "$VENV/bin/python"; then echo "$VENV/bin/python"; return; fi
    local c
    for c in ${PYTHON:-} python3 python3.13 python3.12 python3.11 python3.10; do
        if command -v "$c" >/dev/null 2>&1 && python_ok "$c"; then command -v "$c"; return; fi
    done
}

check() {
    local py found
    py="$(find_python)"
    if [ -z "$py" ]; then
        found="$(command -v python3 >/dev/null 2>&1 && python3 -c 'import sys; print("found Python %d.%d" % sys.version_info[:2])' || echo "found no python3")"
        die "needs Python 3.10-3.13 (the ROS 2 Jazzy wheels exist only for these; $found): install one, e.g. 'apt-get install python3', or point PYTHON=/path/to/python3.x at one."
    fi
    if [ "$py" != "$VENV/bin/python" ] && ! "$py" -c 'import venv, ensurepip' 2>/dev/null; then
        die "$py cannot create virtual environments (no venv/ensurepip module): install it, e.g. 'apt-get install python3-venv'."
    fi
    command -v "${CC:-cc}" >/dev/null 2>&1 || command -v gcc >/dev/null 2>&1 || command -v clang >/dev/null 2>&1 \
        || die "needs a C compiler to build the custom messages (none of cc, gcc, clang found): install one, e.g. 'apt-get install build-essential'."
    command -v "${CXX:-c++}" >/dev/null 2>&1 || command -v g++ >/dev/null 2>&1 || command -v clang++ >/dev/null 2>&1 \
        || die "needs a C++ compiler to build the custom messages (none of c++, g++, clang++ found): install one, e.g. 'apt-get install build-essential'."
    command -v cmake >/dev/null 2>&1 \
        || die "needs cmake (3.16 or newer) to build the custom messages: install it, e.g. 'apt-get install cmake'."
    cmake --version | awk 'NR==1 { split($3, v, "."); exit !(v[1] > 3 || (v[1] == 3 && v[2] >= 16)) }' \
        || die "needs cmake 3.16 or newer, found '$(cmake --version | head -1)': install a newer one, e.g. 'pip install cmake' or from your distribution."
}

venv() {
    local py
    py="$(find_python)"
    if [ ! -x "$VENV/bin/python" ]; then
        echo "setup: creating $VENV with $py ($("$py" -V 2>&1))"
        "$py" -m venv "$VENV"
    fi
    echo "setup: pip install -r requirements.txt -c requirements.lock.txt"
    "$VENV/bin/python" -m pip install --disable-pip-version-check -q \
        -r "$ROOT/requirements.txt" -c "$ROOT/requirements.lock.txt"
    "$VENV/bin/python" "$ROOT/scripts/repair_wheel_cmake.py" "$VENV"
}

write_biped_wrapper() {
    cat > "$VENV/bin/biped" <<WRAPPER
#!/usr/bin/env bash
# The 'biped' command of the workspace $ROOT (written by scripts/setup.sh).
# It loads the venv + workspace environment and runs biped_bringup.cli from the install space.
source "$ROOT/scripts/env.sh" || exit 1
if ! compgen -G "$WS/install/biped_bringup/lib/python*/site-packages/biped_bringup/cli.py" >/dev/null; then
    echo "biped: the command-line tool is not there yet: no biped_bringup/cli.py in $WS/install (src/biped_bringup/biped_bringup/cli.py not written, or 'make setup' not run since)." >&2
    exit 2
fi
exec python -m biped_bringup.cli "\$@"
WRAPPER
    chmod +x "$VENV/bin/biped"
}

build() {
    [ -x "$VENV/bin/colcon" ] || die "no colcon in $VENV: run 'scripts/setup.sh venv' (or 'make setup') first."
    [ -e "$WS/src" ] || ln -s ../src "$WS/src"
    echo "setup: colcon build in $WS"
    # The venv prefix is the ROS underlay (share/ament_index, share/<pkg>/cmake); an already sourced native ROS
    # must not leak in, so both prefix paths are set, not prepended. (--log-level error: colcon would warn that
    # the venv, not being a colcon install space, has no local_setup.* files; the packages' stderr still shows.)
    # src/vendor/tf2_msgs (ros2/geometry2 jazzy, not among the PyPI wheels) is built here unless the underlay
    # already has tf2_msgs (a wheel of it, one day): then that one is used and the vendored copy skipped.
    local skip=()
    if [ -e "$VENV/share/tf2_msgs/package.xml" ]; then skip=(--packages-skip tf2_msgs); fi
    (cd "$WS" && AMENT_PREFIX_PATH="$VENV" CMAKE_PREFIX_PATH="$VENV" PATH="$VENV/bin:$PATH" \
        "$VENV/bin/colcon" --log-level error build ${skip[@]+"${skip[@]}"} \
        --cmake-args -DBUILD_TESTING=OFF -DPython3_EXECUTABLE="$VENV/bin/python") \
        || die "colcon build failed; the logs are in $WS/log/latest_build/ (per package: <pkg>/stdout_stderr.log)."
    write_biped_wrapper
    # smoke check: the custom messages import with the environment a user gets from scripts/env.sh
    bash -c "source '$ROOT/scripts/env.sh' && python -c 'from biped_msgs.msg import FootWrenches, JointCommand; from tf2_msgs.msg import TFMessage'" \
        || die "the workspace built but 'from biped_msgs.msg import FootWrenches' fails with scripts/env.sh sourced."
    echo "setup: workspace ready; 'source scripts/env.sh' to use it by hand"
}

case "${1:-all}" in
    check) check ;;
    venv) check; venv ;;
    build) build ;;
    all) check; venv; build ;;
    *) die "unknown step '$1' (check | venv | build | all)" ;;
esac
