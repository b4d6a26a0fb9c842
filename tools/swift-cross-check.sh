#!/usr/bin/env bash
# The flagship problem (preset two-arms: the isolated rotating cloud, relative delta = 0.5)
# run by SWIFT, an independent SPH code with tree gravity, beside vplanet's own run at the
# same particle count; both read back by vplanet's analysis into the reproduction's CSVs
# and figures. docs/cross-check.md explains the configuration and what came out.
#
# Usage: tools/swift-cross-check.sh SWIFT_SOURCE_TREE [OUT_DIR] [PARTICLES] [THREADS]
#   SWIFT_SOURCE_TREE  a checkout of https://gitlab.cosma.dur.ac.uk/swift/swiftsim
#                      (or github.com/SWIFTSIM/SWIFT) at tag v2026.04; this script
#                      configures and builds it in place (once) and never copies it here.
#   OUT_DIR            default: cross-check-out
#   PARTICLES          default: 50000
#   THREADS            default: all cores
#   VPLANET            (environment) the vplanet binary to use; default: build this checkout
#
# Needs Debian's build tools and SWIFT's dependencies:
#   apt-get install -y autoconf automake libtool make gcc libhdf5-dev libgsl-dev libfftw3-dev
# Stages (each skipped when its output is already there, so an interrupted run resumes):
#   1. SWIFT configured --with-equation-of-state=isothermal-gas --disable-mpi (SPHENIX,
#      cubic spline kernel, 48 neighbours, adiabatic index 5/3) and built;
#   2. the initial conditions written by `vplanet ics` (no edits) and SWIFT run to t = 8
#      with snapshots every 0.1;
#   3. vplanet's own runs of the same preset at the same N (`vplanet reproduce`), on the
#      flagship's grid and on the grid with the flagship's particles per cell;
#   4. SWIFT's snapshots analysed by vplanet (`vplanet reproduce --from-snapshots`), the
#      comparison CSV and figures (`vplanet reproduce --compare`), and the dome
#      renderer's face-on frames of SWIFT's snapshots at t = 4.5 and 6.
set -euo pipefail

swift_src=${1:?usage: tools/swift-cross-check.sh SWIFT_SOURCE_TREE [OUT_DIR] [PARTICLES] [THREADS]}
out=${2:-cross-check-out}
particles=${3:-50000}
threads=${4:-$(nproc)}
until_t=8
snapshot_every=0.1
here=$(cd "$(dirname "$0")/.." && pwd)
swift_src=$(cd "$swift_src" && pwd)
mkdir -p "$out"
out=$(cd "$out" && pwd)
log() { echo "cross-check [$(date -u +%H:%M:%S)]: $*"; }
start=$(date +%s)

# vplanet itself: built from this checkout, or the binary named by VPLANET (a copy kept
# apart, so that rebuilding the checkout during a run of hours does not change the
# program halfway).
if [ -n "${VPLANET:-}" ]; then
    vplanet=$(cd "$(dirname "$VPLANET")" && pwd)/$(basename "$VPLANET")
else
    (cd "$here" && cargo build --release --bin vplanet)
    vplanet="$here/target/release/vplanet"
fi

# 1. SWIFT.
configure_flags=(--with-equation-of-state=isothermal-gas --disable-mpi)
if [ ! -x "$swift_src/swift" ] || ! grep -q -- "--with-equation-of-state=isothermal-gas" \
        "$swift_src/config.log" 2>/dev/null; then
    log "building SWIFT in $swift_src ($(git -C "$swift_src" describe --tags 2>/dev/null || echo 'no git'))"
    (cd "$swift_src" && ./autogen.sh && ./configure "${configure_flags[@]}" && make -j"$threads")
fi
swift_version=$(git -C "$swift_src" describe --tags 2>/dev/null || echo unknown)

# 2. SWIFT's run, from the initial conditions exactly as `vplanet ics` writes them.
name="swift-n$particles"
run="$out/$name"
if [ ! -f "$run/ics.hdf5" ]; then
    (cd "$out" && "$vplanet" ics --preset two-arms --particles "$particles" --for swift \
        --out "$name" --snapshot-every "$snapshot_every")
fi
last=$(printf 'snap_%04d.hdf5' "$(awk -v t="$until_t" -v d="$snapshot_every" 'BEGIN{printf "%d", t/d + 0.5}')")
if [ ! -f "$run/output/$last" ]; then
    # A run stopped early (`touch $run/restart/stop` makes SWIFT write its restart files
    # and exit) goes on from its restart files.
    restart=()
    if compgen -G "$run/restart/*.rst" > /dev/null; then
        restart=(--restart)
        rm -f "$run/restart/stop"
    fi
    log "SWIFT $swift_version: $particles particles to t = $until_t on $threads threads ${restart[*]}"
    t0=$(date +%s)
    (cd "$run" && "$swift_src/swift" --hydro --self-gravity --threads="$threads" \
        "${restart[@]}" swift.yml >> swift.log 2>&1)
    echo "swift_wall_s $(( $(date +%s) - t0 )) threads $threads version $swift_version ${restart[*]}" \
        >> "$run/wall.txt"
fi
if [ ! -f "$run/output/$last" ]; then
    log "SWIFT stopped before t = $until_t: the comparison covers its snapshots so far"
fi

# 3. vplanet's runs at the same N (the flagship's settings through the study's flags):
#    on the flagship's 128^3 grid, and on the grid that gives N the flagship's particles
#    per cell (1M on 128^3: the smallest power of two >= 128 (N / 1e6)^(1/3)).
matched=$(awk -v n="$particles" 'BEGIN{g = 128 * (n / 1e6) ^ (1/3); p = 16; while (p < g) p *= 2; print p}')
grids=(128)
[ "$matched" = 128 ] || grids+=("$matched")
ours=()
for grid in "${grids[@]}"; do
    ours+=("$out/vplanet-g$grid")
    "$vplanet" reproduce --out "$out/vplanet-g$grid" --particles "$particles" --until "$until_t" \
        --grid "$grid" --boundary isolated --levels 4 --deltas 0.5 --readings relative \
        --snapshot-every "$snapshot_every" --figure-time 6 --threads "$threads"
done

# 4. SWIFT's snapshots through vplanet's analysis, then both side by side.
"$vplanet" reproduce --from-snapshots "$run/output" --ics "$run/ics.hdf5" --code swift \
    --out "$out/swift" --snapshot-every "$snapshot_every"
compare=$(IFS=,; echo "${ours[*]},$out/swift")
"$vplanet" reproduce --compare "$compare" --out "$out/compare"
# The dome renderer's face-on frames at t = 4.5 and 6 (frames 10 and 13 at 2 frames per
# unit of time): SWIFT's snapshots played back, and vplanet's own run of the preset.
# Face-on at the zenith, zoomed so that the inner disk's arms (r < 0.3) fill the middle.
printf 'view_axis = "face-on"\ntilt_deg = 0\nframing_radius_deg = 80\nrange_high_percentile = 99.9\n' \
    > "$out/face-on.toml"
frames=(--dome "$out/face-on.toml" --size 1024 --fps 2 --time-scale 1 --duration 6.5)
for f in 10 13; do
    [ -f "$out/dome-swift/frame_$(printf %05d $f).png" ] ||
        "$vplanet" export --snapshots "$run/output" --out "$out/dome-swift" "${frames[@]}" \
            --frames "$f..$f"
    for grid in "${grids[@]}"; do
        [ -f "$out/dome-vplanet-g$grid/frame_$(printf %05d $f).png" ] ||
            "$vplanet" export --preset two-arms --particles "$particles" \
                --set simulation.grid="$grid" --out "$out/dome-vplanet-g$grid" \
                "${frames[@]}" --frames "$f..$f" --threads "$threads"
    done
done
log "done in $(( $(date +%s) - start )) s; figures in $out/compare/figures"
