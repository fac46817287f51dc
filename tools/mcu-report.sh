#!/usr/bin/env bash
# mcu-report.sh DIR — flash and static RAM of the firmware image for the
# Cortex-M7 board (DIR/rins-fw-m7.elf, its map DIR/rins-fw-m7.map, objects
# in DIR/core, DIR/app, DIR/gen, DIR/platform), per module, and the size of the app's state fw_app_t
# (DIR/probe/app_state.o), and fails if
#   - a core or app object has .data or .bss (no mutable globals: only the
#     board, firmware/src/platform/mps2, keeps state for its interrupts), or
#   - the image has a heap: malloc, free, _sbrk or newlib's reentrant
#     allocator (the configuration's numbers are read by fw_number.h, not by
#     newlib's strtod, which allocates), or
#   - the image pulls in newlib's stdio (printf and friends: the image has
#     its own printf-free snprintf), or
#   - the image pulls in one of newlib's transcendental functions (the core
#     has its own, rins_libm.h, so that it computes the same bits as the
#     x86-64 builds), or newlib's sqrt (the FPU's VSQRT is used inline:
#     -fno-math-errno, as on the host).
set -euo pipefail
dir=$1
elf=$dir/rins-fw-m7.elf
size=arm-none-eabi-size
nm=arm-none-eabi-nm
fail=0

# A table of the objects' sizes and NAME_text_bytes=total; flags mutable static data.
objects() {
    local name=$1 total=0 o text data bss
    shift
    printf '%-28s %8s %8s %8s\n' object text data bss
    for o in "$@"; do
        read -r text data bss _ < <($size "$o" | awk 'NR==2 {print $1, $2, $3}')
        printf '%-28s %8d %8d %8d\n' "$(basename "$o")" "$text" "$data" "$bss"
        total=$((total + text))
        if [ "$data" != 0 ] || [ "$bss" != 0 ]; then
            echo "mcu: FAIL: $(basename "$o") has mutable static data (data=$data bss=$bss)" >&2
            fail=1
        fi
    done
    echo "${name}_object_text_bytes=$total"
}

echo "mcu: the firmware image for QEMU mps2-an500 (Cortex-M7, fpv5-d16, hard float, -Os)"
objects mcu_core "$dir"/core/*.o
objects mcu_app "$dir"/app/*.o "$dir"/gen/*.o
echo "mcu: linked, per module (what --gc-sections kept; from the map file)"
python3 "$(dirname "$0")/mcu_map.py" "$dir/rins-fw-m7.map"
read -r text data bss _ < <($size "$elf" | awk 'NR==2 {print $1, $2, $3}')
echo "mcu_image_flash_bytes=$((text + data)) (code, constants, vector table, .data's initial values)"
echo "mcu_image_static_ram_bytes=$((data + bss)) (data=$data bss=$bss: the board's UART rings, newlib's reent and the 32 KiB stack, which holds the application's state: docs/mcu.md)"
if $nm "$elf" | grep -E ' (T|t|W) _?(printf|fprintf|fiprintf|vfprintf|_vfprintf_r|_vfiprintf_r|puts|fwrite|_svfprintf_r|iprintf|_printf_i|__sinit)$'; then
    echo "mcu: FAIL: newlib stdio is linked in" >&2
    fail=1
else
    echo "mcu: no newlib stdio in the image (snprintf is the board's, board_format.h)"
fi
if $nm "$elf" | grep -E ' (T|t|W) _?(malloc|calloc|realloc|free|_sbrk|_sbrk_r|_malloc_r|_calloc_r|_realloc_r|_free_r|_Balloc)$'; then
    echo "mcu: FAIL: the image links an allocator (no heap: docs/mcu.md)" >&2
    fail=1
else
    echo "mcu: no heap in the image (no malloc, free or _sbrk; numbers read by fw_number.h)"
fi
transcendental='sinf?|cosf?|tanf?|asinf?|acosf?|atanf?|atan2f?|expf?|exp2f?|expm1f?|logf?|log2f?|log10f?|log1pf?|powf?|sinhf?|coshf?|tanhf?|sincosf?|sqrtf?|__ieee754_[a-z0-9_]*|__kernel_[a-z_]*'
# fmod is exact in IEEE arithmetic (no rounding: every libm gives the same
# bits), so newlib's is allowed (rins_wrap_pi, the O(1) angle wrap).
if $nm "$elf" | grep -E " (T|t|W) ($transcendental)$" | grep -vE " (__ieee754_)?fmod$"; then
    echo "mcu: FAIL: newlib's elementary functions are linked in (the core must use rins_libm.h; sqrt the FPU's)" >&2
    fail=1
else
    echo "mcu: no newlib elementary function in the image (sin, cos, atan2, asin the core's own; sqrt the FPU's VSQRT)"
fi
app_bytes=$((16#$($nm -S "$dir/probe/app_state.o" | awk '$4 == "fw_app_state_size_probe" {print $2}')))
echo "mcu_app_state_bytes=$app_bytes (fw_app_t, the application's state: configuration, the INS rins_ins_t, rotation, counters)"
exit $fail
