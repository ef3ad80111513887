#!/usr/bin/env bash
# Equal-work comparison with Embree 3: builds Kinescope and the C peer, dumps the bench's
# ray-pass scenes (the same world-space triangles and rays `kinescope bench` traces), has
# the peer build Embree's BVH over them and trace the same rays (checking its hits
# against Kinescope's), then runs `kinescope bench` for Kinescope's figures on those
# rays and its mesh build over the same triangles. Not part of `cargo test`. Needs a C compiler and Debian's libembree-dev
# (installed here with apt-get when missing and run as root).
#
#   bash benches/peers/embree/run.sh            # about a minute and a half on 2 cores
set -euo pipefail
cd "$(dirname "$0")/../../.."

if [ ! -f /usr/include/embree3/rtcore.h ]; then
    if command -v apt-get >/dev/null && [ "$(id -u)" = 0 ]; then
        apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq libembree-dev
    else
        echo "error: Embree 3 headers not found: install libembree-dev (Debian, Ubuntu)" >&2
        exit 1
    fi
fi
out=target/peers/embree
mkdir -p "$out"
cargo build --release --locked
# AVX intrinsics left as calls slow the eight-wide paths by a third or more, and SSE4.1
# or SSSE3 ones the sampler's lanes (`with_u32x4`): say so before measuring them.
bash .ci/check-intrinsics target/release/kinescope || echo "warning: the figures below are not the code's best" >&2
cc -O3 -march=x86-64 -Wall -o "$out/peer" benches/peers/embree/peer.c -lembree3 -lm
target/release/kinescope bench --dump "$out/dump"
echo
echo "Embree $(dpkg-query -W -f '${Version}' libembree3-3 2>/dev/null || echo 3), one thread:"
for scene in instanced one-mesh; do
    "$out/peer" "$out/dump/$scene"
done
echo
echo "Kinescope (the ray passes of kinescope bench on one thread, the same rays; its mesh"
echo "BVH over the same triangles on all threads and on one):"
target/release/kinescope bench | sed -n -e '/^ray passes/,/^$/p' -e '/^mesh BVH build/,/^$/p'
