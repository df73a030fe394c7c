#!/bin/sh
# Build SALTED (github:vsangelidakis/SALTED, GPL-3) outside this repository and
# run it for the shapes of the comparison. Nothing of SALTED is copied here:
# the script fetches, builds and runs it as a reference.
#
#   sh benchmarks/salted/run_salted.sh [WORKDIR] [N] [SEED]
#
# WORKDIR (default /tmp/salted) receives the checkout; needs git, g++ and GSL
# (Debian: apt-get install libgsl-dev). SALTED's input file (src/input) is
# used unchanged: a periodic box of 25 x 25 cells of 120 = 3000 x 3000, its
# built-in shapes of spheres of radius 30 (minus a jitter of at most 0.012).
# Outputs: WORKDIR/src/positions/positions<tag> (x y z R per sphere) and
# WORKDIR/times.txt (per run: tag, wall-clock and user CPU seconds).
set -e
WORK=${1:-/tmp/salted}
N=${2:-10000}
SEED=${3:-1}
if [ ! -d "$WORK/src" ]; then
    git clone --depth 1 https://github.com/vsangelidakis/SALTED "$WORK"
fi
cd "$WORK/src"
# the makefile's include/library variables must be set, or -O3 is eaten by -I
make GSL_INCLUDE_PATH=/usr/include GSL_LIBRARY_PATH=/usr/lib/x86_64-linux-gnu deposit
# arguments: dphi seed spheres-per-side shape N redrop tag
#   shape 0: single spheres; 1: spiky (2 per side: the hexapod of 7 spheres,
#   3 per side: 13 spheres); 2: cube (2 per side: 8 spheres on the corners)
run() {
    tag=$1; shift
    # wall-clock and user CPU seconds (the machine may be shared: compare CPU)
    /usr/bin/time -f "%e %U" -o "$WORK/time_$tag.txt" \
        ./deposit 0.01 "$SEED" "$@" "$N" 1 "$tag" > "$WORK/log_$tag.txt"
    echo "$tag $(cat "$WORK/time_$tag.txt")" >> "$WORK/times.txt"
}
run "hexapod_s$SEED" 2 1
run "cube8_s$SEED" 2 2
run "spiky13_s$SEED" 3 1
