# Source me (bash or zsh) from anywhere:   source scripts/env.sh
# Gives this shell the project's venv (.venv/) and the colcon workspace (ros2_ws/install): PATH, PYTHONPATH,
# AMENT_PREFIX_PATH (workspace packages in front, the venv as the underlay), LD_LIBRARY_PATH for the custom
# message libraries. LD_LIBRARY_PATH for the ROS wheels' own libraries is added by the ros-wheels-bootstrapper
# .pth when a Python process of the venv starts (it re-executes the process once).
# Then the install-space executables run as `ros2 run` would start them, e.g.
#   ros2_ws/install/biped_sim/lib/biped_sim/sim_node --ros-args --params-file src/biped_bringup/config/sim_node.yaml
if [ -n "${BASH_SOURCE[0]:-}" ]; then
    _biped_env_file="${BASH_SOURCE[0]}"
elif [ -n "${ZSH_VERSION:-}" ]; then
    eval '_biped_env_file="${(%):-%x}"'
else
    _biped_env_file="$0"
fi
_biped_root="$(cd "$(dirname "$_biped_env_file")/.." && pwd)"
unset _biped_env_file

if [ ! -x "$_biped_root/.venv/bin/python" ]; then
    echo "env.sh: no venv at $_biped_root/.venv: run 'make setup' first" >&2
    unset _biped_root
    return 1 2>/dev/null || exit 1
fi
case ":${AMENT_PREFIX_PATH:-}:" in
    *:/opt/ros/*)
        echo "env.sh: warning: a native ROS (/opt/ros) is sourced in this shell too; mixing it with the wheels is not supported" >&2 ;;
esac

# shellcheck disable=SC1091
. "$_biped_root/.venv/bin/activate"
if [ -n "${ZSH_VERSION:-}" ] && [ -f "$_biped_root/ros2_ws/install/setup.zsh" ]; then
    . "$_biped_root/ros2_ws/install/setup.zsh"
elif [ -f "$_biped_root/ros2_ws/install/setup.bash" ]; then
    . "$_biped_root/ros2_ws/install/setup.bash"
else
    echo "env.sh: ros2_ws/install is not built yet: run 'make setup' (the venv alone is active now)" >&2
fi
# the venv is the ROS underlay; appended after sourcing the workspace (colcon's setup scripts warn about a
# prefix in AMENT_PREFIX_PATH that has no local_setup.* files)
case ":${AMENT_PREFIX_PATH:-}:" in
    *":$VIRTUAL_ENV:"*) ;;
    *) export AMENT_PREFIX_PATH="${AMENT_PREFIX_PATH:+$AMENT_PREFIX_PATH:}$VIRTUAL_ENV" ;;
esac
case ":${CMAKE_PREFIX_PATH:-}:" in
    *":$VIRTUAL_ENV:"*) ;;
    *) export CMAKE_PREFIX_PATH="${CMAKE_PREFIX_PATH:+$CMAKE_PREFIX_PATH:}$VIRTUAL_ENV" ;;
esac
unset _biped_root
# One BLAS thread per process: the graph runs several processes on few cores, and multi-threaded OpenBLAS
# on busy cores made the MPC's QP build ~4x slower (biped bench mpc). Override by exporting them yourself.
export OPENBLAS_NUM_THREADS="${OPENBLAS_NUM_THREADS:-1}" OMP_NUM_THREADS="${OMP_NUM_THREADS:-1}"
