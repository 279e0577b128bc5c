#!/usr/bin/env bash
# Single entry point: creates/refreshes .venv from requirements.txt, then dispatches.
#   ./run.sh experiment [args]     the paper's experiment (visionpf_ros.experiment)
#   ./run.sh test [pytest args]    the whole test suite, DDS-isolated per run (test/conftest.py)
#   ./run.sh <executable> [args]   sim_node, line_detector, controller, visualizer, recorder,
#                                  bringup, sweep, plot (setup.py EXECUTABLES)
#   ./run.sh python [args]         the venv's python with the repo importable
#   ./run.sh shell                 an interactive shell inside that environment
#   ./run.sh setup                 only create/refresh the venv
set -euo pipefail

REPO="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd -P)"
VENV="${VISIONPF_VENV:-$REPO/.venv}"
REQUIREMENTS="$REPO/requirements.txt"
STAMP="$VENV/.requirements.sha256"
PY="$VENV/bin/python"

usage() {
    sed -n '2,9p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//'
}

log() { printf 'run.sh: %s\n' "$*" >&2; }

# The ROS 2 Jazzy wheels are cp311: the venv must be Python 3.11, one that can make venvs
# (Debian's python3.11 needs python3.11-venv for ensurepip).
find_python311() {
    local candidate
    for candidate in "${VISIONPF_PYTHON:-}" python3.11 python3 python \
        "$HOME"/.pyenv/versions/3.11*/bin/python3.11 /usr/local/bin/python3.11 /usr/bin/python3.11; do
        [[ -n "$candidate" ]] || continue
        command -v "$candidate" >/dev/null 2>&1 || continue
        if "$candidate" -c 'import sys, venv, ensurepip; sys.exit(sys.version_info[:2] != (3, 11))' 2>/dev/null; then
            command -v "$candidate"
            return 0
        fi
    done
    return 1
}

venv_is_current() {
    [[ -x "$PY" && -f "$STAMP" ]] || return 1
    [[ "$(cat "$STAMP")" == "$(sha256sum "$REQUIREMENTS" | cut -d' ' -f1)" ]]
}

venv_is_healthy() {
    [[ -x "$PY" ]] && "$PY" -c 'import sys, pip; sys.exit(sys.version_info[:2] != (3, 11))' >/dev/null 2>&1
}

install_venv() {
    local want base_python started
    want="$(sha256sum "$REQUIREMENTS" | cut -d' ' -f1)"
    started=$SECONDS
    if ! venv_is_healthy; then
        base_python="$(find_python311)" || {
            log "error: Python 3.11 not found (set VISIONPF_PYTHON=/path/to/python3.11)"
            exit 1
        }
        log "creating $VENV with $base_python"
        rm -rf "$VENV"
        "$base_python" -m venv "$VENV"
    fi
    # The stamp is written only after a complete install, so an interrupted one is redone.
    rm -f "$STAMP"
    log "installing requirements.txt into $VENV (sha256 ${want:0:12})"
    "$PY" -m pip install --quiet --disable-pip-version-check -r "$REQUIREMENTS"
    # rclpy needs its C libraries and an RMW: check that the result actually loads.
    "$PY" -c 'import numpy, cv2, pymunk, yaml, mcap, matplotlib, rclpy
context = rclpy.Context(); rclpy.init(context=context); rclpy.shutdown(context=context)'
    printf '%s\n' "$want" >"$STAMP.tmp"
    mv "$STAMP.tmp" "$STAMP"
    log "environment ready in $((SECONDS - started)) s"
}

ensure_venv() {
    venv_is_current && return 0
    local lock
    lock="${TMPDIR:-/tmp}/visionpf-venv-$(printf '%s' "$VENV" | sha256sum | cut -c1-16).lock"
    exec 9>"$lock"
    flock 9
    # Another run may have finished the install while we waited for the lock.
    venv_is_current || install_venv
    flock -u 9
    exec 9>&-
}

# A source-tree ament prefix so that ament_index finds visionpf_ros's share/ (symlinks to
# config, launch, package.xml) and lib/visionpf_ros/<executable> without a build. The
# executables are setup.py's launchers for the venv's python, importing this source tree;
# they are rewritten when setup.py or the venv changes.
# The same step writes a visionpf_ros_source-<version>.dist-info (the plug-ins' entry points
# only, visionpf_ros/plugins.py) into the venv's site-packages: the source tree's plug-ins are
# then found as an install's.
DEV_PREFIX="$VENV/visionpf_dev_prefix"
dev_prefix_is_current() {
    local site
    [[ -f "$DEV_PREFIX/share/ament_index/resource_index/packages/visionpf_ros" ]] &&
        [[ "$(cat "$DEV_PREFIX/.stamp" 2>/dev/null || true)" == "$1" ]] &&
        site="$(cat "$DEV_PREFIX/.site" 2>/dev/null)" &&
        compgen -G "$site/visionpf_ros_source-*.dist-info/entry_points.txt" >/dev/null
}

ensure_dev_prefix() {
    local prefix="$DEV_PREFIX" want site
    want="$(cat "$REPO/setup.py" "$STAMP" | sha256sum | cut -d' ' -f1) $REPO"
    if ! dev_prefix_is_current "$want"; then
        # Concurrent runs wait instead of rebuilding it under each other's feet.
        exec 7>"$VENV/.visionpf_dev_prefix.lock"
        flock 7
        if ! dev_prefix_is_current "$want"; then
            rm -rf "$prefix"
            mkdir -p "$prefix/share/ament_index/resource_index/packages" \
                "$prefix/share/visionpf_ros" "$prefix/lib"
            ln -s "$REPO/package.xml" "$prefix/share/visionpf_ros/package.xml"
            ln -s "$REPO/config" "$prefix/share/visionpf_ros/config"
            ln -s "$REPO/launch" "$prefix/share/visionpf_ros/launch"
            site="$("$PY" -c 'import sysconfig; print(sysconfig.get_path("purelib"))')"
            (cd "$REPO" && "$PY" setup.py --quiet launchers --dir "$prefix/lib/visionpf_ros" \
                --source-root "$REPO" --dist-info "$site")
            printf '%s\n' "$site" >"$prefix/.site"
            : >"$prefix/share/ament_index/resource_index/packages/visionpf_ros"
            printf '%s\n' "$want" >"$prefix/.stamp"
        fi
        flock -u 7
        exec 7>&-
    fi
    AMENT_PREFIX_PATH="$prefix:$VENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
}

activate_env() {
    export VIRTUAL_ENV="$VENV"
    export PATH="$VENV/bin:$PATH"
    export PYTHONPATH="$REPO${PYTHONPATH:+:$PYTHONPATH}"
    ensure_dev_prefix
    export AMENT_PREFIX_PATH
}

cmd="${1:-help}"
[[ $# -gt 0 ]] && shift

case "$cmd" in
    help | -h | --help)
        usage
        exit 0
        ;;
esac

ensure_venv
activate_env

case "$cmd" in
    setup)
        log "venv $VENV is up to date with requirements.txt"
        ;;
    test)
        cd "$REPO"
        # No path given: setup.cfg testpaths = test/, i.e. the whole suite. test/conftest.py
        # gives each run its own ROS domain (as for plain pytest and colcon test).
        exec "$PY" -m pytest -ra --durations=10 "$@"
        ;;
    python)
        exec "$PY" "$@"
        ;;
    shell)
        log "shell in $VENV (exit to leave)"
        exec "${SHELL:-/bin/bash}" -i
        ;;
    experiment)
        # Self-contained on this machine: keep its DDS traffic local unless told otherwise.
        export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
        exec "$DEV_PREFIX/lib/visionpf_ros/experiment" "$@"
        ;;
    *)
        # The launcher that `ros2 run visionpf_ros <name>` finds in the source-tree prefix.
        if [[ "$cmd" != */* && "$cmd" != .* && -x "$DEV_PREFIX/lib/visionpf_ros/$cmd" ]]; then
            exec "$DEV_PREFIX/lib/visionpf_ros/$cmd" "$@"
        fi
        log "unknown command: $cmd"
        usage >&2
        exit 2
        ;;
esac
