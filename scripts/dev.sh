#!/bin/sh
# The one entry point for a new user: every command first sets up whatever is missing
# (scripts/bootstrap.sh: apt packages, .venv, numba cache), then does its job.
#
#   sh scripts/dev.sh run [ARGS]    the viewer on the bundled demo pair (python main.py ARGS);
#                                   without a display: its scripted mode under Xvfb, writing
#                                   out/demo.png and out/demo/*.csv;
#                                   before the viewer exists: dep compute on resources/demo_a.ply
#   sh scripts/dev.sh test [ARGS]   the test suite under Xvfb (ARGS go to pytest); a full run
#                                   (no ARGS) then builds the documentation site as `docs` does
#   sh scripts/dev.sh docs [ARGS]   the documentation site into build/docs/html (warnings are
#                                   errors; checks local links and the API reference; ARGS go
#                                   to sphinx-build, e.g. -E to re-read every page)
#   sh scripts/dev.sh bench [ARGS]  the benchmarks in bench/
#   sh scripts/dev.sh mutate [NAMES]  mutation testing ([tool.mutmut] of pyproject.toml;
#                                   NAMES: mutant globs, e.g. 'dep_core.io.atomic*'), then
#                                   the survivors; hours for everything (docs/testing.md)
#   sh scripts/dev.sh setup         only the set-up
set -eu

ROOT=$(cd "$(dirname "$0")/.." && pwd)
cd "$ROOT"
VENV=${VENV:-.venv}
export VENV
XVFB="xvfb-run -a -s"
SCREEN="-screen 0 1600x900x24"

say() { printf '[dev] %s\n' "$*" >&2; }

cmd=${1:-run}
[ $# -gt 0 ] && shift

case $cmd in
run | test | docs | bench | mutate | setup) ;;
-h | --help | help)
    sed -n '2,18p' "$0" | sed 's/^# \{0,1\}//'
    exit 0
    ;;
*)
    say "unknown command '$cmd': use run, test, docs, bench, mutate or setup"
    exit 2
    ;;
esac

sh scripts/bootstrap.sh

# The documentation site (docs/conf.py): Sphinx with -W, so a warning, a broken local link
# (docs/_ext/local_links.py) or a public name missing from the API reference fails it. The
# gallery runs examples/ to make its figures; HOME and the XDG folders point at a temporary
# folder meanwhile, so the build neither reads nor writes the user's configuration and caches.
build_docs() {
    say "building the documentation site into build/docs/html"
    docs_home=$(mktemp -d)
    docs_status=0
    HOME=$docs_home XDG_CONFIG_HOME=$docs_home/config XDG_CACHE_HOME=$docs_home/cache \
        MPLBACKEND=Agg "$VENV/bin/python" -m sphinx -b html -W --keep-going -q \
        docs build/docs/html -d build/docs/doctrees "$@" || docs_status=$?
    rm -rf "$docs_home"
    if [ "$docs_status" -ne 0 ]; then
        say "the documentation site did not build cleanly (see above)"
        return "$docs_status"
    fi
    say "wrote build/docs/html/index.html"
}

case $cmd in
setup) ;;
run)
    if [ -f main.py ] && [ -f app/launcher.py ]; then
        if [ -n "${DISPLAY:-}${WAYLAND_DISPLAY:-}" ]; then
            exec "$VENV/bin/python" main.py "$@"
        fi
        say "no display: running the viewer's scripted mode under Xvfb"
        mkdir -p out
        # vertex 2093 is the left hand's tip in both demo poses (resources/README.md)
        $XVFB "$SCREEN" "$VENV/bin/python" main.py resources/demo_a.ply resources/demo_b.ply \
            --pick A:2093 --screenshot out/demo.png --export-csv out/demo --exit "$@"
        say "wrote out/demo.png and out/demo/"
    else
        say "the viewer is not there yet: computing DEP on resources/demo_a.ply"
        mkdir -p out
        "$VENV/bin/dep" compute resources/demo_a.ply -o out/demo_a.csv "$@"
        say "wrote out/demo_a.csv and out/demo_a.json"
    fi
    ;;
test)
    # the lint rules of pyproject.toml first: a finding fails the run like a failing test
    "$VENV/bin/ruff" check . || { say "ruff check . found problems (see above)"; exit 1; }
    status=0
    $XVFB "$SCREEN" "$VENV/bin/python" -m pytest -q "$@" || status=$?
    if [ "$status" -eq 5 ]; then
        say "pytest collected no tests: that is a failure"
    fi
    if [ "$status" -eq 0 ] && [ $# -eq 0 ]; then
        build_docs || status=$?
    fi
    exit "$status"
    ;;
docs)
    build_docs "$@"
    ;;
mutate)
    # not in CI: mutmut's own extra, installed on first use
    "$VENV/bin/python" -c 'import mutmut' 2>/dev/null ||
        "$VENV/bin/python" -m pip install -q --disable-pip-version-check -e ".[mutate]"
    status=0
    $XVFB "$SCREEN" "$VENV/bin/mutmut" run "$@" || status=$?
    "$VENV/bin/mutmut" results || true
    say "survivors: $VENV/bin/mutmut show NAME shows one; docs/testing.md lists the judged ones"
    exit "$status"
    ;;
bench)
    found=0
    for script in bench/bench_*.py; do
        [ -f "$script" ] || continue
        found=1
        say "$script"
        "$VENV/bin/python" "$script" "$@"
    done
    [ "$found" -eq 1 ] || say "no benchmarks (bench/bench_*.py) yet"
    ;;
esac
