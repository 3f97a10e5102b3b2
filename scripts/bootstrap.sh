#!/bin/sh
# Set up DEP Viewer on a Debian (or Ubuntu) machine, from nothing to a working .venv.
#
#   sh scripts/bootstrap.sh
#
# 1. apt packages: make, GNU time, Xvfb and the X11/GL/Qt libraries the viewer needs, and
#    python3 + venv + pip when the python3 on PATH cannot make a virtual environment.
#    Only what is missing is installed (checked with dpkg -s), so a second run needs no network.
#    Needs root or sudo when something is missing; never asks questions (DEBIAN_FRONTEND).
# 2. .venv with `pip install -e ".[gui,test,docs]"`, skipped when pyproject.toml has not changed
#    since the last successful install.
# 3. Compiles numba's kernels once into its on-disk cache (scripts/warm_jit.py).
#
# Environment: PYTHON (interpreter to build .venv from, default python3), VENV (default .venv).
set -eu

ROOT=$(cd "$(dirname "$0")/.." && pwd)
cd "$ROOT"
PYTHON=${PYTHON:-python3}
VENV=${VENV:-.venv}

say() { printf '[bootstrap] %s\n' "$*" >&2; }
die() { say "error: $*"; exit 1; }

APT_PACKAGES="make time xvfb xauth libgl1 libegl1 libgl1-mesa-dri libegl-mesa0 libglx-mesa0
libxkbcommon-x11-0 libxcb-cursor0 libxcb-icccm4 libxcb-keysyms1 libxcb-image0 libxcb-randr0
libxcb-render-util0 libxcb-shape0 libxcb-xkb1 libfontconfig1 libdbus-1-3 libglib2.0-0"

python_ok() {
    # A python >= 3.10 that can create a virtual environment with pip in it.
    command -v "$PYTHON" >/dev/null 2>&1 &&
        "$PYTHON" -c 'import sys, venv, ensurepip; sys.exit(sys.version_info < (3, 10))' \
            >/dev/null 2>&1
}

# ---------------------------------------------------------------- 1. system packages
if ! python_ok; then
    APT_PACKAGES="python3 python3-venv python3-pip $APT_PACKAGES"
fi
if command -v dpkg >/dev/null 2>&1 && command -v apt-get >/dev/null 2>&1; then
    missing=""
    for pkg in $APT_PACKAGES; do
        dpkg -s "$pkg" 2>/dev/null | grep -q '^Status: install ok installed' ||
            missing="$missing $pkg"
    done
    if [ -n "$missing" ]; then
        if [ "$(id -u)" -eq 0 ]; then
            SUDO=""
        elif command -v sudo >/dev/null 2>&1; then
            SUDO="sudo"
        else
            die "need root or sudo to install:$missing"
        fi
        say "installing with apt-get:$missing"
        $SUDO env DEBIAN_FRONTEND=noninteractive apt-get update -q
        # shellcheck disable=SC2086  # word splitting of the package list is wanted
        $SUDO env DEBIAN_FRONTEND=noninteractive apt-get install -y -q \
            --no-install-recommends $missing
    else
        say "apt packages: all present"
    fi
else
    say "no apt-get/dpkg here: install the equivalents of these yourself if anything fails:"
    say "  $(echo $APT_PACKAGES)"
fi
python_ok || die "$PYTHON (>= 3.10 with venv and ensurepip) not found; set PYTHON=/path/to/python3"

# ---------------------------------------------------------------- 2. virtual environment
if [ -d "$VENV" ] && ! "$VENV/bin/python" -c '' >/dev/null 2>&1; then
    say "$VENV is broken (its python does not start): recreating it"
    rm -rf "$VENV"
fi
if [ ! -d "$VENV" ]; then
    say "creating $VENV with $("$PYTHON" -c 'import sys; print(sys.executable, sys.version.split()[0])')"
    "$PYTHON" -m venv "$VENV"
fi
STAMP="$VENV/.dep-viewer-installed"
want=$(cat pyproject.toml "$VENV/pyvenv.cfg" | cksum)
if [ -f "$STAMP" ] && [ "$(cat "$STAMP")" = "$want" ] &&
    "$VENV/bin/python" -c 'import dep_core, PySide6, pyvista, pytest, sphinx_gallery' >/dev/null 2>&1; then
    say "python packages: up to date"
else
    say "pip install -e \".[gui,test,docs]\" (a few minutes the first time)"
    "$VENV/bin/python" -m pip install -q --disable-pip-version-check --upgrade pip
    "$VENV/bin/python" -m pip install -q --disable-pip-version-check -e ".[gui,test,docs]"
    echo "$want" >"$STAMP"
    rm -f "$VENV/.jit-warm"
fi

# ---------------------------------------------------------------- 3. numba's on-disk cache
# numba invalidates its cache when a kernel's source changes; re-warm only then.
JIT_STAMP="$VENV/.jit-warm"
if [ ! -f "$JIT_STAMP" ] || [ -n "$(find dep_core -name '*.py' -newer "$JIT_STAMP" 2>/dev/null)" ]; then
    say "compiling numba kernels into the on-disk cache (once per install)"
    if "$VENV/bin/python" scripts/warm_jit.py; then
        touch "$JIT_STAMP"
    else
        say "warning: the warm-up computation failed; kernels will compile on first use"
    fi
fi
say "ready: $ROOT/$VENV"
