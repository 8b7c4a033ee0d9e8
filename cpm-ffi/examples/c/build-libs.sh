#!/usr/bin/env bash
# Builds the staticlibs the C example links, into target/ffi-lib/:
# <target>-all.a (every cell type, the default features), <target>-f32.a
# (float cells only: --no-default-features) and <target>-p8.a (float and
# 1-byte cells: --no-default-features --features p8), for the Cortex-M4F
# and the Cortex-M0, and host.a for the host test. Run from anywhere.
set -euo pipefail
cd "$(dirname "$0")/../../.."
out=target/ffi-lib
mkdir -p "$out"
for t in thumbv7em-none-eabihf thumbv6m-none-eabi; do
    for v in all f32 p8; do
        case $v in
            all) f=() ;;
            f32) f=(--no-default-features) ;;
            p8) f=(--no-default-features --features p8) ;;
        esac
        cargo build -q -p cpm-ffi --profile ffi --target "$t" "${f[@]}"
        cp "target/$t/ffi/libcpm_ffi.a" "$out/$t-$v.a"
    done
done
cargo build -q -p cpm-ffi --profile ffi
cp target/ffi/libcpm_ffi.a "$out/host.a"
