#!/usr/bin/env bash
# The DPMFoam cut-down cold model: mesh, lattice, settle, blast, conversion to
# tuyere snapshots. Serial, under nice. Usage:
#
#   validation/dpmfoam/run.sh [RUN_DIR]            # full: 0.4 s settle + 0.5 s blast
#   SETTLE=0.02 BLAST=0.004 FRAME=0.001 validation/dpmfoam/run.sh /tmp/dpm-smoke
#
# Environment (defaults in brackets):
#   SETTLE [0.4]       settle time, s (from t = 0, no inflow)
#   SETTLE_WRITE      settle write interval, s [0.05, or SETTLE if shorter]
#   BLAST [0.5]       blast duration, s (restarted from the settled time)
#   FRAME [0.01]      blast write interval (particle frames), s
#   VELOCITY [56.6]   inlet superficial velocity, m/s (Table A2's 16 m3/h)
#   COUNT [6000]      spheres;  PROTRUSION [0] tube depth, mm (0: flush inlet)
#   CELL [4.4]        gas cell size, mm (8.86: 11 x 23 x 3 cells, the inlet one face)
#   BED               a settled tuyere bed (HDF5): inject its centres instead of a random
#                     start (make_positions.py --bed); both codes then start from one packing
#   INLET [side]      side: the square inlet on the left wall; floor: the whole floor is the
#                     inlet (make_mesh.py --floor-inlet), VELOCITY then upwards
#   OUTER [1], CORRECTORS [2]  PIMPLE's nOuterCorrectors and nCorrectors (fvSolution)
#   UINTERP [cellPoint]  how the gas velocity is interpolated to a parcel (interpolationSchemes
#                     U.air: cellPoint, the Goldschmidt tutorial's, blends in the no-slip walls'
#                     zero point values; cell takes the parcel's cell's value)
#   RESOLUTION [12]   collisionResolutionSteps: substeps per Hertz contact time
#                     at the fastest sphere's speed (pair and wall models)
#   STAGES ["mesh settle blast convert"]  which stages to run (a RUN_DIR
#                     that exists is reused: e.g. STAGES="blast convert")
#   PYTHON [python3]  a Python with numpy (and h5py + tuyere for "convert")
#   NICE [19]
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
run=${1:-$here/run}
SETTLE=${SETTLE:-0.4}
BLAST=${BLAST:-0.5}
FRAME=${FRAME:-0.01}
VELOCITY=${VELOCITY:-56.6}
COUNT=${COUNT:-6000}
PROTRUSION=${PROTRUSION:-0}
CELL=${CELL:-4.4}
RESOLUTION=${RESOLUTION:-12}
STAGES=${STAGES:-mesh settle blast convert}
PYTHON=${PYTHON:-python3}
NICE=${NICE:-19}
BED=${BED:-}
INLET=${INLET:-side}
OUTER=${OUTER:-1}
CORRECTORS=${CORRECTORS:-2}
UINTERP=${UINTERP:-cellPoint}
SETTLE_WRITE=${SETTLE_WRITE:-$(awk -v s="$SETTLE" 'BEGIN{print (s < 0.05 ? s : 0.05)}')}

# Debian's openfoam (v1912) puts its binaries on PATH; they only need to find
# /usr/share/openfoam/etc (sourcing etc/bashrc also works, with noise)
export WM_PROJECT_DIR=${WM_PROJECT_DIR:-/usr/share/openfoam}
command -v DPMFoam >/dev/null || { echo "DPMFoam not found: apt-get install openfoam" >&2; exit 1; }

has() { case " $STAGES " in *" $1 "*) return 0;; esac; return 1; }
stamp() { date -u +%s.%N; }
log() { echo "[run.sh $(date -u +%H:%M:%S)] $*" | tee -a "$run/log.run"; }

if has mesh; then
    [ -e "$run" ] && { echo "$run exists: remove it, or set STAGES to skip mesh" >&2; exit 1; }
    mkdir -p "$run"
    cp -r "$here/case/0" "$here/case/constant" "$here/case/system" "$run/"
    floor=(); [ "$INLET" = floor ] && floor=(--floor-inlet)
    "$PYTHON" "$here/make_mesh.py" --protrusion "$PROTRUSION" --cell "$CELL" "${floor[@]}" \
        --out "$run/system/blockMeshDict" | tee -a "$run/log.run"
    # case/constant holds the default bed (6000 spheres, flush inlet, seed 1);
    # anything else is drawn anew (seconds)
    if [ -n "$BED" ]; then
        "$PYTHON" "$here/make_positions.py" --bed "$BED" --out "$run/constant/kinematicCloudPositions" | tee -a "$run/log.run"
    elif [ "$COUNT" != 6000 ] || [ "$PROTRUSION" != 0 ]; then
        "$PYTHON" "$here/make_positions.py" --count "$COUNT" --protrusion "$PROTRUSION" \
            --out "$run/constant/kinematicCloudPositions" | tee -a "$run/log.run"
    fi
    sed -i "s/collisionResolutionSteps [0-9]*;/collisionResolutionSteps $RESOLUTION;/" "$run/constant/kinematicCloudProperties"
    sed -i -E "s/^( *U\.air +)[A-Za-z]+;/\1$UINTERP;/" "$run/constant/kinematicCloudProperties"  # foamDictionary reads the dot as a scope
    foamDictionary -entry PIMPLE.nOuterCorrectors -set "$OUTER" "$run/system/fvSolution" > /dev/null
    foamDictionary -entry PIMPLE.nCorrectors -set "$CORRECTORS" "$run/system/fvSolution" > /dev/null
    (cd "$run" && blockMesh > log.blockMesh 2>&1 && checkMesh > log.checkMesh 2>&1)
    grep -q "Mesh OK" "$run/log.checkMesh" || { echo "checkMesh failed: $run/log.checkMesh" >&2; exit 1; }
    log "mesh: $(grep -m1 'cells:' "$run/log.checkMesh" | xargs)"
fi
cd "$run"

if has settle; then
    cp system/controlDict.settle system/controlDict
    foamDictionary -entry endTime -set "$SETTLE" system/controlDict > /dev/null
    foamDictionary -entry writeInterval -set "$SETTLE_WRITE" system/controlDict > /dev/null
    log "settle: 0 -> $SETTLE s, $COUNT spheres, write every $SETTLE_WRITE s"
    t0=$(stamp)
    nice -n "$NICE" DPMFoam > log.settle 2>&1
    t1=$(stamp)
    log "settle done: $(awk -v a="$t0" -v b="$t1" 'BEGIN{printf "%.1f", b-a}') s wall"
fi

if has blast || has convert; then
    # the settled time: the latest time folder when the blast starts (kept in blast_start)
    if has blast || [ ! -f blast_start ]; then
        foamListTimes -latestTime -noZero 2>/dev/null | tail -1 > blast_start
    fi
    tb=$(cat blast_start)
    [ -n "$tb" ] || { echo "no settled time folder in $run" >&2; exit 1; }
fi

if has blast; then
    end=$(awk -v a="$tb" -v b="$BLAST" 'BEGIN{printf "%.8g", a+b}')
    cp system/controlDict.blast system/controlDict
    foamDictionary -entry endTime -set "$end" system/controlDict > /dev/null
    foamDictionary -entry writeInterval -set "$FRAME" system/controlDict > /dev/null
    # switch the inflow on in the settled time's field (interstitialInletVelocity:
    # superficial velocity; the face value is VELOCITY/alpha)
    direction="($VELOCITY 0 0)"; [ "$INLET" = floor ] && direction="(0 $VELOCITY 0)"
    foamDictionary -entry boundaryField.inlet.inletVelocity -set "uniform $direction" "$tb/U.air" > /dev/null
    log "blast: $tb -> $end s at $VELOCITY m/s, frames every $FRAME s"
    t0=$(stamp)
    nice -n "$NICE" DPMFoam > log.blast 2>&1
    t1=$(stamp)
    log "blast done: $(awk -v a="$t0" -v b="$t1" 'BEGIN{printf "%.1f", b-a}') s wall"
fi

if has convert; then
    "$PYTHON" "$here/to_tuyere.py" "$run" --t0 "$tb" --out "$run/tuyere" --protrusion "$PROTRUSION" \
        --cell "$CELL" --velocity "$VELOCITY" | tail -2 | tee -a "$run/log.run"
fi
